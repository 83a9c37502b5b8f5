//! The rupture pass (MODEL.md §4, §6), run after the loads only when the
//! bond pass flagged a bond, and the bonds' loads computed from the state.

use super::passes::scatter;
use super::Simulation;
use crate::bond::{bond_pair_load, stiffness_scaled_loads, BondLaw, BondLoads, PairLoad};
use crate::contact::{
    contact_pair_load, grain_contact_kinematics, penalty_normal_force, ContactLaw, ContactLoads, ContactMemory,
};
use crate::events::BondBroken;
use crate::math::Vector;
use crate::rupture::{RuptureCriterion, StrengthScaled};
use crate::state::Grains;

impl Simulation {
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
            let memory = self.bonds.memory.of::<B::Memory>()[n];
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
                self.work.pending_damping +=
                    damping_work_change(g, i, dfi, dti, alpha, dt) + damping_work_change(g, j, -dfi, dtj, alpha, dt);
            }
            let g = &mut self.grains;
            scatter(g, i, j, &PairLoad { force_i: dfi, torque_i: dti, torque_j: dtj });
            self.bonds.intact[n] = false;
            self.work.neighbours.valid = false; // the pair may now touch as a contact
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

    /// The damage D of every bond now (in [0, 1]; 0 for a law without
    /// damage), in storage order, from its memory.
    pub fn bond_damage(&self) -> Vec<f64> {
        (0..self.bonds.len()).map(|b| self.config.bond_law.damage(&self.bonds, b)).collect()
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
                    &self.bonds,
                    b,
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
