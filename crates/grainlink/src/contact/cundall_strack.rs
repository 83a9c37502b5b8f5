//! Penalty contact with the elastic–frictional tangential spring of
//! Cundall & Strack (1979): the tangential force is a spring on the
//! accumulated sliding, capped by Coulomb's μ f_n (MODEL.md §5).

use super::{penalty_energy, penalty_normal_force, ContactKinematics, ContactLaw, ContactLoads, ContactMemory};
use crate::error::{Error, Result};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// f_n = k_n δ; s ← s + v_t dt, f_t = k_t s with |f_t| ≤ μ f_n (s is the
/// pair's memory, reset when the bodies part).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CundallStrack {
    /// k_n, penalty stiffness (N/m). Default 200e6.
    pub normal_stiffness: f64,
    /// k_t, tangential spring stiffness (N/m). Default 4.2e6, the joint's shear stiffness.
    pub tangential_stiffness: f64,
}

impl Default for CundallStrack {
    fn default() -> Self {
        CundallStrack { normal_stiffness: 200e6, tangential_stiffness: 4.2e6 }
    }
}

/// The elastic–frictional tangential force (Cundall & Strack 1979):
/// trial f = k_t (s + v_t dt), projected on |f| ≤ μ f_n. Returns
/// (force, new elongation, energy dissipated by sliding). The dissipation is
/// the step's slip times the mean of the old and new forces, ½ k_t (s + s')
/// (s_trial − s'): what the trapezoidal work leaves once the spring's
/// energy change is taken out.
#[inline]
pub fn elastic_frictional_force(
    stiffness: f64,
    friction: f64,
    normal_force: f64,
    elongation: f64,
    increment: f64,
) -> (f64, f64, f64) {
    let trial = elongation + increment;
    let f = stiffness * trial;
    let cap = friction * normal_force;
    if f.abs() <= cap {
        (f, trial, 0.0)
    } else {
        let fc = cap.copysign(f);
        let s = fc / stiffness;
        (fc, s, 0.5 * stiffness * (elongation + s) * (trial - s))
    }
}

impl ContactLaw for CundallStrack {
    #[inline]
    fn loads(&self, k: &ContactKinematics, friction: f64, memory: &mut ContactMemory, dt: f64) -> ContactLoads {
        let f_n = penalty_normal_force(self.normal_stiffness, k.overlap);
        if f_n <= 0.0 {
            memory.spring = 0.0;
            return ContactLoads::default();
        }
        let (f_t, s, diss) = elastic_frictional_force(
            self.tangential_stiffness,
            friction,
            f_n,
            memory.spring,
            k.tangential_velocity * dt,
        );
        memory.spring = s;
        ContactLoads { normal_force: f_n, tangential_force: f_t, dissipated: diss }
    }
    fn elastic_energy(&self, overlap: f64, memory: &ContactMemory) -> f64 {
        penalty_energy(self.normal_stiffness, overlap) + 0.5 * self.tangential_stiffness * memory.spring * memory.spring
    }
    fn normal_stiffness(&self) -> f64 {
        self.normal_stiffness
    }
    fn tangential_stiffness(&self) -> f64 {
        self.tangential_stiffness
    }
    fn validate(&self) -> Result<()> {
        for (name, v) in
            [("normal_stiffness", self.normal_stiffness), ("tangential_stiffness", self.tangential_stiffness)]
        {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(format!("contact_law.{name}"), v, "a finite stiffness > 0 (N/m)"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sticks_below_cap_and_slides_above() {
        // 1 µm of sliding on k_t = 4.2e6 gives 4.2 N < μ f_n = 0.3·200 N: sticks.
        let (f, s, d) = elastic_frictional_force(4.2e6, 0.3, 200.0, 0.0, 1e-6);
        assert!((f - 4.2).abs() < 1e-9 && (s - 1e-6).abs() < 1e-18 && d == 0.0);
        // 1 mm: capped at 60 N, the rest is dissipated.
        let (f, s, d) = elastic_frictional_force(4.2e6, 0.3, 200.0, 0.0, 1e-3);
        assert!((f - 60.0).abs() < 1e-9);
        assert!((d - 0.5 * 60.0 * (1e-3 - s)).abs() < 1e-12, "from rest the mean force is half the cap");
    }
}
