//! The paper's contact: Signorini as a stiff penalty and Coulomb friction as
//! a force–velocity relation, regularised near zero sliding velocity.
//!
//! Source: Delenne et al. (2002) §2 ("La loi de Coulomb est utilisée sous la
//! forme d'une relation force-vitesse"); MODEL.md §5.

use super::{penalty_energy, penalty_normal_force, ContactKinematics, ContactLaw, ContactLoads};
use crate::error::{Error, Result};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// f_n = k_n δ (δ > 0); f_t = min(μ f_n, c_t |v_t|) · sign(v_t), opposing the sliding.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ViscousCoulomb {
    /// k_n, penalty stiffness (N/m). Default 200e6, the joint's compression stiffness.
    pub normal_stiffness: f64,
    /// c_t, regularising viscosity of the friction near zero sliding velocity
    /// (N·s/m): below the sliding speed μ f_n / c_t friction is viscous.
    /// Default 200, about the critical damping 2·sqrt(k_t m) of the paper's grains.
    pub friction_viscosity: f64,
}

impl Default for ViscousCoulomb {
    fn default() -> Self {
        ViscousCoulomb { normal_stiffness: 200e6, friction_viscosity: 200.0 }
    }
}

/// Regularised Coulomb friction as a force–velocity relation (MODEL.md §5):
/// f_t = min(μ f_n, c_t |v_t|) · sign(v_t), along the sliding of the other body.
#[inline]
pub fn regularised_coulomb_friction(friction: f64, normal_force: f64, viscosity: f64, sliding_velocity: f64) -> f64 {
    (friction * normal_force).min(viscosity * sliding_velocity.abs()).copysign(sliding_velocity)
}

impl ContactLaw for ViscousCoulomb {
    #[inline]
    fn loads(&self, k: &ContactKinematics, friction: f64, _memory: &mut f64, dt: f64) -> ContactLoads {
        let f_n = penalty_normal_force(self.normal_stiffness, k.overlap);
        let f_t = if f_n > 0.0 {
            regularised_coulomb_friction(friction, f_n, self.friction_viscosity, k.tangential_velocity)
        } else {
            0.0
        };
        ContactLoads { normal_force: f_n, tangential_force: f_t, dissipated: f_t * k.tangential_velocity * dt }
    }
    fn elastic_energy(&self, overlap: f64, _memory: f64) -> f64 {
        penalty_energy(self.normal_stiffness, overlap)
    }
    fn normal_stiffness(&self) -> f64 {
        self.normal_stiffness
    }
    fn tangential_stiffness(&self) -> f64 {
        0.0
    }
    fn tangential_viscosity(&self) -> f64 {
        self.friction_viscosity
    }
    fn validate(&self) -> Result<()> {
        if !(self.normal_stiffness > 0.0 && self.normal_stiffness.is_finite()) {
            return Err(Error::invalid("contact_law.normal_stiffness", self.normal_stiffness, "a finite stiffness > 0 (N/m)"));
        }
        if !(self.friction_viscosity >= 0.0 && self.friction_viscosity.is_finite()) {
            return Err(Error::invalid("contact_law.friction_viscosity", self.friction_viscosity, "a finite viscosity ≥ 0 (N·s/m)"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_force_when_apart_and_never_tension() {
        let l = ViscousCoulomb::default();
        let mut m = 0.0;
        let k = ContactKinematics { overlap: -1e-6, tangential_velocity: 1.0, ..Default::default() };
        let f = l.loads(&k, 0.3, &mut m, 1e-6);
        assert_eq!((f.normal_force, f.tangential_force), (0.0, 0.0));
    }

    #[test]
    fn friction_saturates_at_mu_fn() {
        let l = ViscousCoulomb::default();
        let mut m = 0.0;
        let k = ContactKinematics { overlap: 1e-6, tangential_velocity: -10.0, ..Default::default() };
        let f = l.loads(&k, 0.3, &mut m, 1e-6);
        assert!((f.tangential_force + 0.3 * 200.0).abs() < 1e-9);
        assert!(f.dissipated > 0.0);
    }
}
