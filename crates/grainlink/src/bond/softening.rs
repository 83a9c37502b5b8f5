//! A softening (ductile) bond law, the extension the paper's discussion asks
//! for: the measured laws are ductile beyond the peak (Delenne et al. 2002,
//! §4; MODEL.md §3). Elastic as Eq. (4) up to the rupture criterion; past
//! it, the loads fall linearly to zero over a given fracture energy.
//!
//! Damage D scales the traction, shear and moment parts: loads
//! = (1 − D) × Eq. (4); compression (d_n < 0) is not damaged (a crack closes).
//! D follows the largest load factor κ reached (the criterion's s of the
//! undamaged loads, 1 at the onset): the damaged load factor (1 − D) κ falls
//! linearly from 1 at κ = 1 to 0 at κ = κ_f, so
//! D = 1 − (κ_f/κ − 1)/(κ_f − 1). Along a proportional path the work to
//! failure is U₀ κ_f, U₀ the elastic energy at the onset: κ_f = G_f / U₀
//! makes it the fracture energy G_f for every mode. Damage never heals;
//! unloading is elastic with the damaged stiffness.

use super::{BondKinematics, BondLaw, BondLawSpeedPaths, BondLoads, LinearElasticBrittle, LoadFactor};
use crate::error::{Error, Result};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Eq. (4), then linear softening over the fracture energy G_f.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LinearSoftening {
    /// Ψ_n in traction (N/m). Paper: 10.8e6.
    pub tensile_stiffness: f64,
    /// Ψ_n in compression (N/m). Paper: 200e6.
    pub compressive_stiffness: f64,
    /// Ψ_t (N/m). Paper: 4.2e6.
    pub shear_stiffness: f64,
    /// Ψ_γ (N·m/rad). Paper: 101.
    pub rotational_stiffness: f64,
    /// G_f, energy a bond dissipates from unloaded to broken on a proportional
    /// path (J). Must exceed the elastic energy at the onset (0.104 J in
    /// traction, 0.096 J in shear, 0.042 J in torque for the paper's bond),
    /// else the bond breaks at the onset as the brittle one. Default 0.5.
    pub fracture_energy: f64,
}

impl Default for LinearSoftening {
    fn default() -> Self {
        let e = LinearElasticBrittle::default();
        LinearSoftening {
            tensile_stiffness: e.tensile_stiffness,
            compressive_stiffness: e.compressive_stiffness,
            shear_stiffness: e.shear_stiffness,
            rotational_stiffness: e.rotational_stiffness,
            fracture_energy: 0.5,
        }
    }
}

/// What the softening law remembers of each bond (MODEL.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SofteningMemory {
    /// Damage D in [0, 1]: the damaged loads are (1 − D) × the elastic ones.
    pub damage: f64,
    /// Largest load factor κ reached (the criterion's s; 1 at the onset of damage).
    pub max_load_factor: f64,
    /// Load factor κ_f at which damage is complete, fixed at the onset.
    pub final_load_factor: f64,
}

impl super::LawMemory for SofteningMemory {
    const WORDS: usize = 3;
    #[inline(always)]
    fn to_words(&self, w: &mut [f64]) {
        (w[0], w[1], w[2]) = (self.damage, self.max_load_factor, self.final_load_factor);
    }
    #[inline(always)]
    fn from_words(w: &[f64]) -> Self {
        SofteningMemory { damage: w[0], max_load_factor: w[1], final_load_factor: w[2] }
    }
}

impl LinearSoftening {
    #[inline]
    fn elastic(&self) -> LinearElasticBrittle {
        LinearElasticBrittle {
            tensile_stiffness: self.tensile_stiffness,
            compressive_stiffness: self.compressive_stiffness,
            shear_stiffness: self.shear_stiffness,
            rotational_stiffness: self.rotational_stiffness,
        }
    }

    /// Damage of linear softening: D = 1 − (κ_f/κ − 1)/(κ_f − 1) for
    /// 1 ≤ κ ≤ κ_f, 0 below, 1 above.
    #[inline]
    pub fn damage(max_load_factor: f64, final_load_factor: f64) -> f64 {
        if max_load_factor <= 1.0 {
            0.0
        } else if max_load_factor >= final_load_factor {
            1.0
        } else {
            1.0 - (final_load_factor / max_load_factor - 1.0) / (final_load_factor - 1.0)
        }
    }

    /// The part of the elastic energy that damage scales: all but compression (J).
    #[inline]
    fn damageable_energy(&self, k: &BondKinematics) -> f64 {
        let dn = k.normal_displacement.max(0.0);
        0.5 * (self.tensile_stiffness * dn * dn
            + self.shear_stiffness * k.tangential_displacement * k.tangential_displacement
            + self.rotational_stiffness * k.rotation * k.rotation)
    }
}

impl BondLaw for LinearSoftening {
    type Memory = SofteningMemory;
    const DAMAGES: bool = true;

    /// Written with selects, no branch and one store of the memory, so that
    /// the bond loop runs in vector lanes (the values are those of the
    /// branches: the onset's κ_f is computed for every bond, kept at the onset).
    #[inline]
    fn loads<S: LoadFactor + ?Sized>(
        &self,
        k: &BondKinematics,
        m: &mut SofteningMemory,
        load_factor: &S,
    ) -> (BondLoads, f64) {
        let elastic = self.elastic().elastic_loads(k);
        let s = load_factor.load_factor(&elastic);
        let old = *m;
        let grows = s > old.max_load_factor;
        // Onset: fix κ_f so the work to failure is G_f along this direction.
        let onset = grows && old.max_load_factor <= 1.0 && s > 1.0;
        let onset_energy = self.elastic().potential(k) / (s * s);
        let final_load_factor =
            if onset { (self.fracture_energy / onset_energy).max(1.0) } else { old.final_load_factor };
        let max_load_factor = if grows { s } else { old.max_load_factor };
        let d = if max_load_factor > 1.0 { Self::damage(max_load_factor, final_load_factor) } else { 0.0 };
        let dissipated = (d - old.damage) * self.damageable_energy(k);
        *m = SofteningMemory { damage: d, max_load_factor, final_load_factor };
        let keep = 1.0 - d;
        let loads = BondLoads {
            normal_force: if elastic.normal_force > 0.0 { keep * elastic.normal_force } else { elastic.normal_force },
            tangential_force: keep * elastic.tangential_force,
            moment: keep * elastic.moment,
        };
        (loads, dissipated)
    }

    fn elastic_energy(&self, k: &BondKinematics, m: &SofteningMemory) -> f64 {
        self.elastic().potential(k) - m.damage * self.damageable_energy(k)
    }

    /// Ductile: breaks once fully damaged.
    #[inline]
    fn fails(&self, m: &SofteningMemory, _zeta: f64) -> bool {
        m.damage >= 1.0
    }

    fn damage(&self, m: &SofteningMemory) -> f64 {
        m.damage
    }

    fn check_memory(&self, m: &SofteningMemory) -> std::result::Result<(), &'static str> {
        if (0.0..=1.0).contains(&m.damage) && m.max_load_factor.is_finite() && m.final_load_factor.is_finite() {
            Ok(())
        } else {
            Err("damage in [0, 1] and finite load factors")
        }
    }

    fn max_stiffness(&self) -> f64 {
        self.elastic().max_stiffness()
    }
    fn rotational_stiffness(&self) -> f64 {
        self.rotational_stiffness
    }
    fn tangential_stiffness(&self) -> f64 {
        self.shear_stiffness
    }
    fn elastic_stiffness(&self) -> super::ElasticStiffness {
        self.elastic().elastic_stiffness()
    }
    fn validate(&self) -> Result<()> {
        self.elastic().validate()?;
        if !(self.fracture_energy > 0.0 && self.fracture_energy.is_finite()) {
            return Err(Error::invalid("bond_law.fracture_energy", self.fracture_energy, "a finite energy > 0 (J)"));
        }
        Ok(())
    }
}

/// Its speed path: the loads below the onset of damage.
impl BondLawSpeedPaths for LinearSoftening {
    /// Below the onset (the largest load factor κ ≤ 1, before and after
    /// this step) there is no damage: the loads are Eq. (4)'s, nothing is
    /// dissipated, and the memory only follows κ; no division, no onset.
    #[inline]
    fn loads_below_onset<S: LoadFactor + ?Sized>(
        &self,
        k: &BondKinematics,
        m: &mut SofteningMemory,
        load_factor: &S,
    ) -> (BondLoads, f64, bool) {
        let elastic = self.elastic().elastic_loads(k);
        let s = load_factor.load_factor(&elastic);
        let max_load_factor = if s > m.max_load_factor { s } else { m.max_load_factor };
        *m = SofteningMemory { damage: 0.0, max_load_factor, final_load_factor: m.final_load_factor };
        (elastic, 0.0, max_load_factor <= 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rupture::Paraboloid;

    fn traction(dn: f64) -> BondKinematics {
        BondKinematics { normal_displacement: dn, ..Default::default() }
    }

    #[test]
    fn traction_softens_linearly_and_dissipates_the_fracture_energy() {
        // Expected: the force peaks at f_n^r = 1500 N, falls linearly to 0 at
        // d_f = 2 G_f / f_n^r, and the work done is G_f (triangle area).
        let law = LinearSoftening { fracture_energy: 0.5, ..Default::default() };
        let c = Paraboloid::default();
        let mut m = SofteningMemory::default();
        let (d_peak, d_final) = (1500.0 / 10.8e6, 2.0 * 0.5 / 1500.0);
        let n = 200_000;
        let (mut work, mut dissipated, mut last_f, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
        for s in 1..=n {
            let d = 1.2 * d_final * s as f64 / n as f64;
            let (l, diss) = law.loads(&traction(d), &mut m, &c);
            work += 0.5 * (l.normal_force + last_f) * (1.2 * d_final / n as f64);
            dissipated += diss;
            last_f = l.normal_force;
            peak = peak.max(l.normal_force);
            if (d - 0.5 * (d_peak + d_final)).abs() < 0.6 * d_final / n as f64 {
                assert!((l.normal_force - 750.0).abs() < 1.0, "halfway down the softening branch: {}", l.normal_force);
            }
        }
        assert!((peak - 1500.0).abs() < 0.1);
        assert_eq!(m.damage, 1.0);
        assert!((work - 0.5).abs() < 1e-3 * 0.5, "work {work} J");
        assert!((dissipated - 0.5).abs() < 1e-3 * 0.5, "dissipated {dissipated} J");
    }

    #[test]
    fn below_the_onset_the_short_form_gives_the_laws_bits_and_says_when_it_does_not_hold() {
        // Expected: `loads_below_onset` holds exactly when the largest load
        // factor stays ≤ 1, and then gives the loads, dissipation and memory
        // of `loads` bit for bit (the bond loop relies on it, trait doc).
        use crate::rupture::CriterionKind;
        let law = LinearSoftening { fracture_energy: 0.3, ..Default::default() };
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut uniform = |lo: f64, hi: f64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut held, mut not_held) = (0, 0);
        for criterion in [
            CriterionKind::default(),
            CriterionKind::LinearSum(Default::default()),
            CriterionKind::SeparateThresholds(Default::default()),
            CriterionKind::MohrCoulomb(Default::default()),
        ] {
            let c = criterion.as_dyn();
            for _ in 0..20_000 {
                // Up to 1.5× the threshold in each mode (f_n^r / Ψ_n = 139 µm, …).
                let k = BondKinematics {
                    normal_displacement: uniform(-3e-5, 2.1e-4),
                    tangential_displacement: uniform(-3.2e-4, 3.2e-4),
                    rotation: uniform(-0.04, 0.04),
                    ..Default::default()
                };
                let below = uniform(0.0, 1.0) < 0.7;
                let max = if below { uniform(0.0, 1.0) } else { uniform(1.0, 3.0) };
                let m0 = if below {
                    SofteningMemory { damage: 0.0, max_load_factor: max, final_load_factor: 0.0 }
                } else {
                    SofteningMemory {
                        damage: LinearSoftening::damage(max, 4.0),
                        max_load_factor: max,
                        final_load_factor: 4.0,
                    }
                };
                let (mut full, mut short) = (m0, m0);
                let (loads, dissipated) = law.loads(&k, &mut full, c);
                let (short_loads, short_dissipated, holds) = law.loads_below_onset(&k, &mut short, c);
                assert_eq!(holds, full.max_load_factor <= 1.0, "{k:?} {m0:?}");
                if holds {
                    held += 1;
                    assert_eq!(
                        [loads.normal_force, loads.tangential_force, loads.moment, dissipated].map(f64::to_bits),
                        [short_loads.normal_force, short_loads.tangential_force, short_loads.moment, short_dissipated]
                            .map(f64::to_bits)
                    );
                    assert_eq!(
                        [full.damage, full.max_load_factor, full.final_load_factor].map(f64::to_bits),
                        [short.damage, short.max_load_factor, short.final_load_factor].map(f64::to_bits)
                    );
                } else {
                    not_held += 1;
                }
            }
        }
        assert!(held > 10_000 && not_held > 10_000, "both cases drawn: {held} held, {not_held} not");
    }

    #[test]
    fn unloading_is_elastic_with_the_damaged_stiffness_and_damage_never_heals() {
        let law = LinearSoftening::default();
        let c = Paraboloid::default();
        let mut m = SofteningMemory::default();
        let d1 = 2.0 * 1500.0 / 10.8e6;
        let (l1, _) = law.loads(&traction(d1), &mut m, &c);
        let damage = m.damage;
        assert!(damage > 0.0 && damage < 1.0);
        let (l2, diss) = law.loads(&traction(0.5 * d1), &mut m, &c);
        assert_eq!(m.damage, damage);
        assert_eq!(diss, 0.0);
        assert!((l2.normal_force - 0.5 * l1.normal_force).abs() < 1e-9 * l1.normal_force);
        // Compression is not damaged.
        let (l3, _) = law.loads(&traction(-1e-6), &mut m, &c);
        assert!((l3.normal_force + 200.0).abs() < 1e-9);
    }
}
