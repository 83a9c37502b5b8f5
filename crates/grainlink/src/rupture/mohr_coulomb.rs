//! Mohr–Coulomb in shear with a tension cut-off (the usual criterion of
//! cemented-soil and rock joints), and a separate moment threshold.

use super::{check_strengths, RuptureCriterion};
use crate::error::{Error, Result};
use crate::loads::{BondLoads, LoadFactor};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Shear strength c − tan φ · f_n (compression, f_n < 0, raises it), cut
/// off in traction at f_n^r; moment threshold M^r.
/// ζ = max(f_n/f_n^r, |f_t|/(c − tan φ f_n), |M_γ|/M^r) − 1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MohrCoulomb {
    /// f_n^r, tension cut-off (N). Default: the paper's 1500.
    pub tensile_strength: f64,
    /// c, cohesion: shear strength at f_n = 0 (N). Default: the paper's 900.
    pub cohesion: f64,
    /// tan φ, internal friction of the joint (dimensionless, ≥ 0). Default 0.5.
    pub friction: f64,
    /// M^r, moment strength (N·m). Default: the paper's 2.9.
    pub moment_strength: f64,
}

impl Default for MohrCoulomb {
    fn default() -> Self {
        MohrCoulomb { tensile_strength: 1500.0, cohesion: 900.0, friction: 0.5, moment_strength: 2.9 }
    }
}

impl MohrCoulomb {
    /// The Mohr–Coulomb shear strength at this normal force: c − tan φ · f_n (N).
    #[inline]
    pub fn shear_strength(&self, normal_force: f64) -> f64 {
        self.cohesion - self.friction * normal_force
    }
}

impl RuptureCriterion for MohrCoulomb {
    /// [f_n/f_n^r, |f_t|/(c − tan φ f_n), |M|/M^r]; the shear term is +∞
    /// once the strength c − tan φ f_n is exhausted.
    #[inline]
    fn terms(&self, l: &BondLoads) -> [f64; 3] {
        let s = self.shear_strength(l.normal_force);
        let shear = if s > 0.0 { l.tangential_force.abs() / s } else { f64::INFINITY };
        [l.normal_force * (1.0 / self.tensile_strength), shear, l.moment.abs() * (1.0 / self.moment_strength)]
    }
    /// ζ = max(terms) − 1.
    #[inline]
    fn zeta(&self, t: &[f64; 3]) -> f64 {
        t[0].max(t[1]).max(t[2]) - 1.0
    }
    fn validate(&self) -> Result<()> {
        check_strengths(&[
            ("tensile_strength", self.tensile_strength),
            ("cohesion", self.cohesion),
            ("moment_strength", self.moment_strength),
        ])?;
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Err(Error::invalid("criterion.friction", self.friction, "a finite tan φ ≥ 0"));
        }
        Ok(())
    }
}

impl LoadFactor for MohrCoulomb {
    /// s = max(f_n/f_n^r, (|f_t| + tan φ f_n)/c, |M|/M^r): the shear part
    /// solves |f_t|/s = c − tan φ f_n/s.
    #[inline]
    fn load_factor(&self, l: &BondLoads) -> f64 {
        let shear = (l.tangential_force.abs() + self.friction * l.normal_force) / self.cohesion;
        (l.normal_force * (1.0 / self.tensile_strength))
            .max(shear)
            .max(l.moment.abs() * (1.0 / self.moment_strength))
            .max(0.0)
    }
}
