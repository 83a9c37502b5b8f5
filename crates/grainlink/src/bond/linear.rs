//! The paper's linear, diagonal, elastic-brittle bond law, Eq. (4).
//!
//! Source: Delenne, El Youssoufi & Bénet (2002), Eq. (4) and the slopes of
//! Fig. 4; MODEL.md §3. Stiffnesses are per bond of a whole cylinder.

use super::{BondKinematics, BondLaw, BondLawSpeedPaths, BondLoads, LoadFactor};
use crate::error::{Error, Result};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Linear elastic-brittle bond, Eq. (4): f_n = Ψ_n d_n (Ψ_n differs in
/// traction and compression), f_t = Ψ_t d_t, M_γ = Ψ_γ γ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LinearElasticBrittle {
    /// Ψ_n in traction, d_n > 0 (N/m). Paper: 10.8e6.
    pub tensile_stiffness: f64,
    /// Ψ_n in compression, d_n < 0 (N/m). Paper: 200e6.
    pub compressive_stiffness: f64,
    /// Ψ_t, shear (N/m). Paper: 4.2e6.
    pub shear_stiffness: f64,
    /// Ψ_γ, relative rotation (N·m/rad). Paper: 101.
    pub rotational_stiffness: f64,
}

impl Default for LinearElasticBrittle {
    fn default() -> Self {
        LinearElasticBrittle {
            tensile_stiffness: 10.8e6,
            compressive_stiffness: 200e6,
            shear_stiffness: 4.2e6,
            rotational_stiffness: 101.0,
        }
    }
}

impl LinearElasticBrittle {
    /// Normal stiffness Ψ_n of Eq. (4) for this normal displacement (N/m).
    #[inline]
    pub fn normal_stiffness(&self, normal_displacement: f64) -> f64 {
        if normal_displacement > 0.0 {
            self.tensile_stiffness
        } else {
            self.compressive_stiffness
        }
    }

    /// Eq. (4): (f_n, f_t, M_γ) = diag(Ψ_n, Ψ_t, Ψ_γ) (d_n, d_t, γ).
    #[inline]
    pub fn elastic_loads(&self, k: &BondKinematics) -> BondLoads {
        BondLoads {
            normal_force: self.normal_stiffness(k.normal_displacement) * k.normal_displacement,
            tangential_force: self.shear_stiffness * k.tangential_displacement,
            moment: self.rotational_stiffness * k.rotation,
        }
    }

    /// U = ½Ψ_n d_n² + ½Ψ_t d_t² + ½Ψ_γ γ² (J), the potential of Eq. (4).
    #[inline]
    pub fn potential(&self, k: &BondKinematics) -> f64 {
        let dn = k.normal_displacement;
        0.5 * (self.normal_stiffness(dn) * dn * dn
            + self.shear_stiffness * k.tangential_displacement * k.tangential_displacement
            + self.rotational_stiffness * k.rotation * k.rotation)
    }
}

impl BondLaw for LinearElasticBrittle {
    /// Nothing: the law is elastic up to its break.
    type Memory = ();

    #[inline]
    fn loads<S: LoadFactor + ?Sized>(&self, k: &BondKinematics, _memory: &mut (), _s: &S) -> (BondLoads, f64) {
        (self.elastic_loads(k), 0.0)
    }

    #[inline]
    fn elastic_energy(&self, k: &BondKinematics, _memory: &()) -> f64 {
        self.potential(k)
    }

    /// Brittle: breaks as soon as the criterion is reached, ζ ≥ 0 (Eq. 5).
    #[inline]
    fn fails(&self, _memory: &(), zeta: f64) -> bool {
        zeta >= 0.0
    }

    fn max_stiffness(&self) -> f64 {
        self.tensile_stiffness.max(self.compressive_stiffness).max(self.shear_stiffness)
    }

    fn rotational_stiffness(&self) -> f64 {
        self.rotational_stiffness
    }

    fn tangential_stiffness(&self) -> f64 {
        self.shear_stiffness
    }

    fn elastic_stiffness(&self) -> super::ElasticStiffness {
        super::ElasticStiffness {
            tensile: self.tensile_stiffness,
            compressive: self.compressive_stiffness,
            shear: self.shear_stiffness,
            rotational: self.rotational_stiffness,
        }
    }

    fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("tensile_stiffness", self.tensile_stiffness),
            ("compressive_stiffness", self.compressive_stiffness),
            ("shear_stiffness", self.shear_stiffness),
            ("rotational_stiffness", self.rotational_stiffness),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(format!("bond_law.{name}"), v, "a finite stiffness > 0"));
            }
        }
        Ok(())
    }
}

/// The defaults: `loads` is short already.
impl BondLawSpeedPaths for LinearElasticBrittle {}

#[cfg(test)]
mod tests {
    use super::*;

    fn kin(dn: f64, dt: f64, g: f64) -> BondKinematics {
        BondKinematics { normal_displacement: dn, tangential_displacement: dt, rotation: g, ..Default::default() }
    }

    #[test]
    fn loads_are_stiffness_times_displacement() {
        // Expected: Eq. (4) with the paper's slopes (MODEL.md §3).
        let l = LinearElasticBrittle::default();
        let t = l.elastic_loads(&kin(1e-5, 2e-5, 1e-3));
        assert!((t.normal_force - 10.8e6 * 1e-5).abs() < 1e-9);
        assert!((t.tangential_force - 4.2e6 * 2e-5).abs() < 1e-9);
        assert!((t.moment - 101.0 * 1e-3).abs() < 1e-12);
        let c = l.elastic_loads(&kin(-1e-6, 0.0, 0.0));
        assert!((c.normal_force + 200e6 * 1e-6).abs() < 1e-9);
    }

    #[test]
    fn energy_derivative_is_the_load() {
        // f = dU/dd by central differences (the law derives from its potential).
        let l = LinearElasticBrittle::default();
        for &(dn, dt, g) in &[(3e-6, -2e-6, 4e-3), (-2e-6, 1e-6, -1e-3)] {
            let h = 1e-10;
            let f = l.elastic_loads(&kin(dn, dt, g));
            let dudn = (l.potential(&kin(dn + h, dt, g)) - l.potential(&kin(dn - h, dt, g))) / (2.0 * h);
            let dudt = (l.potential(&kin(dn, dt + h, g)) - l.potential(&kin(dn, dt - h, g))) / (2.0 * h);
            let hg = 1e-8;
            let dudg = (l.potential(&kin(dn, dt, g + hg)) - l.potential(&kin(dn, dt, g - hg))) / (2.0 * hg);
            assert!((dudn - f.normal_force).abs() < 1e-6 * f.normal_force.abs());
            assert!((dudt - f.tangential_force).abs() < 1e-6 * f.tangential_force.abs());
            assert!((dudg - f.moment).abs() < 1e-6 * f.moment.abs());
        }
    }
}
