//! The paper's paraboloid rupture criterion, Eq. (5) and Fig. 5.
//!
//! Source: Delenne, El Youssoufi & Bénet (2002), Eq. (5); thresholds measured
//! on doublets, ten trials each (MODEL.md §4). Compression threshold infinite.

use super::RuptureCriterion;
use crate::bond::BondLoads;
use crate::error::{Error, Result};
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
        let t = l.tangential_force / self.shear_strength;
        let m = l.moment / self.moment_strength;
        [l.normal_force / self.tensile_strength, t * t, m * m]
    }

    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("tensile_strength", self.tensile_strength),
            ("shear_strength", self.shear_strength),
            ("moment_strength", self.moment_strength),
        ] {
            if !(v > 0.0) || v.is_nan() {
                return Err(Error::invalid(format!("criterion.{name}"), v, "a strength > 0 (N or N·m; inf allowed)"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rupture::zeta;

    #[test]
    fn pure_thresholds_sit_on_the_surface() {
        // Eq. (5): each pure threshold gives ζ = 0 exactly.
        let c = Paraboloid::default();
        for l in [
            BondLoads { normal_force: 1500.0, tangential_force: 0.0, moment: 0.0 },
            BondLoads { normal_force: 0.0, tangential_force: -900.0, moment: 0.0 },
            BondLoads { normal_force: 0.0, tangential_force: 0.0, moment: 2.9 },
        ] {
            assert!(zeta(&c.terms(&l)).abs() < 1e-14);
        }
    }

    #[test]
    fn compression_strengthens() {
        let c = Paraboloid::default();
        let l = BondLoads { normal_force: -1500.0, tangential_force: 900.0, moment: 0.0 };
        assert!(zeta(&c.terms(&l)) < 0.0);
    }
}
