//! The run's parameters. These structs, their serde attributes and doc
//! comments are the one declaration of every parameter: the scenario schema
//! (JSON schema via schemars), the Python objects and the docs come from them.

use crate::bond::BondLawKind;
use crate::contact::ContactLawKind;
use crate::error::{Error, Result};
use crate::math::Vector;
use crate::rupture::CriterionKind;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A grain (or platen) material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// A name for outputs.
    pub name: String,
    /// Density ρ (kg/m³), within `bounds::DENSITY`. Aluminium: 2700.
    #[schemars(range(min = bounds::DENSITY.0, max = bounds::DENSITY.1))]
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
    /// μ for that pair (dimensionless, ≥ 0).
    #[schemars(range(min = 0.0))]
    pub coefficient: f64,
}

/// Friction coefficients per pair of materials (MODEL.md §5: μ is not in
/// the paper; default 0.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    /// μ for every pair of materials not listed in `pairs` (dimensionless, ≥ 0).
    #[schemars(range(min = 0.0))]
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
    /// Out-of-plane length L of every cylinder (m), within `bounds::LENGTH`
    /// (also the bounds of a radius). Paper: 0.06.
    #[schemars(range(min = bounds::LENGTH.0, max = bounds::LENGTH.1))]
    pub length: f64,
    /// Materials; grains and platens refer to them by index. Default: one aluminium.
    pub materials: Vec<Material>,
    /// Coulomb friction coefficients per pair of materials (MODEL.md §5; not
    /// in the paper).
    pub friction: Friction,
    /// The law of intact bonds.
    pub bond_law: BondLawKind,
    /// The rupture criterion of bonds.
    pub criterion: CriterionKind,
    /// The law of contacts (broken bonds and touching grains, and platens).
    pub contact_law: ContactLawKind,
    /// Time step (s). Unset: `dt_fraction` × the stable step. Refused above
    /// `MAX_DT_FRACTION` (0.4) × the stable step (s, > 0).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub dt: Option<f64>,
    /// Fraction of the stable step 2/sqrt(λ_bound) used when `dt` is unset,
    /// λ_bound the Gershgorin bound on the largest eigenvalue of the bonds'
    /// and contacts' stiffness over the grains' masses and inertias
    /// (docs/theory.md, time step), at most 0.4. Default 0.35: for the paper's
    /// sample 1.27e-6 s, an energy error of a free patch under 9% over 40 ms
    /// (docs/guide.md, time step) (dimensionless, in (0, 0.4]).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    #[schemars(range(max = MAX_DT_FRACTION))]
    pub dt_fraction: f64,
    /// Local (non-viscous) damping coefficient α of grain motion, 0 ≤ α < 1;
    /// 0 switches damping off; it vanishes at equilibrium (docs/theory.md)
    /// (dimensionless, in [0, 1)).
    #[schemars(range(min = 0.0))]
    #[schemars(extend("exclusiveMaximum" = 1.0))]
    pub local_damping: f64,
    /// Gravity (m/s²).
    pub gravity: [f64; 2],
    /// Verlet skin of the neighbour search, as a fraction of the smallest
    /// radius: candidate pairs are those within R_i + R_j + skin, rebuilt
    /// when a grain has moved by half the skin (or a bond broke). Results do
    /// not depend on it; only the speed does (dimensionless, > 0).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub skin_fraction: f64,
    /// Grains are renumbered in space (Morton order) every this many steps
    /// for cache locality (and once at the start); their ids, and so bonds,
    /// events and outputs, are unchanged. 0 never sorts; samples under 1 024
    /// grains are never sorted (steps).
    pub sort_interval: u64,
    /// Divergence check on the energy balance: every 256 steps the run stops
    /// with an error when |balance error| exceeds this fraction of the energy
    /// in play, the largest so far at these checks of the sum of kinetic,
    /// elastic, |gravity potential|, dissipated (friction, damping, damage,
    /// rupture), |external work|, |bonds' non-potential work| and |initial
    /// energy|, and never less than `sim::energy_noise_floor`. The fraction is at
    /// most 1 by construction; 0.5 (the default) means energy from nowhere
    /// as large as all the rest: the engine's tests stay below 0.017 and the
    /// paper's compression below 0.0011, an unstable run tends to 1. 0
    /// switches the check off (dimensionless, in [0, 1)).
    #[schemars(range(min = 0.0))]
    #[schemars(extend("exclusiveMaximum" = 1.0))]
    pub max_energy_error: f64,
}

/// The bounds of the inputs that size the state or derive from it (a
/// density of 1e300 gives a time step of 1e142 s): far beyond any physical
/// sample, within what f64 arithmetic on them keeps finite.
pub mod bounds {
    /// Density (kg/m³): from 1e-6 (a gas is 1) to 1e12 (density scaling of
    /// quasi-static runs by 1e8 and more).
    pub const DENSITY: (f64, f64) = (1e-6, 1e12);
    /// Out-of-plane length and grain radius (m).
    pub const LENGTH: (f64, f64) = (1e-9, 1e6);
    /// The largest coordinate of a grain centre or platen point (m).
    pub const COORDINATE: f64 = 1e9;
    /// The number of materials (an index is stored in 16 bits).
    pub const MATERIALS: usize = 1 << 16;
    /// The number of grains a generator is asked for (a scenario's
    /// `sample.count`, the benchmark's lattice, a deposition): 1e7 discs take
    /// about 3 GB (about 300 B a disc); more is refused before allocating.
    pub const GRAINS: usize = 10_000_000;
}

/// A number for a message: as written below 1e6 and above 1e-4 (in magnitude), else in e notation.
pub fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// Whether `v` is within [lo, hi] (false for NaN).
pub fn within(v: f64, (lo, hi): (f64, f64)) -> bool {
    v >= lo && v <= hi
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
            max_energy_error: 0.5,
        }
    }
}

impl Config {
    /// Gravity as a vector (m/s²).
    pub fn gravity_vector(&self) -> Vector {
        Vector::new(self.gravity[0], self.gravity[1])
    }

    /// Reads a config from JSON, naming the key at fault on error.
    pub fn from_json(s: &str) -> Result<Self> {
        let de = &mut serde_json::Deserializer::from_str(s);
        let c: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let field = if path.is_empty() || path == "." {
                "config".to_string()
            } else {
                within_law(s, path, &e.inner().to_string())
            };
            Error::invalid(
                field,
                e.inner().to_string(),
                "a valid grainlink config (see the schema; JSON has no NaN or infinity)",
            )
        })?;
        c.validate()?;
        Ok(c)
    }

    pub fn validate(&self) -> Result<()> {
        let (l0, l1) = bounds::LENGTH;
        if !within(self.length, bounds::LENGTH) {
            return Err(Error::invalid(
                "length",
                shown(self.length),
                format!("a finite out-of-plane length > 0 (m), from {l0:e} to {l1:e}"),
            ));
        }
        if self.materials.is_empty() {
            return Err(Error::invalid("materials", "[]", "at least one material"));
        }
        if self.materials.len() > bounds::MATERIALS {
            return Err(Error::invalid(
                "materials",
                format!("{} materials", self.materials.len()),
                format!("at most {}", bounds::MATERIALS),
            ));
        }
        let (d0, d1) = bounds::DENSITY;
        for (k, m) in self.materials.iter().enumerate() {
            if !within(m.density, bounds::DENSITY) {
                return Err(Error::invalid(
                    format!("materials[{k}].density"),
                    shown(m.density),
                    format!("a finite density > 0 (kg/m³), from {d0:e} to {d1:e}"),
                ));
            }
        }
        let fr_ok = |v: f64| v >= 0.0 && v.is_finite();
        if !fr_ok(self.friction.default) {
            return Err(Error::invalid("friction.default", self.friction.default, "a finite coefficient ≥ 0"));
        }
        for (k, p) in self.friction.pairs.iter().enumerate() {
            if !fr_ok(p.coefficient) {
                return Err(Error::invalid(
                    format!("friction.pairs[{k}].coefficient"),
                    p.coefficient,
                    "a finite coefficient ≥ 0",
                ));
            }
            for &m in &p.materials {
                if m >= self.materials.len() {
                    return Err(Error::invalid(
                        format!("friction.pairs[{k}].materials"),
                        m,
                        format!("a material index below {}", self.materials.len()),
                    ));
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
            return Err(Error::invalid(
                "dt_fraction",
                self.dt_fraction,
                format!("a fraction in (0, {MAX_DT_FRACTION}]"),
            ));
        }
        if !(0.0..1.0).contains(&self.local_damping) {
            return Err(Error::invalid("local_damping", self.local_damping, "a coefficient in [0, 1)"));
        }
        if !(self.skin_fraction > 0.0 && self.skin_fraction.is_finite()) {
            return Err(Error::invalid(
                "skin_fraction",
                self.skin_fraction,
                "a finite fraction > 0 of the smallest radius",
            ));
        }
        if !(self.gravity[0].is_finite() && self.gravity[1].is_finite()) {
            return Err(Error::invalid("gravity", format!("{:?}", self.gravity), "finite components (m/s²)"));
        }
        if !(0.0..1.0).contains(&self.max_energy_error) {
            return Err(Error::invalid(
                "max_energy_error",
                self.max_energy_error,
                "a fraction in [0, 1) of the energy in play (0: no check)",
            ));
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

/// The key at fault inside a law (`bond_law`, `criterion`, `contact_law`):
/// serde reads a law's fields from a buffer after its `type` tag, which
/// loses the path below the law. The field whose removal changes the error
/// is the one at fault (laws' fields have defaults); `path` as it is
/// otherwise. Only on the error path: a few reads of a small document.
fn within_law(json: &str, path: String, message: &str) -> String {
    if !["bond_law", "criterion", "contact_law"].contains(&path.as_str()) {
        return path;
    }
    let Ok(doc) = serde_json::from_str::<serde_json::Value>(json) else { return path };
    let Some(law) = doc.get(&path).and_then(|v| v.as_object()) else { return path };
    let base = |m: &str| m.split(" at line ").next().unwrap_or_default().to_string();
    let message = base(message);
    for key in law.keys().filter(|k| *k != "type") {
        let mut edited = doc.clone();
        edited[&path].as_object_mut().map(|o| o.remove(key));
        match serde_json::from_value::<Config>(edited) {
            Err(e) if base(&e.to_string()) == message => {}
            _ => return format!("{path}.{key}"),
        }
    }
    path
}

/// The JSON schema of the config, with every field's doc, default and bounds.
pub fn config_schema() -> String {
    serde_json::to_string_pretty(&schemars::schema_for!(Config)).expect("schema serialises")
}

/// The JSON schemas of what the engine reports, by name: `BondBroken` (a
/// rupture event) and `EnergyReport`, with every field's doc and unit.
pub fn output_schema() -> String {
    let schemas = serde_json::json!({
        "BondBroken": schemars::schema_for!(crate::events::BondBroken),
        "EnergyReport": schemars::schema_for!(crate::energy::EnergyReport),
    });
    serde_json::to_string_pretty(&schemas).expect("schema serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The schema carries the bounds `validate` enforces (the Python
    /// package's only source of them): at each inclusive bound a config is
    /// valid, just past it (or at an exclusive bound) it is refused.
    #[test]
    fn the_schema_states_the_bounds_validate_enforces() {
        let schema: serde_json::Value = serde_json::from_str(&config_schema()).unwrap();
        let p = &schema["properties"];
        assert_eq!(p["length"]["minimum"], bounds::LENGTH.0);
        assert_eq!(p["length"]["maximum"], bounds::LENGTH.1);
        assert_eq!(p["dt_fraction"]["maximum"], MAX_DT_FRACTION);
        assert_eq!(p["local_damping"]["exclusiveMaximum"], 1.0);
        assert_eq!(schema["$defs"]["Material"]["properties"]["density"]["maximum"], bounds::DENSITY.1);
        let with = |f: &dyn Fn(&mut Config)| {
            let mut c = Config::default();
            f(&mut c);
            c.validate()
        };
        assert!(with(&|c| c.length = bounds::LENGTH.1).is_ok());
        assert!(with(&|c| c.length = bounds::LENGTH.1 * (1.0 + f64::EPSILON)).is_err());
        assert!(with(&|c| c.materials[0].density = bounds::DENSITY.0).is_ok());
        assert!(with(&|c| c.materials[0].density = bounds::DENSITY.0 * (1.0 - f64::EPSILON)).is_err());
        assert!(with(&|c| c.dt_fraction = MAX_DT_FRACTION).is_ok());
        assert!(with(&|c| c.dt_fraction = 0.0).is_err());
        assert!(with(&|c| c.local_damping = 1.0).is_err());
        assert!(with(&|c| c.max_energy_error = 1.0).is_err());
    }

    /// The reports' schemas list every field the engine writes.
    #[test]
    fn the_output_schema_has_every_field_of_the_reports() {
        let s: serde_json::Value = serde_json::from_str(&output_schema()).unwrap();
        let energy = serde_json::to_value(crate::energy::EnergyReport::default()).unwrap();
        for key in energy.as_object().unwrap().keys() {
            assert!(s["EnergyReport"]["properties"].get(key).is_some(), "{key}");
        }
        assert!(s["BondBroken"]["properties"].get("zeta").is_some());
    }
}
