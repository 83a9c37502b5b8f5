//! The paper's contact: Signorini as a stiff penalty and Coulomb friction as
//! a force–velocity relation, regularised near zero sliding velocity.
//!
//! Source: Delenne et al. (2002) §2 ("La loi de Coulomb est utilisée sous la
//! forme d'une relation force-vitesse"); MODEL.md §5.

use super::{penalty_energy, penalty_normal_force, ContactKinematics, ContactLaw, ContactLoads};
use crate::error::{Error, Result};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// f_n = k_n δ (δ > 0); friction |f_t| = μ f_n · min(|v_t| / v_reg, 1),
/// opposing the sliding: Coulomb's law as a force–velocity relation,
/// regularised below a sliding velocity v_reg small against the loading's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ViscousCoulomb {
    /// k_n, penalty stiffness (N/m). Default 200e6, the joint's compression stiffness.
    pub normal_stiffness: f64,
    /// v_reg, regularisation velocity (m/s): below this sliding velocity the
    /// friction grows linearly with it, above it is μ f_n. Default 1e-4 m/s,
    /// 1% of the paper's platen speed (0.01 m/s) and below the grains'
    /// sliding speeds in its compression (docs/theory.md, the sensitivity
    /// table in docs/validation/delenne2002.md).
    pub regularisation_velocity: f64,
}

impl Default for ViscousCoulomb {
    fn default() -> Self {
        ViscousCoulomb { normal_stiffness: 200e6, regularisation_velocity: 1e-4 }
    }
}

/// Coulomb friction as a regularised force–velocity relation (MODEL.md §5):
/// |f_t| = μ f_n · min(|v_t| / v_reg, 1), along the sliding of the other
/// body. Explicit integration of that law is stable only while the step
/// changes the sliding velocity less than the velocity itself: the force is
/// also held to |v_t| / (2 · mobility · dt), the force that halves the
/// sliding velocity within one step (`mobility` = the contact point's
/// tangential velocity gained per unit impulse, 1/kg). At a sticking
/// contact the cap binds first and the sliding decays geometrically: the
/// contact sticks as well as a step can tell.
#[inline]
pub fn regularised_coulomb_friction(
    friction: f64,
    normal_force: f64,
    regularisation_velocity: f64,
    sliding_velocity: f64,
    mobility: f64,
    dt: f64,
) -> f64 {
    let speed = sliding_velocity.abs();
    let coulomb = friction * normal_force * (speed / regularisation_velocity).min(1.0);
    let stable = speed / (2.0 * mobility * dt); // +inf for a contact of driven bodies
    coulomb.min(stable).copysign(sliding_velocity)
}

impl ContactLaw for ViscousCoulomb {
    #[inline]
    fn loads(&self, k: &ContactKinematics, friction: f64, _memory: &mut f64, dt: f64) -> ContactLoads {
        let f_n = penalty_normal_force(self.normal_stiffness, k.overlap);
        let f_t = if f_n > 0.0 {
            regularised_coulomb_friction(friction, f_n, self.regularisation_velocity, k.tangential_velocity, k.tangential_mobility, dt)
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
    fn validate(&self) -> Result<()> {
        if !(self.normal_stiffness > 0.0 && self.normal_stiffness.is_finite()) {
            return Err(Error::invalid("contact_law.normal_stiffness", self.normal_stiffness, "a finite stiffness > 0 (N/m)"));
        }
        let v = self.regularisation_velocity;
        if !(v > 0.0 && v.is_finite()) {
            return Err(Error::invalid("contact_law.regularisation_velocity", v, "a finite velocity > 0 (m/s)"));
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
        let k = ContactKinematics { overlap: 1e-6, tangential_velocity: -10.0, tangential_mobility: 370.0, ..Default::default() };
        let f = l.loads(&k, 0.3, &mut m, 1e-6);
        assert!((f.tangential_force + 0.3 * 200.0).abs() < 1e-9);
        assert!(f.dissipated > 0.0);
    }

    #[test]
    fn friction_is_linear_in_the_sliding_velocity_below_v_reg() {
        // |f_t| = μ f_n |v_t| / v_reg below v_reg (MODEL.md §5), when one
        // step cannot stop the sliding (a large mobility·dt is not binding).
        let (mu, f_n, v_reg) = (0.3, 200.0, 1e-4);
        for v in [1e-6, 2.5e-5, -5e-5, 9.9e-5] {
            let f = regularised_coulomb_friction(mu, f_n, v_reg, v, 1e-3, 1e-6);
            let expected = mu * f_n * v / v_reg;
            assert!((f - expected).abs() <= 1e-12 * expected.abs(), "v = {v}: {f} against {expected}");
        }
    }

    #[test]
    fn friction_never_more_than_halves_the_sliding_in_one_step() {
        // A heavily loaded contact (μ f_n / v_reg = 6e5 N·s/m) of a paper
        // grain (mobility 3/m ≈ 370 /kg): the cap |v_t| / (2 mobility dt).
        let (mobility, dt, v) = (370.0, 1.3e-6, 5e-5);
        let f = regularised_coulomb_friction(0.3, 200.0, 1e-4, v, mobility, dt);
        assert_eq!(f, v / (2.0 * mobility * dt));
        let dv = f * mobility * dt;
        assert!((dv - 0.5 * v).abs() < 1e-15, "the step takes half the sliding velocity: {dv} of {v}");
        // Driven bodies (mobility 0): no cap.
        assert_eq!(regularised_coulomb_friction(0.3, 200.0, 1e-4, v, 0.0, dt), 0.3 * 200.0 * v / 1e-4);
        assert_eq!(regularised_coulomb_friction(0.3, 200.0, 1e-4, 0.0, 0.0, dt), 0.0);
    }
}
