//! The run's parameters. These structs, their serde attributes and doc
//! comments are the one declaration of every parameter: the scenario schema
//! (JSON schema via schemars), the Python objects and the docs come from them.

use crate::bond::BondLawKind;
use crate::contact::ContactLawKind;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::rupture::CriterionKind;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A grain (or platen) material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// A name for outputs.
    pub name: String,
    /// Density ρ (kg/m³). Aluminium: 2700.
    pub density: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material { name: "aluminium".into(), density: 2700.0 }
    }
}

/// Coulomb friction coefficient for a pair of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrictionPair {
    /// The two material indices (order does not matter).
    pub materials: [usize; 2],
    /// μ (dimensionless, ≥ 0).
    pub coefficient: f64,
}

/// Friction coefficients per pair of materials (MODEL.md §5: μ is not in
/// the paper; default 0.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    /// μ for every pair not listed in `pairs` (dimensionless).
    pub default: f64,
    /// μ for given pairs of materials.
    pub pairs: Vec<FrictionPair>,
}

impl Default for Friction {
    fn default() -> Self {
        Friction { default: 0.3, pairs: Vec::new() }
    }
}

/// Everything but the geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Out-of-plane length L of every cylinder (m). Paper: 0.06.
    pub length: f64,
    /// Materials; grains and platens refer to them by index. Default: one aluminium.
    pub materials: Vec<Material>,
    pub friction: Friction,
    /// The law of intact bonds.
    pub bond_law: BondLawKind,
    /// The rupture criterion of bonds.
    pub criterion: CriterionKind,
    /// The law of contacts (broken bonds and touching grains, and platens).
    pub contact_law: ContactLawKind,
    /// Time step (s). Unset: `dt_fraction` × the stable step. Refused above
    /// `MAX_DT_FRACTION` (0.4) × the stable step.
    pub dt: Option<f64>,
    /// Fraction of the stable step 2/sqrt(λ_bound) used when `dt` is unset,
    /// λ_bound the Gershgorin bound on the largest eigenvalue of the bonds'
    /// and contacts' stiffness over the grains' masses and inertias
    /// (docs/theory.md, time step), at most 0.4. Default 0.35: for the paper's
    /// sample 1.27e-6 s, an energy error of a free patch under 9% over 40 ms
    /// (docs/guide.md, time step) (dimensionless).
    pub dt_fraction: f64,
    /// Local (non-viscous) damping coefficient α of grain motion, 0 ≤ α < 1;
    /// 0 switches damping off (dimensionless).
    pub local_damping: f64,
    /// Gravity (m/s²).
    pub gravity: [f64; 2],
    /// Verlet skin of the neighbour search, as a fraction of the smallest
    /// radius: candidate pairs are those within R_i + R_j + skin, rebuilt
    /// when a grain has moved by half the skin (or a bond broke). Results do
    /// not depend on it; only the speed does (dimensionless, > 0).
    pub skin_fraction: f64,
    /// Grains are renumbered in space (Morton order) every this many steps
    /// for cache locality (and once at the start); their ids, and so bonds,
    /// events and outputs, are unchanged. 0 never sorts; samples under 1 024
    /// grains are never sorted (steps).
    pub sort_interval: u64,
}

/// The largest accepted fraction of the stable step (`sim::critical_time_step`):
/// at 0.4 a free bonded patch of the paper's kinked law, undamped, keeps its
/// energy within 12% over 40 ms (16% at 0.45, 30% at 0.5; the smooth law
/// within 4%), measured by `cargo run --release -p grainlink --example
/// dt_table` (docs/guide.md, time step).
pub const MAX_DT_FRACTION: f64 = 0.4;

impl Default for Config {
    fn default() -> Self {
        Config {
            length: 0.06,
            materials: vec![Material::default()],
            friction: Friction::default(),
            bond_law: BondLawKind::default(),
            criterion: CriterionKind::default(),
            contact_law: ContactLawKind::default(),
            dt: None,
            dt_fraction: 0.35,
            local_damping: 0.0,
            gravity: [0.0, 0.0],
            skin_fraction: 0.3,
            sort_interval: 1000,
        }
    }
}

impl Config {
    /// Gravity as a vector (m/s²).
    pub fn gravity_vector(&self) -> Vec2 {
        Vec2::new(self.gravity[0], self.gravity[1])
    }

    /// Reads a config from JSON, naming the key at fault on error.
    pub fn from_json(s: &str) -> Result<Self> {
        let c: Config = serde_json::from_str(s).map_err(|e| Error::invalid("config", e.to_string(), "a valid grainlink config (see the schema)"))?;
        c.validate()?;
        Ok(c)
    }

    pub fn validate(&self) -> Result<()> {
        if !(self.length > 0.0 && self.length.is_finite()) {
            return Err(Error::invalid("length", self.length, "a finite out-of-plane length > 0 (m)"));
        }
        if self.materials.is_empty() {
            return Err(Error::invalid("materials", "[]", "at least one material"));
        }
        for (k, m) in self.materials.iter().enumerate() {
            if !(m.density > 0.0 && m.density.is_finite()) {
                return Err(Error::invalid(format!("materials[{k}].density"), m.density, "a finite density > 0 (kg/m³)"));
            }
        }
        let fr_ok = |v: f64| v >= 0.0 && v.is_finite();
        if !fr_ok(self.friction.default) {
            return Err(Error::invalid("friction.default", self.friction.default, "a finite coefficient ≥ 0"));
        }
        for (k, p) in self.friction.pairs.iter().enumerate() {
            if !fr_ok(p.coefficient) {
                return Err(Error::invalid(format!("friction.pairs[{k}].coefficient"), p.coefficient, "a finite coefficient ≥ 0"));
            }
            for &m in &p.materials {
                if m >= self.materials.len() {
                    return Err(Error::invalid(format!("friction.pairs[{k}].materials"), m, format!("a material index below {}", self.materials.len())));
                }
            }
        }
        self.bond_law.validate()?;
        self.criterion.validate()?;
        self.contact_law.as_dyn().validate()?;
        if let Some(dt) = self.dt {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(Error::invalid("dt", dt, "a finite time step > 0 (s), or unset"));
            }
        }
        if !(self.dt_fraction > 0.0 && self.dt_fraction <= MAX_DT_FRACTION) {
            return Err(Error::invalid("dt_fraction", self.dt_fraction, format!("a fraction in (0, {MAX_DT_FRACTION}]")));
        }
        if !(0.0..1.0).contains(&self.local_damping) {
            return Err(Error::invalid("local_damping", self.local_damping, "a coefficient in [0, 1)"));
        }
        if !(self.skin_fraction > 0.0 && self.skin_fraction.is_finite()) {
            return Err(Error::invalid("skin_fraction", self.skin_fraction, "a finite fraction > 0 of the smallest radius"));
        }
        if !(self.gravity[0].is_finite() && self.gravity[1].is_finite()) {
            return Err(Error::invalid("gravity", format!("{:?}", self.gravity), "finite components (m/s²)"));
        }
        Ok(())
    }

    /// The density of each material (kg/m³).
    pub fn densities(&self) -> Vec<f64> {
        self.materials.iter().map(|m| m.density).collect()
    }

    /// The friction matrix μ[a·n + b], symmetric.
    pub fn friction_matrix(&self) -> Vec<f64> {
        let n = self.materials.len();
        let mut m = vec![self.friction.default; n * n];
        for p in &self.friction.pairs {
            let [a, b] = p.materials;
            m[a * n + b] = p.coefficient;
            m[b * n + a] = p.coefficient;
        }
        m
    }
}

/// The JSON schema of the config, with every field's doc and default.
pub fn config_schema() -> String {
    serde_json::to_string_pretty(&schemars::schema_for!(Config)).expect("schema serialises")
}
