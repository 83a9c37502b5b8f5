//! The passes of a step. Grain and bond passes run over fixed chunks (in
//! parallel on several threads); every load on a grain is summed in one
//! fixed order — weight, contacts, platens, bonds in bond order — so the
//! bits do not depend on the number of threads.

use super::Simulation;
use crate::bond::PairLoad;
use crate::boundary::{platen_contact_kinematics, platen_grain_load};
use crate::contact::{contact_pair_load, grain_contact_kinematics, tangential_mobility, ContactLaw, ContactMemory};
use crate::integrate::kick_drift;
use crate::math::Vector;
use crate::par::CHUNK;
use crate::state::{inverse_inertia, Grains};

impl Simulation {
    /// The first half kick and the drift (MODEL.md §6); the loads are reset to
    /// the weight. The chunks the last bond pass already kicked and drifted
    /// (`drift_due` false) are left alone. Returns the largest squared step
    /// of a grain in this drift, by either (m²).
    pub(super) fn kick_drift(&mut self) -> f64 {
        let par = self.parallel();
        let gravity = self.config.gravity_vector();
        let all_done = !self.work.drift_due.is_empty() && !self.work.drift_due.contains(&true);
        let max = if all_done {
            0.0
        } else {
            kick_drift(&mut self.grains, self.dt, gravity, &self.work.drift_due, &mut self.work.partial, par, self.isa)
        };
        self.work.drift_due.clear();
        crate::par::max_nan(max, std::mem::take(&mut self.work.drifted_step2))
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
        self.work.neighbours.advance(step2);
        // A rupture, a spatial sort or a new engine (a restart) invalidates
        // the lists; grains that moved only make them stale.
        let invalid = !self.work.neighbours.valid;
        if self.work.neighbours.stale(&self.grains.position, &self.platens) {
            self.work.neighbours.rebuild(
                &self.grains,
                &self.bonds,
                &self.work.first_bond,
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
        self.work.found.clear();
        for &(i, j) in &self.work.neighbours.candidates {
            let (a, b) = (i as usize, j as usize);
            let reach = g.radius[a] + g.radius[b];
            if (g.position[b] - g.position[a]).norm2() < reach * reach {
                self.work.found.push((i, j));
            }
        }
        let released = |m: &ContactMemory| law.elastic_energy(0.0, m);
        self.ledger.friction += self.contacts.update(&self.work.found, released);
        let (platens, candidates) = (&self.platens, &self.work.neighbours.platen_candidates);
        self.ledger.friction += self.platen_contacts.detect(platens, candidates, &g.position, &g.radius, released);
        count_contacts(&mut self.work.contact_count, g.len(), &self.contacts.pairs, &self.platen_contacts.list.pairs);
        self.check_contact_stiffness(); // the stable step with this step's contacts
    }

    /// Grain–grain contact loads (MODEL.md §5), parallel then added in pair order.
    pub(super) fn contact_loads<C: ContactLaw>(&mut self, law: &C) {
        let par = self.parallel() && self.contacts.len() >= CHUNK;
        let g = &self.grains;
        let masses = g.masses();
        let (fr, nm, dt) = (&self.work.friction, self.work.n_materials, self.dt);
        let count = &self.work.contact_count;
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

    /// Grain–platen contact loads, by the same contact law (the platens'
    /// forces, the reactions, summed afresh); a contact servo's reading of
    /// its contacts (`ContactFeed`: their normal stiffness and the grains'
    /// speed along its normal).
    pub(super) fn platen_loads<C: ContactLaw>(&mut self, law: &C) {
        for p in &mut self.platens {
            p.force = Vector::ZERO;
            if let Some(f) = &mut p.feed {
                *f = crate::boundary::ContactFeed::default();
            }
        }
        let (fr, nm, dt) = (&self.work.friction, self.work.n_materials, self.dt);
        let kn = law.normal_stiffness();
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
            kin.contacts_per_body = self.work.contact_count[k];
            let mu = fr[p.material as usize * nm + g.material[k] as usize];
            let loads = law.loads(&kin, mu, &mut pc.memory[c], dt);
            let pl = platen_grain_load(&kin, &loads, g.position[k]);
            g.force[k] -= pl.force_i;
            g.torque[k] += pl.torque_j;
            p.force += pl.force_i;
            if let Some(f) = &mut p.feed {
                f.stiffness += kn;
                f.stiffness_speed += kn * g.velocity[k].dot(p.normal);
            }
            self.ledger.friction += loads.dissipated;
            pc.kinematics[c] = kin;
            pc.loads[c] = loads;
            pc.pair_load[c] = pl;
        }
    }
}

/// Sums one pair's loads on its grains.
#[inline]
pub(super) fn scatter(g: &mut Grains, i: usize, j: usize, pl: &PairLoad) {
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
