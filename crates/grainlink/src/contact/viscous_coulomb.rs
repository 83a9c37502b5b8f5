//! The paper's contact: Signorini as a stiff penalty and Coulomb friction as
//! a force–velocity relation, regularised near zero sliding velocity.
//!
//! Source: Delenne et al. (2002) §2 ("La loi de Coulomb est utilisée sous la
//! forme d'une relation force-vitesse"); MODEL.md §5.

use super::{penalty_energy, penalty_normal_force, ContactKinematics, ContactLaw, ContactLoads, ContactMemory};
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

/// The sliding velocity a contact would have at its next evaluation
/// without its own friction (m/s): the sliding velocity `w` now, plus the
/// change the other loads made over the last step (w − w_prev + a·f_prev,
/// `a` = mobility·dt the sliding velocity one newton of friction takes in a
/// step), taken as the change they make over this one. A contact new this
/// step (its memory all zero) has no past: w itself.
#[inline]
pub fn predicted_sliding_velocity(w: f64, memory: &ContactMemory, a: f64) -> f64 {
    if memory.sliding_velocity == 0.0 && memory.friction == 0.0 {
        w
    } else {
        w + (w - memory.sliding_velocity) + a * memory.friction
    }
}

/// Coulomb friction as a regularised force–velocity relation (MODEL.md §5),
/// |f_t| = μ f_n · min(|v| / v_reg, 1) along the sliding, taken at the
/// sliding velocity v = u − a·f_t the contact will have once its own
/// friction has acted for a step (backward Euler; `u` from
/// `predicted_sliding_velocity`, `a` = mobility·dt). Solved exactly:
/// f_t = μ f_n · clamp(u / (v_reg + μ f_n a), −1, 1). Explicit, the law is
/// stable only for μ f_n a < v_reg, which loaded contacts exceed by two
/// orders of magnitude: the friction could not hold a sticking contact and
/// the grain crept at about a·F/2. Backward Euler holds it at the law's own
/// creep v_reg·F/(μ f_n).
#[inline]
pub fn regularised_coulomb_friction(
    friction: f64,
    normal_force: f64,
    regularisation_velocity: f64,
    u: f64,
    a: f64,
) -> f64 {
    let cap = friction * normal_force;
    if cap <= 0.0 {
        return 0.0;
    }
    cap * (u / (regularisation_velocity + cap * a)).clamp(-1.0, 1.0)
}

/// The friction of a contact whose bodies touch `n` contacts at most: each
/// step moves it 1/(2n) of the way from its last value to the one its own
/// solve asks. The contacts are solved at once, each with the others' last
/// friction (a Jacobi sweep a step). For n sticking contacts on one body,
/// with β = 1 − n·share, the sliding and the error of the summed friction
/// go from step to step by the roots of λ² − 2βλ + β = 0, which settle
/// only for −1/3 < β < 1: a share of 1/n (β = 0) is
/// the fastest but leaves no margin for what the count does not see — a
/// grain's bonds answer the friction within the step — and a corner grain
/// of a bonded patch pressed on a platen chattered at ±μ f_n with it
/// (tests/contact_platens.rs). 1/(2n) (β = ½) settles in a few steps with a
/// margin of 8/3. The fixed point — a sticking or steadily sliding contact
/// — is the law's whatever the share.
#[inline]
pub fn relaxed_friction(last: f64, solved: f64, n: u32) -> f64 {
    last + (solved - last) / (2.0 * n.max(1) as f64)
}

impl ContactLaw for ViscousCoulomb {
    #[inline]
    fn loads(&self, k: &ContactKinematics, friction: f64, memory: &mut ContactMemory, dt: f64) -> ContactLoads {
        let f_n = penalty_normal_force(self.normal_stiffness, k.overlap);
        if f_n <= 0.0 {
            *memory = ContactMemory::default();
            return ContactLoads::default();
        }
        let w = k.tangential_velocity;
        let a = k.tangential_mobility * dt;
        let u = predicted_sliding_velocity(w, memory, a);
        let solved = regularised_coulomb_friction(friction, f_n, self.regularisation_velocity, u, a);
        let f_t = relaxed_friction(memory.friction, solved, k.contacts_per_body);
        *memory = ContactMemory { sliding_velocity: w, friction: f_t, ..*memory };
        ContactLoads { normal_force: f_n, tangential_force: f_t, dissipated: f_t * w * dt }
    }
    fn elastic_energy(&self, overlap: f64, _memory: &ContactMemory) -> f64 {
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
            return Err(Error::invalid(
                "contact_law.normal_stiffness",
                self.normal_stiffness,
                "a finite stiffness > 0 (N/m)",
            ));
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
        let mut m = ContactMemory::default();
        let k = ContactKinematics { overlap: -1e-6, tangential_velocity: 1.0, ..Default::default() };
        let f = l.loads(&k, 0.3, &mut m, 1e-6);
        assert_eq!((f.normal_force, f.tangential_force), (0.0, 0.0));
    }

    #[test]
    fn friction_saturates_at_mu_fn() {
        // Sliding steadily at 10 m/s, far above v_reg + μ f_n·a: |f_t| = μ f_n.
        let l = ViscousCoulomb::default();
        let mut m = ContactMemory { sliding_velocity: -10.0, friction: -60.0, ..Default::default() };
        let k = ContactKinematics {
            overlap: 1e-6,
            tangential_velocity: -10.0,
            tangential_mobility: 370.0,
            contacts_per_body: 1,
            ..Default::default()
        };
        let f = l.loads(&k, 0.3, &mut m, 1e-6);
        assert!((f.tangential_force + 0.3 * 200.0).abs() < 1e-9);
        assert!(f.dissipated > 0.0);
    }

    #[test]
    fn friction_is_the_law_at_the_velocity_it_leaves() {
        // Backward Euler: f = μ f_n · sat((u − a f)/v_reg) (MODEL.md §5), so
        // below saturation f = μ f_n (u − a f)/v_reg exactly; with a = 0
        // (driven bodies) the explicit law μ f_n u / v_reg.
        let (mu, f_n, v_reg) = (0.3, 200.0, 1e-4);
        for (u, a) in [(1e-6, 3.7e-4), (2.5e-3, 3.7e-4), (-5e-5, 1e-6), (3e-5, 0.0)] {
            let f = regularised_coulomb_friction(mu, f_n, v_reg, u, a);
            let left = u - a * f;
            assert!(left.abs() < v_reg, "below saturation");
            let law = mu * f_n * left / v_reg;
            assert!((f - law).abs() <= 1e-12 * law.abs().max(1e-300), "u = {u}: {f} against {law}");
        }
        // Far above: μ f_n, opposing.
        assert_eq!(regularised_coulomb_friction(mu, f_n, v_reg, -1.0, 3.7e-4), -mu * f_n);
        assert_eq!(regularised_coulomb_friction(0.0, f_n, v_reg, 1.0, 3.7e-4), 0.0);
    }

    #[test]
    fn the_prediction_adds_the_last_step_of_the_other_loads() {
        // Last step: sliding 1e-3 m/s with 10 N of friction (a = 1e-5 m/s/N:
        // −1e-4 m/s of it); now 1.5e-3 m/s, so the other loads added 6e-4 in
        // the step: predicted 2.1e-3 m/s. A new contact predicts w.
        let m = ContactMemory { sliding_velocity: 1e-3, friction: 10.0, ..Default::default() };
        assert!((predicted_sliding_velocity(1.5e-3, &m, 1e-5) - 2.1e-3).abs() < 1e-15);
        assert_eq!(predicted_sliding_velocity(1.5e-3, &ContactMemory::default(), 1e-5), 1.5e-3);
    }

    #[test]
    fn relaxation_moves_a_share_of_the_way() {
        assert_eq!(relaxed_friction(2.0, 8.0, 1), 5.0);
        assert_eq!(relaxed_friction(2.0, 14.0, 3), 4.0);
        assert_eq!(relaxed_friction(2.0, 8.0, 0), 5.0);
    }
}
