//! The bond pass: the last loads of a step and the second half of velocity
//! Verlet, fused per chunk of grains while the chunk's data are in the cache
//! (MODEL.md §6). Its stages, each a function below:
//!
//! ```text
//! outgoing_bond_loads      the chunk-crossing bonds, in a pass of their own
//! per chunk of grains:
//!   incoming_loads         the crossing bonds whose j is here (first in bond order)
//!   chunk_bond_loads       the chunk's own bonds, by blocks of lanes (Eqs. 1, 4)
//!   damp_and_kick          local damping, then the SECOND HALF KICK of this step
//!   drift_ahead            the FIRST HALF KICK and DRIFT of the next step
//! book                     damage, failures, damping and bond work to the ledger
//! ```
//!
//! Every grain sums weight, contacts, platens and its bonds in bond order on
//! any number of threads (see `bond_chunks.rs`); a chunk's task reads and
//! writes its own grains only, which is what lets it drift them ahead.

use super::bond_block::{Block, BondSource, Lanes, LANES};
use super::hints::{grain_streams, Stream, AHEAD, HINTS_FROM};
use super::Simulation;
use crate::bond::{BondLawSpeedPaths, LawMemory, PairLoad, Poses};
use crate::integrate::{damp_and_kick, kick_drift_chunk};
use crate::math::{Rotation, Vector};
use crate::par::{reduce, Disjoint, Partial, CHUNK};
use crate::rupture::RuptureCriterion;
use crate::simd::InstructionSet;
use crate::state::Masses;

/// The grains of one chunk a task reads and writes (slices of slots o..o+n).
struct ChunkGrains<'a> {
    force: &'a mut [Vector],
    torque: &'a mut [f64],
    velocity: &'a mut [Vector],
    angular_velocity: &'a mut [f64],
    position: &'a mut [Vector],
    angle: &'a mut [f64],
    rotation: &'a mut [Rotation],
}

/// The non-potential part of each grain's bond loads in a chunk
/// (`nonpotential_load`): its work is booked, not applied.
struct NonPotentialSums {
    force: [Vector; CHUNK],
    torque: [f64; CHUNK],
}

/// What every chunk task reads, shared (the bond arrays, the tables of
/// chunk-crossing bonds and their loads, the grains' masses and reference
/// state) and the flags and memories it writes through `Disjoint`.
struct ChunkContext<'a, M> {
    bi: &'a [u32],
    bj: &'a [u32],
    d0: &'a [f64],
    intact: &'a [bool],
    first_bond: &'a [u32],
    outgoing: &'a [u32],
    out_start: &'a [u32],
    incoming: &'a [u32],
    in_start: &'a [u32],
    /// The crossing bonds' loads and their non-potential parts, from `outgoing_bond_loads`.
    load: &'a [PairLoad],
    nonpotential: &'a [PairLoad],
    fails: &'a Disjoint<bool>,
    memory: &'a Disjoint<M>,
    strength_factor: &'a [f64],
    stiffness_factor: &'a [f64],
    radius: &'a [f64],
    reference: &'a [Vector],
    masses: Masses<'a>,
    /// Local damping α, time step (s), gravity (m/s²).
    alpha: f64,
    dt: f64,
    gravity: Vector,
    isa: InstructionSet,
    /// Cache hints (`Stream`) on samples too large for the caches.
    hints: bool,
    streams: [Stream; 10],
    bond_streams: [Stream; 4],
}

impl Simulation {
    /// Bond loads (Eqs. 1, 4), then the end of the load evaluation: each
    /// grain's local damping (when on) and, within a step (`kick`), the
    /// second half kick. Bonds whose law fails are flagged for the rupture
    /// pass; damage energy and damping work are summed by fixed chunks. The
    /// damping's work over this kick goes to the ledger, over the next
    /// step's first kick (the same loads) to `pending_damping`.
    ///
    /// With `drift_ahead`, a chunk's task goes on with the next step's first
    /// half kick and drift of its grains while their data are in the cache
    /// (the same operations on the same values as `kick_drift`, so the same
    /// bits), unless a bond of the step was flagged to break in that chunk or
    /// by the outgoing pass (the rupture pass reads the grains of those bonds
    /// as they are now); the next `kick_drift` does the chunks left.
    pub(super) fn bond_pass<B: BondLawSpeedPaths + Copy, K: RuptureCriterion + Copy>(
        &mut self,
        law: &B,
        criterion: &K,
        kick: bool,
        drift_ahead: bool,
    ) {
        let (par, isa) = (self.parallel(), self.isa);
        let w = &mut self.work;
        if w.chunks.grains != self.grains.len() {
            w.chunks.build(&self.bonds, self.grains.len());
        }
        let g = &mut self.grains;
        let bonds = &mut self.bonds;
        let (fails, memory) = (Disjoint::new(&mut bonds.fails), Disjoint::new(bonds.memory.of_mut::<B::Memory>()));
        let (strength_factor, stiffness_factor) = (&bonds.strength_factor[..], &bonds.stiffness_factor[..]);
        // SAFETY (both passes below): a bond's memory and failure flag are
        // touched, in each pass, only by the task its lanes belong to (the
        // outgoing pass's slice of the table, or the chunk of its grain i).
        let source = BondSource { poses: g.poses(), fails: &fails, memory: &memory, strength_factor, stiffness_factor };
        let ch = &mut w.chunks;
        outgoing_bond_loads(par, isa, &mut w.partial, &source, ch, &bonds.intact, law, criterion);
        let outgoing = reduce(&w.partial);
        let drift_ahead = drift_ahead && kick && outgoing.failing == 0 && w.time_step_breach.is_none();
        let (bi, bj, d0, intact) = (&bonds.i, &bonds.j, &bonds.reference_distance, &bonds.intact);
        let cx = ChunkContext {
            bi,
            bj,
            d0,
            intact,
            first_bond: &w.first_bond,
            outgoing: &ch.outgoing,
            out_start: &ch.out_start,
            incoming: &ch.incoming,
            in_start: &ch.in_start,
            load: &ch.load,
            nonpotential: &ch.nonpotential,
            fails: &fails,
            memory: &memory,
            strength_factor,
            stiffness_factor,
            radius: &g.radius,
            reference: &g.reference_position,
            masses: Masses {
                inv_mass: &g.inv_mass,
                rotates: &g.rotates,
                radius: &g.radius,
                material: &g.material,
                density: &g.density,
                length: g.length,
            },
            alpha: self.config.local_damping,
            dt: self.dt,
            gravity: self.config.gravity_vector(),
            isa,
            hints: g.len() >= HINTS_FROM,
            streams: grain_streams(g),
            bond_streams: [Stream::of(bi), Stream::of(bj), Stream::of(d0), Stream::of(intact)],
        };
        // One task per chunk of grains; it reads and writes its own grains only.
        crate::for_chunks!(
            par,
            w.partial,
            [g.force, g.torque, g.velocity, g.angular_velocity, g.position, g.angle, g.rotation],
            |o: usize,
             ((((((force, torque), velocity), angular_velocity), position), angle), rotation): (
                (((((&mut [Vector], &mut [f64]), &mut [Vector]), &mut [f64]), &mut [Vector]), &mut [f64]),
                &mut [Rotation]
            )| {
                let mut grains = ChunkGrains { force, torque, velocity, angular_velocity, position, angle, rotation };
                // Each task evaluates bonds with its own copies of the law and
                // the criterion: locals the compiler keeps in registers (it
                // cannot see that the flags written through `Disjoint` do not
                // alias a shared copy, and would reload them and redo
                // 1/strength for every bond).
                let (law, criterion, mut p) = (*law, *criterion, Partial::default());
                let mut np = NonPotentialSums { force: [Vector::ZERO; CHUNK], torque: [0.0; CHUNK] };
                cx.incoming_loads(o, &mut grains, &mut np);
                cx.chunk_bond_loads(o, &mut grains, &mut np, &law, &criterion, &mut p);
                cx.damp_and_kick(o, &mut grains, &np, kick, &mut p); // second half kick of this step
                if drift_ahead && p.failing == 0 {
                    cx.drift_ahead(o, &mut grains, &mut p); // first half kick and drift of the next
                }
                p
            }
        );
        let chunks = reduce(&w.partial);
        self.ledger.damage += outgoing.damage + chunks.damage;
        self.ledger.bond_work += chunks.bond_work;
        w.any_fails |= outgoing.failing + chunks.failing > 0;
        self.ledger.damping += chunks.damping_now;
        w.pending_damping = chunks.damping_next;
        w.drift_due.clear();
        if drift_ahead {
            w.drift_due.extend(w.partial.iter().map(|p| !p.drifted));
            w.drifted_step2 = chunks.max_step2;
        }
    }
}

/// The loads of the chunk-crossing ("outgoing") bonds, by blocks of lanes,
/// into the table `ch.load` (and their non-potential parts), a pass of
/// their own before the chunk tasks; the loads of broken bonds are not used.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn outgoing_bond_loads<B: BondLawSpeedPaths + Copy, K: RuptureCriterion + Copy>(
    par: bool,
    isa: InstructionSet,
    partial: &mut Vec<Partial>,
    source: &BondSource<'_, B::Memory>,
    ch: &mut super::bond_chunks::BondChunks,
    intact: &[bool],
    law: &B,
    criterion: &K,
) {
    let (outgoing, out_i, out_j, out_d0) = (&ch.outgoing, &ch.out_i, &ch.out_j, &ch.out_d0);
    crate::for_chunks!(par, partial, [ch.load, ch.nonpotential], |o: usize,
                                                                  (load, nonpotential): (
        &mut [PairLoad],
        &mut [PairLoad]
    )| {
        let (law, criterion, mut p) = (*law, *criterion, Partial::default());
        let mut block = Block::default();
        for (s0, slots) in load.chunks_mut(LANES).enumerate() {
            let (e0, e1) = (o + s0 * LANES, o + s0 * LANES + slots.len());
            let lanes = Lanes {
                bi: &out_i[e0..e1],
                bj: &out_j[e0..e1],
                d0: &out_d0[e0..e1],
                base: 0,
                bond: |l| outgoing[e0 + l] as usize,
            };
            unsafe { block.evaluate(source, lanes, |b| intact[b], &law, &criterion, isa, &mut p) };
            for (l, slot) in slots.iter_mut().enumerate() {
                *slot = block.load(l);
                nonpotential[s0 * LANES + l] = block.nonpotential(l);
            }
        }
        p
    });
}

impl<M: LawMemory> ChunkContext<'_, M> {
    /// The loads of the crossing bonds whose grain j is in the chunk at
    /// slot o: added first, they come before every bond of the chunk in
    /// bond order (their i is smaller).
    #[inline(always)]
    fn incoming_loads(&self, o: usize, g: &mut ChunkGrains<'_>, np: &mut NonPotentialSums) {
        let c = o / CHUNK;
        let (f, t) = (&mut *g.force, &mut *g.torque);
        for &e in &self.incoming[self.in_start[c] as usize..self.in_start[c + 1] as usize] {
            let b = self.outgoing[e as usize] as usize;
            if self.intact[b] {
                let (q, j) = (&self.load[e as usize], self.bj[b] as usize - o);
                f[j] -= q.force_i;
                t[j] += q.torque_j;
                let n = &self.nonpotential[e as usize];
                np.force[j] -= n.force_i;
                np.torque[j] += n.torque_j;
            }
        }
    }

    /// The chunk's own bonds (grain i in the chunk), by blocks of `LANES`,
    /// in the chunk's own poses (a chunk-crossing bond's lane reads grain i
    /// for j: its result is not used, grain i gets the outgoing pass's loads
    /// at its place): all evaluated together in vector lanes (the results of
    /// the broken ones not used either), then added in bond order.
    #[inline(always)]
    fn chunk_bond_loads<B: BondLawSpeedPaths<Memory = M> + Copy, K: RuptureCriterion + Copy>(
        &self,
        o: usize,
        g: &mut ChunkGrains<'_>,
        np: &mut NonPotentialSums,
        law: &B,
        criterion: &K,
        p: &mut Partial,
    ) {
        let (c, n) = (o / CHUNK, g.force.len());
        let end = o + n;
        let (bi, bj, intact) = (self.bi, self.bj, self.intact);
        let poses = Poses {
            position: &*g.position,
            radius: &self.radius[o..end],
            angle: &*g.angle,
            rotation: &*g.rotation,
            reference_position: &self.reference[o..end],
        };
        let source = BondSource {
            poses,
            fails: self.fails,
            memory: self.memory,
            strength_factor: self.strength_factor,
            stiffness_factor: self.stiffness_factor,
        };
        let (f, t) = (&mut *g.force, &mut g.torque[..n]);
        let (gf, gt) = (&mut np.force, &mut np.torque);
        let mut block = Block::default();
        let (b_start, b_end) = (self.first_bond[o] as usize, self.first_bond[end] as usize);
        let mut e = self.out_start[c] as usize;
        for b0 in (b_start..b_end).step_by(LANES) {
            let ahead = b0 + AHEAD * LANES;
            if self.hints && ahead < bi.len() {
                let ahead_end = (ahead + LANES).min(bi.len());
                self.bond_streams.iter().for_each(|s| s.fetch(ahead, ahead_end));
                let (g0, g1) = (bi[ahead] as usize, bi[ahead_end - 1] as usize + 1);
                self.streams.iter().for_each(|s| s.fetch(g0, g1));
            }
            let m = b_end.min(b0 + LANES) - b0;
            let (gi, gj, ok) = (&bi[b0..b0 + m], &bj[b0..b0 + m], &intact[b0..b0 + m]);
            let lanes = Lanes { bi: gi, bj: gj, d0: &self.d0[b0..b0 + m], base: o as u32, bond: |l| b0 + l };
            let counts = |b: usize| intact[b] && (bj[b] as usize) < end;
            unsafe { block.evaluate(&source, lanes, counts, law, criterion, self.isa, p) };
            for l in 0..m {
                let (i, j) = (gi[l] as usize - o, gj[l] as usize - o);
                debug_assert!(i < n);
                let (q, q_np) = if j < n {
                    if !ok[l] {
                        continue;
                    }
                    let (q, q_np) = (block.load(l), block.nonpotential(l));
                    f[j] -= q.force_i;
                    t[j] += q.torque_j;
                    gf[j] -= q_np.force_i;
                    gt[j] += q_np.torque_j;
                    (q, q_np)
                } else {
                    e += 1;
                    if !ok[l] {
                        continue;
                    }
                    (self.load[e - 1], self.nonpotential[e - 1])
                };
                gf[i] += q_np.force_i;
                gt[i] += q_np.torque_i;
                // SAFETY: the chunk's bonds have grain i in the chunk (bonds sorted by i, first_bond).
                unsafe {
                    *f.get_unchecked_mut(i) += q.force_i;
                    *t.get_unchecked_mut(i) += q.torque_i;
                }
            }
        }
    }

    /// The grains' loads are complete: local damping and, within a step
    /// (`kick`), the second half kick v += dt/2 F/m, ω += dt/2 T/I; the
    /// damping's work over this kick and the next, and the non-potential
    /// loads' work, into `p`.
    #[inline(always)]
    fn damp_and_kick(&self, o: usize, g: &mut ChunkGrains<'_>, np: &NonPotentialSums, kick: bool, p: &mut Partial) {
        let (dt, n) = (self.dt, g.force.len());
        let (v, w) = (&mut *g.velocity, &mut *g.angular_velocity);
        let mut work = [[0.0; 2]; CHUNK];
        let (now, next) =
            damp_and_kick(&self.masses, o, g.force, g.torque, v, w, self.alpha, dt, kick, self.isa, &mut work);
        (p.damping_now, p.damping_next) = (p.damping_now + now, p.damping_next + next);
        // The non-potential loads' work over the two half kicks they
        // enter, dt G·v with v the full-step velocity, their mean (½ of
        // it before the first step, which has only the one kick).
        let mut power = 0.0;
        for l in 0..n {
            power += np.force[l].dot(v[l]) + np.torque[l] * w[l];
        }
        p.bond_work += if kick { dt } else { 0.5 * dt } * power;
    }

    /// The next step's first half kick and drift of the chunk's grains, its
    /// loads reset to the weight (`kick_drift_chunk`, as `kick_drift` would
    /// make them: the same bits); the largest squared step into `p`.
    #[inline(always)]
    fn drift_ahead(&self, o: usize, g: &mut ChunkGrains<'_>, p: &mut Partial) {
        p.max_step2 = kick_drift_chunk(
            &self.masses,
            o,
            g.velocity,
            g.angular_velocity,
            g.position,
            g.angle,
            g.rotation,
            g.force,
            g.torque,
            self.dt,
            self.gravity,
            self.isa,
        );
        p.drifted = true;
    }
}
