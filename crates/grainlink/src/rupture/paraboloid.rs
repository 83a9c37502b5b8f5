//! The paper's paraboloid rupture criterion, Eq. (5) and Fig. 5.
//!
//! Source: Delenne, El Youssoufi & Bénet (2002), Eq. (5); thresholds measured
//! on doublets, ten trials each (MODEL.md §4). Compression threshold infinite.

use super::{check_strengths, RuptureCriterion};
use crate::error::Result;
use crate::loads::{BondLoads, LoadFactor};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// ζ = (f_t / f_t^rupt)² + (M_γ / M_γ^rupt)² + f_n / f_n^rupt − 1.
/// Open towards compression: f_n < 0 lowers ζ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Paraboloid {
    /// f_n^rupt, rupture force in pure traction (N). Paper: 1500.
    pub tensile_strength: f64,
    /// f_t^rupt, rupture force in pure shear (N). Paper: 900.
    pub shear_strength: f64,
    /// M_γ^rupt, rupture moment in pure torque (N·m). Paper: 2.9.
    pub moment_strength: f64,
}

impl Default for Paraboloid {
    fn default() -> Self {
        Paraboloid { tensile_strength: 1500.0, shear_strength: 900.0, moment_strength: 2.9 }
    }
}

impl RuptureCriterion for Paraboloid {
    /// The three terms of Eq. (5): [f_n/f_n^r, (f_t/f_t^r)², (M/M^r)²].
    #[inline]
    fn terms(&self, l: &BondLoads) -> [f64; 3] {
        let t = l.tangential_force * (1.0 / self.shear_strength);
        let m = l.moment * (1.0 / self.moment_strength);
        [l.normal_force * (1.0 / self.tensile_strength), t * t, m * m]
    }

    /// Eq. (5): ζ = Σ terms − 1.
    #[inline]
    fn zeta(&self, terms: &[f64; 3]) -> f64 {
        terms[0] + terms[1] + terms[2] - 1.0
    }

    fn validate(&self) -> Result<()> {
        check_strengths(&[
            ("tensile_strength", self.tensile_strength),
            ("shear_strength", self.shear_strength),
            ("moment_strength", self.moment_strength),
        ])
    }
}

impl LoadFactor for Paraboloid {
    /// s with ζ(loads/s) = 0: s² − a s − b = 0, a = f_n/f_n^r,
    /// b = (f_t/f_t^r)² + (M/M^r)², so s = (a + sqrt(a² + 4b)) / 2.
    #[inline]
    fn load_factor(&self, l: &BondLoads) -> f64 {
        let t = self.terms(l);
        let (a, b) = (t[0], t[1] + t[2]);
        0.5 * (a + (a * a + 4.0 * b).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compression_strengthens() {
        let c = Paraboloid::default();
        let l = BondLoads { normal_force: -1500.0, tangential_force: 900.0, moment: 0.0 };
        assert!(c.zeta(&c.terms(&l)) < 0.0);
    }

    #[test]
    fn a_mixed_point_of_the_paper_surface() {
        // f_n = 750 N (half the threshold) leaves (f_t/900)² = 0.5: f_t = 636.4 N breaks.
        let c = Paraboloid::default();
        let l = BondLoads { normal_force: 750.0, tangential_force: 900.0 * 0.5f64.sqrt(), moment: 0.0 };
        assert!(c.zeta(&c.terms(&l)).abs() < 1e-12);
    }
}
