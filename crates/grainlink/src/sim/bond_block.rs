//! Bonds evaluated by blocks of lanes, so that the compiler turns the
//! kinematics, the law and the criterion into vector instructions.
//!
//! A run of up to `LANES` bonds (their slots and d0 read in place from the
//! bond arrays, or from the table of chunk-crossing bonds) goes through one
//! loop over the lanes that calls the same functions as every other place
//! (Eq. 1 `bond_kinematics`, the law, the criterion, `bond_pair_load`),
//! with no branch the compiler cannot turn into a select: it reads the
//! grains' data by vector gathers and runs 2, 4 or 8 bonds per instruction.
//! The loop is compiled for the baseline x86-64, AVX2 and AVX-512 by
//! `simd::run`, the widest the processor has chosen at run time
//! ([`InstructionSet`]); the bits are the same on each (see `simd.rs`,
//! tests/instruction_sets.rs). The block keeps the lanes' outputs until
//! they are added to the grains in bond order.

use crate::bond::{
    bond_ends_unchecked, bond_kinematics, bond_pair_load, nonpotential_load, stiffness_scaled_loads, BondKinematics,
    BondLawSpeedPaths, BondLoads, LawMemory, PairLoad, Poses,
};
use crate::math::Vector;
use crate::par::Disjoint;
use crate::par::Partial;
use crate::rupture::{RuptureCriterion, StrengthScaled};
use crate::simd::{self, InstructionSet};

/// Bonds per block: the block's arrays (≈ 4.5 KB) stay in the L1 cache.
pub(super) const LANES: usize = 64;

/// The outputs of up to `LANES` bonds and their law's memory (of type `M`,
/// the law's own: none for a law without memory).
pub(super) struct Block<M> {
    /// The law's memory of each lane (in and out; only for laws with
    /// damage), by word (`LawMemory::WORDS`): lanes read and write them with
    /// whole vectors.
    memory: LaneMemory<M>,
    out: Outputs,
    /// The non-potential part of each lane's pair load (`nonpotential_load`).
    nonpotential: NonPotential,
    /// Each lane's strength factor (`Bonds::strength_factor`), gathered
    /// only when the bonds have factors; and its stiffness factor.
    strength_factor: [f64; LANES],
    stiffness_factor: [f64; LANES],
}

/// The most f64 words a law's memory may take in the lanes.
const MAX_WORDS: usize = 4;

/// The memories of the lanes, word k of lane l at `words[k][l]`.
struct LaneMemory<M> {
    words: [[f64; LANES]; MAX_WORDS],
    law: std::marker::PhantomData<M>,
}

// Index loops over the words: word k of the memory is array k of the lanes.
#[allow(clippy::needless_range_loop)]
impl<M: LawMemory> LaneMemory<M> {
    #[inline(always)]
    fn get(&self, l: usize) -> M {
        let mut w = [0.0; MAX_WORDS];
        for k in 0..M::WORDS {
            w[k] = self.words[k][l];
        }
        M::from_words(&w)
    }
    #[inline(always)]
    fn set(&mut self, l: usize, m: M) {
        let mut w = [0.0; MAX_WORDS];
        m.to_words(&mut w);
        for k in 0..M::WORDS {
            self.words[k][l] = w[k];
        }
    }
}

/// The non-potential loads of the lanes, by field.
struct NonPotential {
    force: [Vector; LANES],
    ti: [f64; LANES],
    tj: [f64; LANES],
}

/// What the lanes compute: the pair loads, their non-potential part
/// (`nonpotential_load`), the energy dissipated, whether the law fails.
struct Outputs {
    force: [Vector; LANES],
    ti: [f64; LANES],
    tj: [f64; LANES],
    dissipated: [f64; LANES],
    fails: [bool; LANES],
}

impl<M: LawMemory> Default for Block<M> {
    fn default() -> Self {
        let z = [0.0; LANES];
        Block {
            memory: LaneMemory { words: [z; MAX_WORDS], law: std::marker::PhantomData },
            out: Outputs { force: [Vector::ZERO; LANES], ti: z, tj: z, dissipated: z, fails: [false; LANES] },
            nonpotential: NonPotential { force: [Vector::ZERO; LANES], ti: z, tj: z },
            strength_factor: [1.0; LANES],
            stiffness_factor: [1.0; LANES],
        }
    }
}

/// What blocks read and write of the bonds and grains.
pub(super) struct BondSource<'a, M> {
    pub poses: Poses<'a>,
    pub fails: &'a Disjoint<bool>,
    pub memory: &'a Disjoint<M>,
    /// Each bond's strength factor; empty when the bonds are uniform.
    pub strength_factor: &'a [f64],
    /// Each bond's stiffness factor; empty when the bonds are uniform.
    pub stiffness_factor: &'a [f64],
}

/// A run of up to `LANES` bonds: lane l is bond `bond(l)`, between grain
/// slots bi[l] and bj[l] at reference distance d0[l] (slices of the bond
/// arrays, or of the table of outgoing bonds), read in poses that begin at
/// slot `base` (a chunk's own grains, or all of them). A lane whose grain j
/// lies beyond the poses reads grain i for it, and its result is not to be
/// used (a chunk-crossing bond, whose loads the outgoing pass gives).
pub(super) struct Lanes<'a, F: Fn(usize) -> usize> {
    pub bi: &'a [u32],
    pub bj: &'a [u32],
    pub d0: &'a [f64],
    pub base: u32,
    pub bond: F,
}

impl<M: LawMemory> Block<M> {
    /// The pair load of lane `l`, once evaluated.
    #[inline(always)]
    pub fn load(&self, l: usize) -> PairLoad {
        let o = &self.out;
        PairLoad { force_i: o.force[l], torque_i: o.ti[l], torque_j: o.tj[l] }
    }

    /// The non-potential part of lane `l`'s pair load (`nonpotential_load`), once evaluated.
    #[inline(always)]
    pub fn nonpotential(&self, l: usize) -> PairLoad {
        let o = &self.nonpotential;
        PairLoad { force_i: o.force[l], torque_i: o.ti[l], torque_j: o.tj[l] }
    }

    /// Evaluates every lane of `r`; the memory, failure and dissipation of
    /// the lanes whose bond `counts` go back to their bonds and into `p`
    /// (the results of the others are not used: broken bonds, or bonds
    /// another pass evaluates).
    ///
    /// # Safety
    /// The lanes' bonds exist, and no other task touches the counted ones during the pass.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn evaluate<
        B: BondLawSpeedPaths<Memory = M> + Copy,
        K: RuptureCriterion + Copy,
        F: Fn(usize) -> usize,
    >(
        &mut self,
        s: &BondSource<'_, M>,
        r: Lanes<'_, F>,
        counts: impl Fn(usize) -> bool,
        law: &B,
        criterion: &K,
        isa: InstructionSet,
        p: &mut Partial,
    ) {
        let n = r.bi.len();
        assert!(n <= LANES && r.bj.len() == n && r.d0.len() == n);
        const { assert!(M::WORDS <= MAX_WORDS, "a law's memory of more words than the lanes hold") };
        let read_memory = |memory: &mut LaneMemory<M>| (0..n).for_each(|l| memory.set(l, *s.memory.get((r.bond)(l))));
        let (out, g) = (&mut self.out, s.poses);
        let (law, criterion) = (*law, *criterion);
        // Bonds with strength or stiffness factors run the lanes' other form,
        // each lane's criterion scaled (`StrengthScaled`) and its loads
        // (`stiffness_scaled_loads`); uniform bonds the one without. A factor
        // not given stays 1 (the block's own, never written).
        let scaled = !s.strength_factor.is_empty() || !s.stiffness_factor.is_empty();
        if !s.strength_factor.is_empty() {
            (0..n).for_each(|l| self.strength_factor[l] = s.strength_factor[(r.bond)(l)]);
        }
        if !s.stiffness_factor.is_empty() {
            (0..n).for_each(|l| self.stiffness_factor[l] = s.stiffness_factor[(r.bond)(l)]);
        }
        let k = (&self.strength_factor, &self.stiffness_factor);
        // A law with damage runs its shorter form below the onset first, and
        // the whole block again in full (from the memory as it was) if a lane
        // went past it.
        let (mut any, mut full) = (false, true);
        if B::DAMAGES {
            read_memory(&mut self.memory);
            let held;
            (any, held) = if scaled {
                simd::run(
                    isa,
                    #[inline(always)]
                    || {
                        lanes::<B, K, true, true>(
                            out,
                            &mut self.nonpotential,
                            r.bi,
                            r.bj,
                            r.d0,
                            r.base,
                            &mut self.memory,
                            k,
                            g,
                            &law,
                            &criterion,
                        )
                    },
                )
            } else {
                simd::run(
                    isa,
                    #[inline(always)]
                    || {
                        lanes::<B, K, true, false>(
                            out,
                            &mut self.nonpotential,
                            r.bi,
                            r.bj,
                            r.d0,
                            r.base,
                            &mut self.memory,
                            k,
                            g,
                            &law,
                            &criterion,
                        )
                    },
                )
            };
            full = !held;
            if full {
                read_memory(&mut self.memory);
            }
        }
        if full {
            (any, _) = if scaled {
                simd::run(
                    isa,
                    #[inline(always)]
                    || {
                        lanes::<B, K, false, true>(
                            out,
                            &mut self.nonpotential,
                            r.bi,
                            r.bj,
                            r.d0,
                            r.base,
                            &mut self.memory,
                            k,
                            g,
                            &law,
                            &criterion,
                        )
                    },
                )
            } else {
                simd::run(
                    isa,
                    #[inline(always)]
                    || {
                        lanes::<B, K, false, false>(
                            out,
                            &mut self.nonpotential,
                            r.bi,
                            r.bj,
                            r.d0,
                            r.base,
                            &mut self.memory,
                            k,
                            g,
                            &law,
                            &criterion,
                        )
                    },
                )
            };
        }
        if B::DAMAGES || any {
            for l in 0..n {
                let b = (r.bond)(l);
                if !counts(b) {
                    continue;
                }
                if B::DAMAGES {
                    *s.memory.get(b) = self.memory.get(l);
                    p.damage += self.out.dissipated[l];
                }
                if self.out.fails[l] {
                    *s.fails.get(b) = true;
                    p.failing += 1;
                }
            }
        }
    }
}

/// The loop over the lanes: one bond per lane (grain slots bi[l], bj[l]
/// less `base` in the poses, reference distance d0[l]), straight-line code
/// (Eqs. 1, 4 and §3; the law's loads, memory and dissipation — with
/// `BELOW_ONSET`, by the law's shorter form below the onset of damage —;
/// whether the bond fails; with `SCALED`, under the criterion of the lane's
/// strength factor). Returns whether any lane fails, and whether
/// every lane's values held (always, without `BELOW_ONSET`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lanes<B: BondLawSpeedPaths + Copy, K: RuptureCriterion + Copy, const BELOW_ONSET: bool, const SCALED: bool>(
    out: &mut Outputs,
    np: &mut NonPotential,
    bi: &[u32],
    bj: &[u32],
    d0: &[f64],
    base: u32,
    memory: &mut LaneMemory<B::Memory>,
    (strength_factor, stiffness_factor): (&[f64; LANES], &[f64; LANES]),
    g: Poses<'_>,
    law: &B,
    criterion: &K,
) -> (bool, bool) {
    let n = bi.len().min(LANES);
    let (bi, bj, d0) = (&bi[..n], &bj[..n], &d0[..n]);
    let (n_grains, mut any, mut held) = (g.position.len(), false, true);
    // Values, not references: the compiler keeps the parameters in vector
    // registers and picks between two of them by a blend (through a
    // reference it would gather the chosen field from memory).
    let (law, criterion) = (*law, *criterion);
    assert!(
        g.radius.len() == n_grains
            && g.angle.len() == n_grains
            && g.rotation.len() == n_grains
            && g.reference_position.len() == n_grains
    );
    for l in 0..n {
        let (i, j) = (bi[l].wrapping_sub(base) as usize, bj[l].wrapping_sub(base) as usize);
        let j = if j < n_grains { j } else { i };
        debug_assert!(i < n_grains);
        // SAFETY: a bond's slot i is in its poses (bonds are built, restored
        // and renumbered against their grains; a chunk's poses hold the i of
        // its bonds), and j is, or is replaced by i.
        let (a, c) = unsafe { bond_ends_unchecked(g, i, j, d0[l]) };
        let kin = bond_kinematics(&a, &c, d0[l]);
        let mut m = memory.get(l);
        let (bond_loads, dissipated, holds, fails) = if SCALED {
            lane_law::<B, _, BELOW_ONSET, true>(
                &law,
                &kin,
                &mut m,
                &StrengthScaled::new(criterion, strength_factor[l]),
                stiffness_factor[l],
            )
        } else {
            lane_law::<B, K, BELOW_ONSET, false>(&law, &kin, &mut m, &criterion, 1.0)
        };
        memory.set(l, m);
        let q = bond_pair_load(&kin, &bond_loads, a.centre, c.centre);
        (out.force[l], out.ti[l], out.tj[l], out.dissipated[l], out.fails[l]) =
            (q.force_i, q.torque_i, q.torque_j, dissipated, fails);
        let nc = nonpotential_load(&kin, &bond_loads, a.centre);
        (np.force[l], np.ti[l], np.tj[l]) = (nc.force_i, nc.torque_i, nc.torque_j);
        any |= fails;
        held &= holds;
    }
    (any, held)
}

/// One lane's law: its loads (with `STIFFNESS`, × the stiffness factor
/// `c`: only laws without damage are given one), the energy dissipated,
/// whether its values held (with `BELOW_ONSET`, the law's shorter form
/// below the onset of damage) and whether it fails under `criterion`.
#[inline(always)]
fn lane_law<B: BondLawSpeedPaths, K: RuptureCriterion, const BELOW_ONSET: bool, const STIFFNESS: bool>(
    law: &B,
    kin: &BondKinematics,
    m: &mut B::Memory,
    criterion: &K,
    c: f64,
) -> (BondLoads, f64, bool, bool) {
    let (bond_loads, dissipated, holds) = if BELOW_ONSET {
        law.loads_below_onset(kin, m, criterion)
    } else {
        let (bond_loads, dissipated) = law.loads(kin, m, criterion);
        (bond_loads, dissipated, true)
    };
    let bond_loads = if STIFFNESS { stiffness_scaled_loads(&bond_loads, c) } else { bond_loads };
    let fails = law.fails(m, criterion.zeta(&criterion.terms(&bond_loads)));
    (bond_loads, dissipated, holds, fails)
}
