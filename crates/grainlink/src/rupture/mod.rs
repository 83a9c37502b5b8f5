//! Rupture criteria (MODEL.md §4), separate from the bond laws. ζ is
//! evaluated with the loads, in the bond pass's vector lanes
//! (`sim/bond_block.rs`): each bond's law decides from ζ (the brittle law:
//! ζ ≥ 0) or from its memory (the softening law: damage complete) whether
//! it fails, and the bond is flagged. Only when a bond was flagged does the
//! rupture pass run after the loads (`sim/rupture_pass.rs`): it walks the bonds in
//! storage order, breaks each flagged one for good, recomputes its loads,
//! terms and ζ from the state for its `BondBroken` event, and then sorts the
//! step's events by bond id.
//!
//! The paper says several criterion forms were tried and the paraboloid kept;
//! the criterion is a choice of the material. Built in: the paper's
//! paraboloid, a linear interaction sum (as LAMMPS's BPM package), separate
//! thresholds, and Mohr–Coulomb with a tension cut-off.

pub mod linear_sum;
pub mod mohr_coulomb;
pub mod paraboloid;
pub mod separate;

use crate::error::{Error, Result};
pub use crate::loads::{BondLoads, LoadFactor};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use linear_sum::LinearSum;
pub use mohr_coulomb::MohrCoulomb;
pub use paraboloid::Paraboloid;
pub use separate::SeparateThresholds;

/// A rupture criterion κ(f_n, f_t, M_γ) = 0, Eq. (3), written as a value
/// ζ: the bond holds while ζ < 0 and breaks when ζ ≥ 0; and its load
/// factor s (`LoadFactor`), all a bond law with damage reads of it.
pub trait RuptureCriterion: LoadFactor + Sync + Send {
    /// The criterion's three terms, from the normal force, the tangential
    /// force and the moment (dimensionless).
    fn terms(&self, loads: &BondLoads) -> [f64; 3];
    /// ζ from the terms (< 0 holds, ≥ 0 breaks).
    fn zeta(&self, terms: &[f64; 3]) -> f64;
    fn validate(&self) -> Result<()>;
}

/// A criterion through a reference is the criterion (so that a wrapper such as
/// [`StrengthScaled`] can hold a `&dyn RuptureCriterion`).
impl<C: RuptureCriterion + ?Sized> RuptureCriterion for &C {
    #[inline(always)]
    fn terms(&self, loads: &BondLoads) -> [f64; 3] {
        (**self).terms(loads)
    }
    #[inline(always)]
    fn zeta(&self, terms: &[f64; 3]) -> f64 {
        (**self).zeta(terms)
    }
    fn validate(&self) -> Result<()> {
        (**self).validate()
    }
}

impl<C: LoadFactor + ?Sized> LoadFactor for &C {
    #[inline(always)]
    fn load_factor(&self, loads: &BondLoads) -> f64 {
        (**self).load_factor(loads)
    }
}

/// The criterion of one bond whose strengths are `factor` × the criterion's
/// (a per-bond strength factor k, `Bonds::strength_factor`): every built-in
/// criterion is homogeneous of degree 0 in (loads, strengths) together — the
/// paraboloid of Eq. (5), MODEL.md §4, gives ζ(f/k; S) = (f_t/(k f_t^r))² +
/// (M_γ/(k M_γ^r))² + f_n/(k f_n^r) − 1 = ζ(f; kS), and so do the linear sum,
/// the separate thresholds and Mohr–Coulomb (cohesion, tension cut-off and
/// moment threshold scaled; the friction coefficient, a ratio, is not) — so the
/// criterion of strengths kS is evaluated on the loads × 1/k, and the law's
/// authors write nothing for it. k = 1 gives the criterion's bits.
#[derive(Clone, Copy, Debug)]
pub struct StrengthScaled<C> {
    pub criterion: C,
    /// 1/k, the inverse of the bond's strength factor.
    pub inv_factor: f64,
}

impl<C> StrengthScaled<C> {
    /// The criterion `criterion` with its strengths scaled by `factor` (> 0).
    #[inline(always)]
    pub fn new(criterion: C, factor: f64) -> Self {
        StrengthScaled { criterion, inv_factor: 1.0 / factor }
    }
}

/// The loads × `s`, each component.
#[inline(always)]
pub fn scaled_loads(l: &BondLoads, s: f64) -> BondLoads {
    BondLoads { normal_force: l.normal_force * s, tangential_force: l.tangential_force * s, moment: l.moment * s }
}

impl<C: RuptureCriterion> RuptureCriterion for StrengthScaled<C> {
    #[inline(always)]
    fn terms(&self, loads: &BondLoads) -> [f64; 3] {
        self.criterion.terms(&scaled_loads(loads, self.inv_factor))
    }
    #[inline(always)]
    fn zeta(&self, terms: &[f64; 3]) -> f64 {
        self.criterion.zeta(terms)
    }
    fn validate(&self) -> Result<()> {
        self.criterion.validate()
    }
}

impl<C: LoadFactor> LoadFactor for StrengthScaled<C> {
    #[inline(always)]
    fn load_factor(&self, loads: &BondLoads) -> f64 {
        self.criterion.load_factor(&scaled_loads(loads, self.inv_factor))
    }
}

/// Checks that named strengths are > 0 (inf allowed).
pub(crate) fn check_strengths(values: &[(&str, f64)]) -> Result<()> {
    for &(name, v) in values {
        if !(v > 0.0) || v.is_nan() {
            return Err(Error::invalid(format!("criterion.{name}"), v, "a strength > 0 (N or N·m; inf allowed)"));
        }
    }
    Ok(())
}

/// The built-in criteria, chosen by `type`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum CriterionKind {
    /// The paper's paraboloid, Eq. (5).
    Paraboloid(Paraboloid),
    /// Linear interaction sum f_n/f_n^r + |f_t|/f_t^r + |M|/M^r ≥ 1 (as LAMMPS BPM).
    LinearSum(LinearSum),
    /// Separate thresholds: any of f_n/f_n^r, |f_t|/f_t^r, |M|/M^r ≥ 1.
    SeparateThresholds(SeparateThresholds),
    /// Mohr–Coulomb in shear with a tension cut-off and a moment threshold.
    MohrCoulomb(MohrCoulomb),
}

impl Default for CriterionKind {
    fn default() -> Self {
        CriterionKind::Paraboloid(Paraboloid::default())
    }
}

impl CriterionKind {
    /// Every built-in criterion, each with its default parameters, in the
    /// order of the enum (read from the enum's schema by
    /// `bond::variants_with_defaults`, so a new variant is listed by itself).
    pub fn all_defaults() -> Vec<Self> {
        crate::bond::variants_with_defaults()
    }

    pub fn as_dyn(&self) -> &dyn RuptureCriterion {
        match self {
            CriterionKind::Paraboloid(c) => c,
            CriterionKind::LinearSum(c) => c,
            CriterionKind::SeparateThresholds(c) => c,
            CriterionKind::MohrCoulomb(c) => c,
        }
    }
    pub fn validate(&self) -> Result<()> {
        self.as_dyn().validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every criterion: the pure thresholds lie on its surface (ζ = 0, s = 1),
    /// ζ and s − 1 have the same sign, and s is homogeneous of degree 1.
    #[test]
    fn contract_of_every_criterion() {
        let all = CriterionKind::all_defaults();
        assert_eq!(
            all,
            [
                CriterionKind::Paraboloid(Paraboloid::default()),
                CriterionKind::LinearSum(LinearSum::default()),
                CriterionKind::SeparateThresholds(SeparateThresholds::default()),
                CriterionKind::MohrCoulomb(MohrCoulomb::default()),
            ]
        );
        let l = |n: f64, t: f64, m: f64| BondLoads { normal_force: n, tangential_force: t, moment: m };
        for c in &all {
            let c = c.as_dyn();
            for pure in
                [l(1500.0, 0.0, 0.0), l(0.0, 900.0, 0.0), l(0.0, -900.0, 0.0), l(0.0, 0.0, 2.9), l(0.0, 0.0, -2.9)]
            {
                assert!(c.zeta(&c.terms(&pure)).abs() < 1e-12, "{:?}", c.terms(&pure));
                assert!((c.load_factor(&pure) - 1.0).abs() < 1e-12);
            }
            let mut seed = 3u64;
            for _ in 0..2000 {
                let mut r = || {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
                };
                let x = l(3000.0 * r(), 1800.0 * r(), 6.0 * r());
                let s = c.load_factor(&x);
                let z = c.zeta(&c.terms(&x));
                if (s - 1.0).abs() > 1e-9 {
                    assert_eq!(z >= 0.0, s >= 1.0, "ζ = {z}, s = {s} at {x:?}");
                }
                let y = l(2.5 * x.normal_force, 2.5 * x.tangential_force, 2.5 * x.moment);
                assert!((c.load_factor(&y) - 2.5 * s).abs() < 1e-9 * s.max(1.0));
                if s > 0.0 {
                    let on = l(x.normal_force / s, x.tangential_force / s, x.moment / s);
                    assert!(c.zeta(&c.terms(&on)).abs() < 1e-9, "loads / s lie on the surface");
                }
            }
        }
    }
}
