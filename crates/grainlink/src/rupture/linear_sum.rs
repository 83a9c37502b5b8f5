//! Linear interaction sum, the form of LAMMPS's BPM package
//! (bond_style bpm/rotational, its breaking criterion), written in the
//! paper's variables.

use super::{check_strengths, RuptureCriterion};
use crate::error::Result;
use crate::loads::{BondLoads, LoadFactor};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// ζ = f_n/f_n^r + |f_t|/f_t^r + |M_γ|/M_γ^r − 1. Compression (f_n < 0)
/// lowers ζ, as in the paraboloid, but the envelope is a pyramid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LinearSum {
    /// f_n^r, traction strength (N). Default: the paper's 1500.
    pub tensile_strength: f64,
    /// f_t^r, shear strength (N). Default: the paper's 900.
    pub shear_strength: f64,
    /// M_γ^r, moment strength (N·m). Default: the paper's 2.9.
    pub moment_strength: f64,
}

impl Default for LinearSum {
    fn default() -> Self {
        LinearSum { tensile_strength: 1500.0, shear_strength: 900.0, moment_strength: 2.9 }
    }
}

impl RuptureCriterion for LinearSum {
    /// [f_n/f_n^r, |f_t|/f_t^r, |M|/M^r].
    #[inline]
    fn terms(&self, l: &BondLoads) -> [f64; 3] {
        [
            l.normal_force * (1.0 / self.tensile_strength),
            l.tangential_force.abs() * (1.0 / self.shear_strength),
            l.moment.abs() * (1.0 / self.moment_strength),
        ]
    }
    /// ζ = Σ terms − 1.
    #[inline]
    fn zeta(&self, t: &[f64; 3]) -> f64 {
        t[0] + t[1] + t[2] - 1.0
    }
    fn validate(&self) -> Result<()> {
        check_strengths(&[
            ("tensile_strength", self.tensile_strength),
            ("shear_strength", self.shear_strength),
            ("moment_strength", self.moment_strength),
        ])
    }
}

impl LoadFactor for LinearSum {
    /// s = Σ terms (already homogeneous of degree 1), at least 0.
    #[inline]
    fn load_factor(&self, l: &BondLoads) -> f64 {
        let t = self.terms(l);
        (t[0] + t[1] + t[2]).max(0.0)
    }
}
