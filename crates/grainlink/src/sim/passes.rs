//! The passes of a step. Grain and bond passes run over fixed chunks (in
//! parallel on several threads); every load on a grain is summed in one
//! fixed order — weight, contacts, platens, bonds in bond order — so the
//! bits do not depend on the number of threads.

use super::bond_block::{Block, BondSource, Lanes, LANES};
use super::hints::{grain_streams, Stream, AHEAD, HINTS_FROM};
use super::Simulation;
use crate::bond::{bond_pair_load, stiffness_scaled_loads, BondLaw, BondLoads, PairLoad, Poses};
use crate::boundary::{platen_contact_kinematics, platen_grain_load};
use crate::contact::{
    contact_pair_load, grain_contact_kinematics, penalty_normal_force, tangential_mobility, ContactLaw, ContactLoads,
    ContactMemory,
};
use crate::events::BondBroken;
use crate::integrate::{damp_and_kick, kick_drift, kick_drift_chunk};
use crate::math::{Rotation, Vector};
use crate::par::Disjoint;
use crate::par::{reduce, Partial, CHUNK};
use crate::rupture::{RuptureCriterion, StrengthScaled};
use crate::state::{inverse_inertia, Grains, Masses};

impl Simulation {
    /// The first half kick and the drift (MODEL.md §6); the loads are reset to
    /// the weight. The chunks the last bond pass already kicked and drifted
    /// (`drift_due` false) are left alone. Returns the largest squared step
    /// of a grain in this drift, by either (m²).
    pub(super) fn kick_drift(&mut self) -> f64 {
        let par = self.parallel();
        let gravity = self.config.gravity_vector();
        let all_done = !self.drift_due.is_empty() && !self.drift_due.contains(&true);
        let max = if all_done {
            0.0
        } else {
            kick_drift(&mut self.grains, self.dt, gravity, &self.drift_due, &mut self.partial, par, self.isa)
        };
        self.drift_due.clear();
        crate::par::max_nan(max, std::mem::take(&mut self.drifted_step2))
    }

    /// Sets every grain's load to its weight (before the first evaluation).
    pub(super) fn reset_loads(&mut self) {
        let g = &mut self.grains;
        let gravity = self.config.gravity_vector();
        for k in 0..g.len() {
            g.force[k] = gravity * g.mass(k);
            g.torque[k] = 0.0;
        }
    }

    /// Contacts now: the Verlet candidates that touch (lists rebuilt when
    /// stale). The tangential spring a contact still held when it opened is
    /// counted as dissipated by friction (in continuous time it would have
    /// slipped away as f_n → 0).
    /// `step2`: the largest squared step of a grain since the last call (m²).
    pub(super) fn detect_contacts<C: ContactLaw>(&mut self, law: &C, step2: f64) {
        self.neighbours.advance(step2);
        // A rupture, a spatial sort or a new engine (a restart) invalidates
        // the lists; grains that moved only make them stale.
        let invalid = !self.neighbours.valid;
        if self.neighbours.stale(&self.grains.position, &self.platens) {
            self.neighbours.rebuild(
                &self.grains,
                &self.bonds,
                &self.first_bond,
                &self.platens,
                self.config.skin_fraction,
            );
            if invalid {
                // The bonds' rows of the stable step, in the grains' slots:
                // they change only when bonds or slots do.
                self.bond_rows_of_intact_bonds();
            }
        }
        let g = &self.grains;
        self.found.clear();
        for &(i, j) in &self.neighbours.candidates {
            let (a, b) = (i as usize, j as usize);
            let reach = g.radius[a] + g.radius[b];
            if (g.position[b] - g.position[a]).norm2() < reach * reach {
                self.found.push((i, j));
            }
        }
        let released = |m: &ContactMemory| law.elastic_energy(0.0, m);
        self.ledger.friction += self.contacts.update(&self.found, released);
        let (platens, candidates) = (&self.platens, &self.neighbours.platen_candidates);
        self.ledger.friction += self.platen_contacts.detect(platens, candidates, &g.position, &g.radius, released);
        count_contacts(&mut self.contact_count, g.len(), &self.contacts.pairs, &self.platen_contacts.list.pairs);
        self.check_contact_stiffness(); // the stable step with this step's contacts
    }

    pub(super) fn clear_platen_loads(&mut self) {
        for p in &mut self.platens {
            p.force = Vector::ZERO;
        }
    }

    /// Grain–grain contact loads (MODEL.md §5), parallel then added in pair order.
    pub(super) fn contact_loads<C: ContactLaw>(&mut self, law: &C) {
        let par = self.parallel() && self.contacts.len() >= CHUNK;
        let g = &self.grains;
        let masses = g.masses();
        let (fr, nm, dt) = (&self.friction, self.n_materials, self.dt);
        let count = &self.contact_count;
        let ct = &mut self.contacts;
        let pairs = &ct.pairs;
        crate::zip_for_each!(par, [ct.kinematics, ct.loads, ct.pair_load, ct.memory], |(
            c,
            (((kin, loads), pl), mem),
        )| {
            let (i, j) = (pairs[c].0 as usize, pairs[c].1 as usize);
            *kin = grain_contact_kinematics(
                g.position[i],
                g.radius[i],
                g.velocity[i],
                g.angular_velocity[i],
                g.position[j],
                g.radius[j],
                g.velocity[j],
                g.angular_velocity[j],
            );
            let (mi, mj) = (masses.inverse_inertia(i), masses.inverse_inertia(j));
            kin.tangential_mobility =
                tangential_mobility(g.inv_mass[i], mi, g.radius[i], g.inv_mass[j], mj, g.radius[j]);
            kin.contacts_per_body = count[i].max(count[j]);
            let mu = fr[g.material[i] as usize * nm + g.material[j] as usize];
            *loads = law.loads(kin, mu, mem, dt);
            *pl = contact_pair_load(kin, loads, g.position[i], g.position[j]);
        });
        let g = &mut self.grains;
        for c in 0..ct.len() {
            let (i, j) = ct.pairs[c];
            scatter(g, i as usize, j as usize, &ct.pair_load[c]);
            self.ledger.friction += ct.loads[c].dissipated;
        }
    }

    /// Grain–platen contact loads, by the same contact law.
    pub(super) fn platen_loads<C: ContactLaw>(&mut self, law: &C) {
        let (fr, nm, dt) = (&self.friction, self.n_materials, self.dt);
        let pc = &mut self.platen_contacts.list;
        let g = &mut self.grains;
        for c in 0..pc.pairs.len() {
            let (w, k) = (pc.pairs[c].0 as usize, pc.pairs[c].1 as usize);
            let p = &mut self.platens[w];
            let mut kin =
                platen_contact_kinematics(p, g.position[k], g.radius[k], g.velocity[k], g.angular_velocity[k]);
            kin.tangential_mobility = tangential_mobility(
                0.0,
                0.0,
                0.0,
                g.inv_mass[k],
                inverse_inertia(g.rotates[k], g.mass(k), g.radius[k]),
                g.radius[k],
            );
            kin.contacts_per_body = self.contact_count[k];
            let mu = fr[p.material as usize * nm + g.material[k] as usize];
            let loads = law.loads(&kin, mu, &mut pc.memory[c], dt);
            let pl = platen_grain_load(&kin, &loads, g.position[k]);
            g.force[k] -= pl.force_i;
            g.torque[k] += pl.torque_j;
            p.force += pl.force_i;
            self.ledger.friction += loads.dissipated;
            pc.kinematics[c] = kin;
            pc.loads[c] = loads;
            pc.pair_load[c] = pl;
        }
    }

    /// Bond loads (Eqs. 1, 4), then the end of the load evaluation: each
    /// grain's local damping (when on) and, within a step (`kick`), the
    /// second half kick. Outgoing bonds first, then one task per chunk of
    /// grains (see `bond_chunks.rs`): every grain sums weight, contacts,
    /// platens and its bonds in bond order on any number of threads. Bonds
    /// whose law fails are flagged for the rupture pass; damage energy and
    /// damping work are summed by fixed chunks. The damping's work over this
    /// kick goes to the ledger, over the next step's first kick (the same
    /// loads) to `pending_damping`.
    ///
    /// With `drift_ahead`, a chunk's task goes on with the next step's first
    /// half kick and drift of its grains while their data are in the cache
    /// (the same operations on the same values as `kick_drift`, so the same
    /// bits), unless a bond of the step was flagged to break in that chunk or
    /// by the outgoing pass (the rupture pass reads the grains of those bonds
    /// as they are now); the next `kick_drift` does the chunks left.
    pub(super) fn bond_pass<B: BondLaw + Copy, K: RuptureCriterion + Copy>(
        &mut self,
        law: &B,
        criterion: &K,
        kick: bool,
        drift_ahead: bool,
    ) {
        let (par, alpha, dt) = (self.parallel(), self.config.local_damping, self.dt);
        let gravity = self.config.gravity_vector();
        if self.chunks.grains != self.grains.len() {
            self.chunks.build(&self.bonds, self.grains.len());
        }
        let g = &mut self.grains;
        let bonds = &mut self.bonds;
        let (bi, bj, d0, intact) = (&bonds.i, &bonds.j, &bonds.reference_distance, &bonds.intact);
        let (fails, memory) = (Disjoint::new(&mut bonds.fails), Disjoint::new(&mut bonds.memory));
        let isa = self.isa;
        // Each task evaluates bonds with its own copies of the law and the
        // criterion: locals the compiler keeps in registers (it cannot see
        // that the flags written through `Disjoint` do not alias a shared
        // copy, and would reload them and redo 1/strength for every bond).
        // SAFETY (both passes below): a bond's memory and failure flag are
        // touched, in each pass, only by the task its lanes belong to (the
        // outgoing pass's slice of the table, or the chunk of its grain i).
        // Outgoing bonds, by blocks (the loads of broken ones are not used).
        let ch = &mut self.chunks;
        let (outgoing, out_i, out_j, out_d0) = (&ch.outgoing, &ch.out_i, &ch.out_j, &ch.out_d0);
        let (strength_factor, stiffness_factor) = (&bonds.strength_factor[..], &bonds.stiffness_factor[..]);
        let source = BondSource { poses: g.poses(), fails: &fails, memory: &memory, strength_factor, stiffness_factor };
        crate::for_chunks!(par, self.partial, [ch.load, ch.nonpotential], |o: usize,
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
                unsafe { block.evaluate(&source, lanes, |b| intact[b], &law, &criterion, isa, &mut p) };
                for (l, slot) in slots.iter_mut().enumerate() {
                    *slot = block.load(l);
                    nonpotential[s0 * LANES + l] = block.nonpotential(l);
                }
            }
            p
        });
        let first = reduce(&self.partial);
        let drift_ahead = drift_ahead && kick && first.b == 0.0 && self.time_step_breach.is_none();
        // One task per chunk of grains; it reads and writes its own grains only.
        let first_bond = &self.first_bond;
        let masses = Masses {
            inv_mass: &g.inv_mass,
            rotates: &g.rotates,
            radius: &g.radius,
            material: &g.material,
            density: &g.density,
            length: g.length,
        };
        let (radius, reference) = (&g.radius, &g.reference_position);
        let (load, out_start, incoming, in_start) = (&ch.load, &ch.out_start, &ch.incoming, &ch.in_start);
        let nonpotential = &ch.nonpotential;
        // What the chunk tasks stream, for cache hints (`Stream`) on samples
        // too large for the caches.
        let hints = g.len() >= HINTS_FROM;
        let (streams, bond_streams) =
            (grain_streams(g), [Stream::of(bi), Stream::of(bj), Stream::of(d0), Stream::of(intact)]);
        crate::for_chunks!(
            par,
            self.partial,
            [g.force, g.torque, g.velocity, g.angular_velocity, g.position, g.angle, g.rotation],
            |o: usize,
             ((((((f, t), v), w), x), a), r): (
                (((((&mut [Vector], &mut [f64]), &mut [Vector]), &mut [f64]), &mut [Vector]), &mut [f64]),
                &mut [Rotation]
            )| {
                let (c, n) = (o / CHUNK, f.len());
                let end = o + n;
                let (law, criterion, mut p) = (*law, *criterion, Partial::default());
                // The non-potential part of each grain's bond loads (its work is booked, not applied).
                let (mut gf, mut gt) = ([Vector::ZERO; CHUNK], [0.0; CHUNK]);
                // Bonds from earlier chunks: first in bond order.
                for &e in &incoming[in_start[c] as usize..in_start[c + 1] as usize] {
                    let b = outgoing[e as usize] as usize;
                    if intact[b] {
                        let (q, j) = (&load[e as usize], bj[b] as usize - o);
                        f[j] -= q.force_i;
                        t[j] += q.torque_j;
                        let np = &nonpotential[e as usize];
                        gf[j] -= np.force_i;
                        gt[j] += np.torque_j;
                    }
                }
                // This chunk's bonds, by blocks of LANES, in the chunk's own
                // poses (a chunk-crossing bond's lane reads grain i for j:
                // its result is not used, grain i gets the outgoing pass's
                // loads): all evaluated together in vector lanes (the
                // results of the broken ones not used either), then added in
                // bond order.
                let poses = Poses {
                    position: &*x,
                    radius: &radius[o..end],
                    angle: &*a,
                    rotation: &*r,
                    reference_position: &reference[o..end],
                };
                let source = BondSource { poses, fails: &fails, memory: &memory, strength_factor, stiffness_factor };
                let mut block = Block::default();
                let (b_start, b_end) = (first_bond[o] as usize, first_bond[end] as usize);
                let mut e = out_start[c] as usize;
                let t = &mut t[..n];
                for b0 in (b_start..b_end).step_by(LANES) {
                    let ahead = b0 + AHEAD * LANES;
                    if hints && ahead < bi.len() {
                        let ahead_end = (ahead + LANES).min(bi.len());
                        bond_streams.iter().for_each(|s| s.fetch(ahead, ahead_end));
                        let (g0, g1) = (bi[ahead] as usize, bi[ahead_end - 1] as usize + 1);
                        streams.iter().for_each(|s| s.fetch(g0, g1));
                    }
                    let m = b_end.min(b0 + LANES) - b0;
                    let (gi, gj, ok) = (&bi[b0..b0 + m], &bj[b0..b0 + m], &intact[b0..b0 + m]);
                    let lanes = Lanes { bi: gi, bj: gj, d0: &d0[b0..b0 + m], base: o as u32, bond: |l| b0 + l };
                    unsafe {
                        block.evaluate(
                            &source,
                            lanes,
                            |b| intact[b] && (bj[b] as usize) < end,
                            &law,
                            &criterion,
                            isa,
                            &mut p,
                        )
                    };
                    for l in 0..m {
                        let (i, j) = (gi[l] as usize - o, gj[l] as usize - o);
                        debug_assert!(i < n);
                        let (q, np) = if j < n {
                            if !ok[l] {
                                continue;
                            }
                            let (q, np) = (block.load(l), block.nonpotential(l));
                            f[j] -= q.force_i;
                            t[j] += q.torque_j;
                            gf[j] -= np.force_i;
                            gt[j] += np.torque_j;
                            (q, np)
                        } else {
                            e += 1;
                            if !ok[l] {
                                continue;
                            }
                            (load[e - 1], nonpotential[e - 1])
                        };
                        gf[i] += np.force_i;
                        gt[i] += np.torque_i;
                        // SAFETY: the chunk's bonds have grain i in the chunk (bonds sorted by i, first_bond).
                        unsafe {
                            *f.get_unchecked_mut(i) += q.force_i;
                            *t.get_unchecked_mut(i) += q.torque_i;
                        }
                    }
                }
                // The grains' loads are complete: damping, second half kick.
                let mut work = [[0.0; 2]; CHUNK];
                let (now, next) = damp_and_kick(&masses, o, f, t, v, w, alpha, dt, kick, isa, &mut work);
                (p.c, p.d) = (p.c + now, p.d + next);
                // The non-potential loads' work over the two half kicks they
                // enter, dt G·v with v the full-step velocity, their mean (½ of
                // it before the first step, which has only the one kick).
                let mut power = 0.0;
                for l in 0..n {
                    power += gf[l].dot(v[l]) + gt[l] * w[l];
                }
                p.e += if kick { dt } else { 0.5 * dt } * power;
                // The next step's first half kick and drift, unless a bond of this chunk breaks.
                if drift_ahead && p.b == 0.0 {
                    p.max = kick_drift_chunk(&masses, o, v, w, x, a, r, f, t, dt, gravity, isa);
                    p.flag = true;
                }
                p
            }
        );
        let second = reduce(&self.partial);
        self.ledger.damage += first.a + second.a;
        self.ledger.bond_work += second.e;
        self.any_fails |= first.b + second.b > 0.0;
        self.ledger.damping += second.c;
        self.pending_damping = second.d;
        self.drift_due.clear();
        if drift_ahead {
            self.drift_due.extend(self.partial.iter().map(|p| !p.flag));
            self.drifted_step2 = second.max;
        }
    }

    /// The rupture pass (MODEL.md §4, §6): every bond the bond pass flagged
    /// (its criterion gives ζ ≥ 0, or its damage is complete) breaks for
    /// good; events in bond id order, with the loads of this step.
    ///
    /// A broken bond carries no load: its load is taken off its grains'
    /// forces and torques, which the next step's first half kick (and the
    /// drivers' work over it) would otherwise still apply, a work the
    /// ledger never saw (after a traction break at 1.5 kN, dt F/(2m) of
    /// velocity and 8% of the bond's energy in the balance); in its place
    /// goes the penalty repulsion of the contact that replaces it when the
    /// grains overlap (a break under compression and shear), which the
    /// contact carries from the next loads on. The bond's energy at the
    /// break, less the contact's, is booked as lost (`rupture`); the step's
    /// second half kick, with the bond intact at its end, is velocity Verlet's.
    /// Runs without rupture do not come here: their bits are unchanged.
    /// With local damping, the next kick's damping force was taken with the
    /// bond's load in, and its work over that kick (`pending_damping`) with
    /// the kick it would have made: the work is corrected to the kick the
    /// changed loads make (`damping_work_change`).
    pub(super) fn rupture_pass<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K) {
        let first = self.events.len();
        for n in 0..self.bonds.len() {
            if !std::mem::take(&mut self.bonds.fails[n]) || !self.bonds.intact[n] {
                continue;
            }
            let g = &self.grains;
            let kin = self.bonds.kinematics_of(n, g);
            let memory = self.bonds.memory_of(n);
            let k = &StrengthScaled::new(k, self.bonds.strength_factor_of(n));
            let stiffness = self.bonds.stiffness_factor_of(n);
            let loads = stiffness_scaled_loads(&b.loads(&kin, &mut memory.clone(), k).0, stiffness);
            let terms = k.terms(&loads);
            let (i, j) = (self.bonds.i[n] as usize, self.bonds.j[n] as usize);
            let pl = bond_pair_load(&kin, &loads, g.position[i], g.position[j]);
            // What the contact that replaces it will carry from the next
            // loads on: the penalty repulsion of an overlap (conservative,
            // its energy kept in the ledger below); it stays on.
            let ck = grain_contact_kinematics(
                g.position[i],
                g.radius[i],
                g.velocity[i],
                g.angular_velocity[i],
                g.position[j],
                g.radius[j],
                g.velocity[j],
                g.angular_velocity[j],
            );
            let repulsion = ContactLoads {
                normal_force: penalty_normal_force(c.normal_stiffness(), ck.overlap),
                ..Default::default()
            };
            let kept = contact_pair_load(&ck, &repulsion, g.position[i], g.position[j]);
            let energy = b.elastic_energy(&kin, &memory) * stiffness;
            self.ledger.rupture += energy - c.elastic_energy(ck.overlap, &ContactMemory::default());
            let (dfi, dti, dtj) = (kept.force_i - pl.force_i, kept.torque_i - pl.torque_i, kept.torque_j - pl.torque_j);
            if self.config.local_damping > 0.0 {
                let (alpha, dt) = (self.config.local_damping, self.dt);
                self.pending_damping +=
                    damping_work_change(g, i, dfi, dti, alpha, dt) + damping_work_change(g, j, -dfi, dtj, alpha, dt);
            }
            let g = &mut self.grains;
            scatter(g, i, j, &PairLoad { force_i: dfi, torque_i: dti, torque_j: dtj });
            self.bonds.intact[n] = false;
            self.neighbours.valid = false; // the pair may now touch as a contact
            self.events.push(BondBroken {
                time: self.time,
                step: self.step,
                bond_id: self.bonds.id[n],
                grain_i: g.id[i],
                grain_j: g.id[j],
                position: kin.contact_point,
                normal_force: loads.normal_force,
                tangential_force: loads.tangential_force,
                moment: loads.moment,
                terms,
                zeta: k.zeta(&terms),
                energy,
            });
        }
        self.events[first..].sort_by_key(|e| e.bond_id);
    }

    /// The loads every bond carries now (N, N, N·m; zero once broken),
    /// computed from the state (they are not stored by the step).
    pub fn bond_loads(&self) -> Vec<BondLoads> {
        let (law, criterion) = (&self.config.bond_law, self.config.criterion);
        let c = criterion.as_dyn();
        (0..self.bonds.len())
            .map(|b| {
                if !self.bonds.intact[b] {
                    return BondLoads::default();
                }
                let loads = law.loads_now(
                    &self.bonds.kinematics_of(b, &self.grains),
                    &self.bonds.memory_of(b),
                    &StrengthScaled::new(c, self.bonds.strength_factor_of(b)),
                );
                stiffness_scaled_loads(&loads, self.bonds.stiffness_factor_of(b))
            })
            .collect()
    }
}

/// The change of the damping's work over the next first half kick of grain
/// k (J) when its loads, damped already, change by (Δf, Δτ) after the work
/// was computed: the damping force d is the same, the kick's end velocity
/// moves by (dt/2) Δf/m, so the work (dt/4) d·(v + v') by (dt²/8) d·Δf/m.
/// d is recovered from the damped load f = F − α|F| sign(v) (F and f have
/// the same sign: F = f / (1 − α sign(v) sign(f))).
fn damping_work_change(g: &Grains, k: usize, df: Vector, dtorque: f64, alpha: f64, dt: f64) -> f64 {
    let damping =
        |f: f64, v: f64| if v == 0.0 || f == 0.0 { 0.0 } else { f / (1.0 - alpha * v.signum() * f.signum()) - f };
    let m = g.masses();
    let (im, ii) = (g.inv_mass[k], m.inverse_inertia(k));
    let (f, v) = (g.force[k], g.velocity[k]);
    let d = if im > 0.0 { Vector::new(damping(f.x, v.x), damping(f.y, v.y)) } else { Vector::ZERO };
    let dw = if ii > 0.0 { damping(g.torque[k], g.angular_velocity[k]) } else { 0.0 };
    0.125 * dt * dt * (d.dot(df) * im + dw * dtorque * ii)
}

/// Sums one pair's loads on its grains.
#[inline]
fn scatter(g: &mut Grains, i: usize, j: usize, pl: &PairLoad) {
    g.force[i] += pl.force_i;
    g.force[j] -= pl.force_i;
    g.torque[i] += pl.torque_i;
    g.torque[j] += pl.torque_j;
}

/// Contacts of each grain (by slot) in the grain–grain and grain–platen
/// lists: the `contacts_per_body` of their kinematics.
fn count_contacts(count: &mut Vec<u32>, n: usize, pairs: &[(u32, u32)], platen_pairs: &[(u32, u32)]) {
    count.clear();
    count.resize(n, 0);
    for &(i, j) in pairs {
        count[i as usize] += 1;
        count[j as usize] += 1;
    }
    for &(_, k) in platen_pairs {
        count[k as usize] += 1;
    }
}
