//! The energy of the system, the checks of the state, and accessors.

use super::Simulation;
use crate::config::Config;
use crate::energy::EnergyReport;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::state::Grains;

/// What is not finite in grain k's state, if anything: the quantity and its value.
fn non_finite(g: &Grains, k: usize) -> Option<(&'static str, String)> {
    if !g.position[k].is_finite() {
        Some(("position", format!("{:?}", g.position[k])))
    } else if !g.velocity[k].is_finite() {
        Some(("velocity", format!("{:?}", g.velocity[k])))
    } else if !g.angle[k].is_finite() || !g.angular_velocity[k].is_finite() {
        Some(("rotation", format!("{} rad, {} rad/s", g.angle[k], g.angular_velocity[k])))
    } else if !g.force[k].is_finite() || !g.torque[k].is_finite() {
        Some(("load", format!("{:?} N, {} N·m", g.force[k], g.torque[k])))
    } else {
        None
    }
}

impl Simulation {
    /// An error naming the non-finite grain of smallest id (and how many
    /// others there are), at this step and time; Ok when all are finite.
    fn find_non_finite(&self, step: u64, time: f64) -> Result<()> {
        let g = &self.grains;
        let mut first: Option<(u64, &'static str, String)> = None;
        let mut count = 0;
        for k in 0..g.len() {
            if let Some((field, value)) = non_finite(g, k) {
                count += 1;
                if first.as_ref().is_none_or(|f| g.id[k] < f.0) {
                    first = Some((g.id[k], field, value));
                }
            }
        }
        match first {
            Some((grain_id, field, value)) => Err(Error::NonFinite { step, time, grain_id, field, value, others: count - 1 }),
            None => Ok(()),
        }
    }

    /// The state after a step is finite (positions, velocities, rotations, loads).
    pub(super) fn check_finite(&self) -> Result<()> {
        self.find_non_finite(self.step, self.time)
    }

    /// After the drift of the step being made (`self.step + 1`), when its
    /// largest squared step was NaN or not below the smallest radius²: the
    /// non-finite grain of smallest id, else the grain that moved its own
    /// radius or more (the largest such step over radius), else Ok.
    #[cold]
    pub(super) fn check_grain_steps(&self) -> Result<()> {
        let (step, time) = (self.step + 1, self.time + self.dt);
        self.find_non_finite(step, time)?;
        let g = &self.grains;
        let mut worst: Option<(f64, usize)> = None;
        for k in 0..g.len() {
            let d = (g.velocity[k] * self.dt).norm();
            let ratio = d / g.radius[k];
            if ratio >= 1.0 && worst.is_none_or(|(r, j)| ratio > r || (ratio == r && g.id[k] < g.id[j])) {
                worst = Some((ratio, k));
            }
        }
        match worst {
            Some((_, k)) => Err(Error::Diverged {
                step,
                time,
                subject: format!("grain id {}", g.id[k]),
                quantity: "step",
                value: format!("{:e} m (velocity ({:e}, {:e}) m/s, dt = {:e} s)", (g.velocity[k] * self.dt).norm(), g.velocity[k].x, g.velocity[k].y, self.dt),
                expected: format!("less than its radius, {:e} m, in one step", g.radius[k]),
            }),
            None => Ok(()),
        }
    }

    /// After the platens moved in the step being made: each moved less
    /// than the smallest grain radius (a few platens: cheap every step).
    pub(super) fn check_platen_steps(&self) -> Result<()> {
        for (k, p) in self.platens.iter().enumerate() {
            let d = p.velocity * self.dt;
            if !(d.norm2() < self.step_limit2) {
                return Err(Error::Diverged {
                    step: self.step + 1,
                    time: self.time + self.dt,
                    subject: format!("platen {k}"),
                    quantity: "step",
                    value: format!("{:e} m (velocity ({:e}, {:e}) m/s, dt = {:e} s)", d.norm(), p.velocity.x, p.velocity.y, self.dt),
                    expected: format!("less than the smallest grain radius, {:e} m, in one step", self.step_limit2.sqrt()),
                });
            }
        }
        Ok(())
    }

    /// The energy balance (Config::max_energy_error): |balance error| at
    /// most that fraction of the energy in play, the largest so far at these
    /// checks of kinetic + elastic + |gravity potential| + dissipated +
    /// |external work| + |initial energy| (J), and never less than the
    /// `energy_noise_floor` (a sample at rest holds ~1e-28 J of round-off,
    /// which is no energy in play). O(N + M), every FINITE_CHECK_EVERY
    /// steps; 0 switches it off.
    pub(super) fn check_energy(&mut self) -> Result<()> {
        let bound = self.config.max_energy_error;
        if bound == 0.0 {
            return Ok(());
        }
        let e = self.energy();
        let in_play = e.kinetic.abs()
            + e.elastic_bonds.abs()
            + e.elastic_contacts.abs()
            + e.gravity.abs()
            + e.friction.abs()
            + e.damping.abs()
            + e.bond_damage.abs()
            + e.rupture.abs()
            + e.external_work.abs()
            + self.initial_energy.abs();
        let r_min = self.grains.radius.iter().fold(f64::INFINITY, |a, &r| a.min(r));
        let floor = energy_noise_floor(self.grains.len(), self.config.contact_law.as_dyn().normal_stiffness(), r_min);
        self.energy_scale = self.energy_scale.max(in_play).max(floor);
        let err = e.balance_error;
        if !(err.abs() <= bound * self.energy_scale) {
            return Err(Error::Diverged {
                step: self.step,
                time: self.time,
                subject: "energy balance".into(),
                quantity: "error",
                value: format!("{err:e} J ({:e} of the energy in play, {:e} J; kinetic {:e} J, external work {:e} J)", err.abs() / self.energy_scale, self.energy_scale, e.kinetic, e.external_work),
                expected: format!("at most max_energy_error = {bound:e} of the energy in play"),
            });
        }
        Ok(())
    }

    /// Refuses grains overlapping by more than half the smaller radius at the
    /// start (an overlap that makes no physical sense for stiff grains).
    pub(super) fn check_overlaps(&mut self) -> Result<()> {
        let g = &self.grains;
        let too_deep = |i: u32, j: u32| {
            let (i, j) = (i as usize, j as usize);
            g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm() > 0.5 * g.radius[i].min(g.radius[j])
        };
        crate::detect::CellList::default().find_pairs_where(&g.position, &g.radius, 0.0, too_deep, &mut self.found);
        for &(i, j) in &self.found {
            let (i, j) = (i as usize, j as usize);
            let overlap = g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm();
            let limit = 0.5 * g.radius[i].min(g.radius[j]);
            if overlap > limit {
                return Err(Error::invalid(
                    format!("overlap of grains {} and {}", g.id[i], g.id[j]),
                    format!("{overlap:e} m"),
                    format!("at most half the smaller radius, {limit:e} m"),
                ));
            }
        }
        Ok(())
    }

    /// Every energy of the system now (J), and the balance error.
    pub fn energy(&self) -> EnergyReport {
        let bl = &self.config.bond_law;
        let cl = self.config.contact_law;
        let cl = cl.as_dyn();
        let mut elastic_bonds = 0.0;
        for b in 0..self.bonds.len() {
            if self.bonds.intact[b] {
                let k = self.bonds.kinematics_of(b, &self.grains);
                elastic_bonds += bl.elastic_energy(&k, &self.bonds.memory_of(b));
            }
        }
        let mut elastic_contacts = 0.0;
        for c in 0..self.contacts.len() {
            elastic_contacts += cl.elastic_energy(self.contacts.kinematics[c].overlap, self.contacts.memory[c]);
        }
        let pc = &self.platen_contacts.list;
        for c in 0..pc.len() {
            elastic_contacts += cl.elastic_energy(pc.kinematics[c].overlap, pc.memory[c]);
        }
        let gvec = self.config.gravity_vector();
        let mut gravity = 0.0;
        for k in 0..self.grains.len() {
            gravity -= self.grains.mass(k) * gvec.dot(self.grains.position[k]);
        }
        let kinetic = self.grains.kinetic_energy();
        let l = self.ledger;
        let held: f64 = self.events.iter().map(|e| e.energy).sum();
        let total = kinetic + elastic_bonds + elastic_contacts + gravity + l.friction + l.damping + l.damage + l.rupture;
        EnergyReport {
            kinetic,
            elastic_bonds,
            elastic_contacts,
            gravity,
            friction: l.friction,
            damping: l.damping,
            bond_damage: l.damage,
            held_by_broken_bonds: held,
            rupture: l.rupture,
            external_work: l.external_work,
            balance_error: total - (self.initial_energy + l.external_work),
        }
    }

    /// Kinetic over elastic energy: small when loading is quasi-static.
    pub fn kinetic_to_elastic(&self) -> f64 {
        let e = self.energy();
        let el = e.elastic_bonds + e.elastic_contacts;
        if el > 0.0 {
            e.kinetic / el
        } else if e.kinetic > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }

    /// How many times the neighbour list was rebuilt (a measure of the skin's use).
    pub fn neighbour_rebuilds(&self) -> u64 {
        self.neighbours.rebuilds
    }

    /// Sets the velocity (m/s) and angular velocity (rad/s) of the grain of
    /// this id: a driven grain's prescribed motion, or a kick of a free one,
    /// whose change of kinetic energy is booked as external work (the
    /// energy balance, and its divergence check, count it as done from outside).
    pub fn set_grain_velocity(&mut self, id: u64, v: Vec2, angular: f64) -> Result<()> {
        let k = self.grains.slot_of(id).ok_or_else(|| Error::invalid("grain id", id, "the id of an existing grain"))?;
        if !(v.is_finite() && angular.is_finite()) {
            return Err(Error::invalid(format!("velocity of grain id {id}"), format!("({}, {}, {angular})", v.x, v.y), "finite values"));
        }
        let g = &mut self.grains;
        let mut work = 0.0;
        if g.inv_mass[k] > 0.0 {
            work += 0.5 * g.mass(k) * (v.norm2() - g.velocity[k].norm2());
        }
        if g.rotates[k] {
            work += 0.5 * g.inertia(k) * (angular * angular - g.angular_velocity[k] * g.angular_velocity[k]);
        }
        self.ledger.external_work += work;
        g.velocity[k] = v;
        g.angular_velocity[k] = angular;
        Ok(())
    }

    /// Changes a platen's prescribed velocity (m/s).
    pub fn set_platen_velocity(&mut self, platen: usize, v: Vec2) -> Result<()> {
        let n = self.platens.len();
        let p = self.platens.get_mut(platen).ok_or_else(|| Error::invalid("platen", platen, format!("an index below {n}")))?;
        if !v.is_finite() {
            return Err(Error::invalid("platen velocity", format!("{v:?}"), "finite components (m/s)"));
        }
        p.velocity = v;
        Ok(())
    }
}


/// The critical time step (MODEL.md §6): dt_crit = 2·sqrt(m_min / k_max) for
/// the stiffest translational spring, with the rotational modes
/// (ω² = Ψ_γ/I_min + 2 k_max/m_min) and the explicit viscous limit
/// 2 m_min / (3 c_t) of the friction viscosity taken into account.
pub fn critical_time_step(c: &Config, g: &Grains) -> f64 {
    let m_min = (0..g.len()).map(|k| g.mass(k)).fold(f64::INFINITY, f64::min);
    let i_min = (0..g.len()).map(|k| g.inertia(k)).fold(f64::INFINITY, f64::min);
    let cl = c.contact_law.as_dyn();
    let k_max = c.bond_law.max_stiffness().max(cl.normal_stiffness()).max(cl.tangential_stiffness());
    let k_t = c.bond_law.tangential_stiffness().max(cl.tangential_stiffness());
    let w2 = (k_max / m_min).max(c.bond_law.rotational_stiffness() / i_min + 2.0 * k_t / m_min);
    let elastic = 2.0 / w2.sqrt();
    let visc = cl.tangential_viscosity();
    if visc > 0.0 {
        elastic.min(2.0 * m_min / (3.0 * visc))
    } else {
        elastic
    }
}

impl Simulation {
    /// The storage slot of each grain, in the order the grains were given
    /// (`None` while it is the identity, before any spatial sort).
    pub fn input_slots(&self) -> Option<&[u32]> {
        (!self.input_slot.is_empty()).then_some(&self.input_slot[..])
    }

    /// The storage slot of each bond in the order of bond ids (an order
    /// spatial sorting does not change). Sorted (O(M log M)) on the first
    /// call after a spatial sort, kept until the next.
    pub fn bond_slots_by_id(&self) -> &[u32] {
        self.bond_slots_by_id.get_or_init(|| {
            let mut s: Vec<u32> = (0..self.bonds.len() as u32).collect();
            s.sort_unstable_by_key(|&k| self.bonds.id[k as usize]);
            s
        })
    }
}

/// `values` (one per slot) in the order `slots` gives (as is when `None`).
pub fn in_order<T: Copy>(values: &[T], slots: Option<&[u32]>) -> Vec<T> {
    match slots {
        Some(s) => s.iter().map(|&k| values[k as usize]).collect(),
        None => values.to_vec(),
    }
}

/// The energy below which a balance is round-off, not physics (J): every
/// grain displaced by a millionth of the smallest radius against the contact
/// law's normal stiffness, N · ½ k_n (1e-6 r_min)². The paper's sample:
/// 5e-8 J, against joules in play when it is loaded.
pub fn energy_noise_floor(grains: usize, normal_stiffness: f64, r_min: f64) -> f64 {
    let d = 1e-6 * r_min;
    grains as f64 * 0.5 * normal_stiffness * d * d
}
