//! The passes of a step. Grain and bond passes run over fixed chunks (in
//! parallel on several threads); every load on a grain is summed in one
//! fixed order — weight, contacts, platens, bonds in bond order — so the
//! bits do not depend on the number of threads.

use super::Simulation;
use crate::bond::{bond_ends_unchecked, bond_kinematics, bond_pair_load, BondLaw, BondLoads, BondMemory, PairLoad};
use crate::boundary::{platen_contact_kinematics, platen_grain_load};
use crate::contact::{contact_pair_load, grain_contact_kinematics, ContactLaw};
use crate::events::BondBroken;
use crate::integrate::{half_kick_damping_work, kick_drift, local_damping};
use crate::math::Vec2;
use crate::par::{reduce, Partial, CHUNK};
use crate::rupture::RuptureCriterion;
use crate::state::Grains;

/// One bond's loads on its grains (Eqs. 1, 4 and §3), the energy its law
/// dissipated, and whether the law fails.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn evaluate_bond<B: BondLaw, K: RuptureCriterion>(law: &B, criterion: &K, g: &Grains, i: u32, j: u32, d0: f64, memory: &mut BondMemory) -> (PairLoad, f64, bool) {
    debug_assert!((i as usize) < g.len() && (j as usize) < g.len());
    // SAFETY: bond slots are below the number of grains (an invariant of Bonds, checked when they are built).
    let (a, c) = unsafe { bond_ends_unchecked(g, i as usize, j as usize, d0) };
    let kin = bond_kinematics(&a, &c, d0);
    let (loads, dissipated) = law.loads(&kin, memory, criterion);
    let fails = law.fails(memory, criterion.zeta(&criterion.terms(&loads)));
    (bond_pair_load(&kin, &loads, a.centre, c.centre), dissipated, fails)
}

impl Simulation {
    /// The first half kick and the drift (MODEL.md §6); the loads are reset to
    /// the weight. Returns the largest squared displacement since the
    /// neighbour lists were built (m²).
    pub(super) fn kick_drift(&mut self) -> f64 {
        let par = self.parallel();
        let gravity = Vec2::new(self.config.gravity[0], self.config.gravity[1]);
        let reference = if self.neighbours.valid { &self.neighbours.reference[..] } else { &[] };
        kick_drift(&mut self.grains, self.dt, gravity, reference, &mut self.partial, par)
    }

    /// Sets every grain's load to its weight (before the first evaluation).
    pub(super) fn reset_loads(&mut self) {
        let g = &mut self.grains;
        let gravity = Vec2::new(self.config.gravity[0], self.config.gravity[1]);
        for k in 0..g.len() {
            g.force[k] = gravity * g.mass(k);
            g.torque[k] = 0.0;
        }
    }

    /// Contacts now: the Verlet candidates that touch (lists rebuilt when
    /// stale). The tangential spring a contact still held when it opened is
    /// counted as dissipated by friction (in continuous time it would have
    /// slipped away as f_n → 0).
    pub(super) fn detect_contacts<C: ContactLaw>(&mut self, law: &C, moved2: f64) {
        if self.neighbours.stale(moved2, &self.platens) {
            self.neighbours.rebuild(&self.grains, &self.bonds, &self.first_bond, &self.platens, self.config.skin_fraction);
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
        let released = |m: f64| law.elastic_energy(0.0, m);
        self.ledger.friction += self.contacts.update(&self.found, released);
        let (platens, candidates) = (&self.platens, &self.neighbours.platen_candidates);
        self.ledger.friction += self.platen_contacts.detect(platens, candidates, &g.position, &g.radius, released);
    }

    pub(super) fn clear_platen_loads(&mut self) {
        for p in &mut self.platens {
            p.force = Vec2::ZERO;
        }
    }

    /// Grain–grain contact loads (MODEL.md §5), parallel then added in pair order.
    pub(super) fn contact_loads<C: ContactLaw>(&mut self, law: &C) {
        let par = self.parallel() && self.contacts.len() >= CHUNK;
        let g = &self.grains;
        let (fr, nm, dt) = (&self.friction, self.n_materials, self.dt);
        let ct = &mut self.contacts;
        let pairs = &ct.pairs;
        crate::zip_for_each!(par, [ct.kinematics, ct.loads, ct.pair_load, ct.memory], |(c, (((kin, loads), pl), mem))| {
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
            let kin = platen_contact_kinematics(p, g.position[k], g.radius[k], g.velocity[k], g.angular_velocity[k]);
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

    /// Bond loads (Eqs. 1, 4). On one thread each bond adds its loads to its
    /// grains directly, in bond order; on several, each bond writes its own
    /// slot and `finish_loads` lets each grain sum its bonds in bond order:
    /// the same additions in the same order. Bonds whose law fails are
    /// flagged for the rupture pass; the energy damage dissipates is summed
    /// by fixed chunks of bonds.
    pub(super) fn bond_pass<B: BondLaw, K: RuptureCriterion>(&mut self, law: &B, criterion: &K) {
        let par = self.parallel();
        let bonds = &mut self.bonds;
        let (bi, bj, d0, intact) = (&bonds.i, &bonds.j, &bonds.reference_distance, &bonds.intact);
        let total = if par {
            let g = &self.grains;
            let pl = &mut self.gather.pair_load;
            if B::DAMAGES {
                crate::for_chunks!(true, self.partial, [pl, bonds.fails, bonds.memory], |o: usize, ((pl, fl), mem): ((&mut [PairLoad], &mut [bool]), &mut [BondMemory])| {
                    let mut p = Partial::default();
                    for l in 0..pl.len() {
                        let b = o + l;
                        if intact[b] {
                            let (load, d, f) = evaluate_bond(law, criterion, g, bi[b], bj[b], d0[b], &mut mem[l]);
                            (pl[l], p.a) = (load, p.a + d);
                            if f {
                                (fl[l], p.b) = (true, p.b + 1.0);
                            }
                        }
                    }
                    p
                });
            } else {
                crate::for_chunks!(true, self.partial, [pl, bonds.fails], |o: usize, (pl, fl): (&mut [PairLoad], &mut [bool])| {
                    let (mut p, mut none) = (Partial::default(), BondMemory::default());
                    for l in 0..pl.len() {
                        let b = o + l;
                        if intact[b] {
                            let (load, _, f) = evaluate_bond(law, criterion, g, bi[b], bj[b], d0[b], &mut none);
                            pl[l] = load;
                            if f {
                                (fl[l], p.b) = (true, p.b + 1.0);
                            }
                        }
                    }
                    p
                });
            }
            reduce(&self.partial)
        } else {
            // Blocks of bonds: their loads first (independent, so the
            // square roots and divisions of many bonds overlap), then added
            // to the grains in bond order.
            const BLOCK: usize = 64;
            let g = &mut self.grains;
            let (n, mut total, mut none) = (bonds.len(), Partial::default(), BondMemory::default());
            let mut block = [PairLoad::default(); BLOCK];
            for c in 0..n.div_ceil(CHUNK) {
                let mut p = Partial::default();
                let end = n.min((c + 1) * CHUNK);
                for first in (c * CHUNK..end).step_by(BLOCK) {
                    let last = end.min(first + BLOCK);
                    let rows = bi[first..last].iter().zip(&bj[first..last]).zip(&d0[first..last]).zip(&intact[first..last]);
                    for (l, (((&i, &j), &d0), &intact)) in rows.clone().enumerate() {
                        if intact {
                            let m = if B::DAMAGES { &mut bonds.memory[first + l] } else { &mut none };
                            let (load, d, f) = evaluate_bond(law, criterion, g, i, j, d0, m);
                            block[l] = load;
                            p.a += d;
                            if f {
                                (bonds.fails[first + l], p.b) = (true, p.b + 1.0);
                            }
                        }
                    }
                    for (l, (((&i, &j), _), &intact)) in rows.enumerate() {
                        if intact {
                            // SAFETY: bond slots are below the number of grains.
                            unsafe { scatter_unchecked(g, i as usize, j as usize, &block[l]) };
                        }
                    }
                }
                (total.a, total.b) = (total.a + p.a, total.b + p.b);
            }
            total
        };
        self.ledger.damage += total.a;
        self.any_fails |= total.b > 0.0;
    }

    /// Ends the load evaluation, one pass over the grains: on several threads
    /// each grain first sums its bonds' loads (in bond order); then the local
    /// damping (when on); then, within a step (`kick`), the second half kick.
    /// The damping's work over this kick goes to the ledger, over the next
    /// step's first kick (same loads) to `pending_damping`.
    pub(super) fn finish_loads(&mut self, kick: bool) {
        let (par, alpha, dt, h) = (self.parallel(), self.config.local_damping, self.dt, 0.5 * self.dt);
        let g = &mut self.grains;
        let (im, ii) = (&g.inv_mass, &g.inv_inertia);
        let (gt, bi, intact) = (&self.gather, &self.bonds.i, &self.bonds.intact);
        crate::for_chunks!(
            par,
            self.partial,
            [g.force, g.torque, g.velocity, g.angular_velocity],
            |o: usize, (((f, t), v), w): (((&mut [Vec2], &mut [f64]), &mut [Vec2]), &mut [f64])| {
                let mut p = Partial::default();
                for l in 0..f.len() {
                    let k = o + l;
                    let (mut fk, mut tk) = (f[l], t[l]);
                    if par {
                        for &b in &gt.list[gt.start[k] as usize..gt.start[k + 1] as usize] {
                            let b = b as usize;
                            if intact[b] {
                                let q = &gt.pair_load[b];
                                if bi[b] as usize == k {
                                    fk += q.force_i;
                                    tk += q.torque_i;
                                } else {
                                    fk -= q.force_i;
                                    tk += q.torque_j;
                                }
                            }
                        }
                    }
                    let (vk, wk) = (v[l], w[l]);
                    if alpha > 0.0 {
                        let (d, dw) = local_damping(alpha, fk, tk, vk, wk, im[k], ii[k]);
                        fk -= d;
                        tk -= dw;
                        let (v1, w1) = if kick { (vk + fk * (h * im[k]), wk + tk * h * ii[k]) } else { (vk, wk) };
                        if kick {
                            p.a += half_kick_damping_work(dt, d, dw, vk, wk, v1, w1);
                        }
                        p.b += half_kick_damping_work(dt, d, dw, v1, w1, v1 + fk * (h * im[k]), w1 + tk * h * ii[k]);
                    }
                    f[l] = fk;
                    t[l] = tk;
                    if kick {
                        v[l] = vk + fk * (h * im[k]);
                        w[l] = wk + tk * h * ii[k];
                    }
                }
                p
            }
        );
        let r = reduce(&self.partial);
        self.ledger.damping += r.a;
        self.pending_damping = r.b;
    }

    /// The rupture pass (MODEL.md §4, §6): every bond the bond pass flagged
    /// (its criterion gives ζ ≥ 0, or its damage is complete) breaks for
    /// good; events in bond id order, with the loads of this step.
    pub(super) fn rupture_pass<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K) {
        let first = self.events.len();
        let g = &self.grains;
        for n in 0..self.bonds.len() {
            if !std::mem::take(&mut self.bonds.fails[n]) || !self.bonds.intact[n] {
                continue;
            }
            let kin = self.bonds.kinematics_of(n, g);
            let memory = self.bonds.memory_of(n);
            let (loads, _) = b.loads(&kin, &mut memory.clone(), k);
            let terms = k.terms(&loads);
            let (i, j) = (self.bonds.i[n] as usize, self.bonds.j[n] as usize);
            let energy = b.elastic_energy(&kin, &memory);
            let overlap = g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm();
            self.ledger.rupture += energy - c.elastic_energy(overlap, 0.0);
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
            .map(|b| if self.bonds.intact[b] { law.loads_now(&self.bonds.kinematics_of(b, &self.grains), &self.bonds.memory_of(b), c) } else { BondLoads::default() })
            .collect()
    }
}

/// `scatter` without bounds checks.
///
/// # Safety
/// `i` and `j` are below the length of `g.force` and `g.torque`.
#[inline(always)]
unsafe fn scatter_unchecked(g: &mut Grains, i: usize, j: usize, pl: &PairLoad) {
    *g.force.get_unchecked_mut(i) += pl.force_i;
    *g.force.get_unchecked_mut(j) -= pl.force_i;
    *g.torque.get_unchecked_mut(i) += pl.torque_i;
    *g.torque.get_unchecked_mut(j) += pl.torque_j;
}

/// Sums one pair's loads on its grains.
#[inline]
fn scatter(g: &mut Grains, i: usize, j: usize, pl: &PairLoad) {
    g.force[i] += pl.force_i;
    g.force[j] -= pl.force_i;
    g.torque[i] += pl.torque_i;
    g.torque[j] += pl.torque_j;
}
