//! The energy of the system, the checks of the state, and accessors.

use super::Simulation;
use crate::config::Config;
use crate::energy::EnergyReport;
use crate::error::{Error, Result};
use crate::math::Vec2;
use crate::state::Grains;

impl Simulation {
    pub(super) fn check_finite(&self) -> Result<()> {
        let g = &self.grains;
        for k in 0..g.len() {
            let bad: Option<(&'static str, String)> = if !g.position[k].is_finite() {
                Some(("position", format!("{:?}", g.position[k])))
            } else if !g.velocity[k].is_finite() {
                Some(("velocity", format!("{:?}", g.velocity[k])))
            } else if !g.angle[k].is_finite() || !g.angular_velocity[k].is_finite() {
                Some(("rotation", format!("{} rad, {} rad/s", g.angle[k], g.angular_velocity[k])))
            } else {
                None
            };
            if let Some((field, value)) = bad {
                return Err(Error::NonFinite { step: self.step, time: self.time, grain_id: g.id[k], field, value });
            }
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
