//! The restart file: the whole state of a simulation, written as JSON with
//! exact float round trip, so a restored run goes on bitwise.

use crate::bond::Bonds;
use crate::boundary::{Platen, PlatenContacts};
use crate::config::Config;
use crate::contact::Contacts;
use crate::energy::Ledger;
use crate::error::{Error, Result};
use crate::events::BondBroken;
use crate::sim::Simulation;
use crate::state::Grains;

/// Everything a run needs to go on exactly where it stopped (the restart file).
#[derive(serde::Serialize, serde::Deserialize)]
struct SavedState {
    format: String,
    config: Config,
    grains: Grains,
    bonds: Bonds,
    contacts: Contacts,
    platens: Vec<Platen>,
    platen_contacts: PlatenContacts,
    events: Vec<BondBroken>,
    time: f64,
    step: u64,
    dt: f64,
    critical_dt: f64,
    ledger: Ledger,
    initial_energy: f64,
    /// The largest energy in play at the energy checks so far (J).
    #[serde(default)]
    energy_scale: f64,
    loads_ready: bool,
    pending_damping: f64,
    input_slot: Vec<u32>,
}

const STATE_FORMAT: &str = "grainlink-state-2";

impl Simulation {
    /// The whole state as JSON (floats written to round-trip exactly): a run
    /// restored from it goes on bitwise as if it had not stopped.
    pub fn save_state(&self) -> String {
        let s = SavedState {
            format: STATE_FORMAT.into(),
            config: self.config.clone(),
            grains: self.grains.clone(),
            bonds: self.bonds.clone(),
            contacts: self.contacts.clone(),
            platens: self.platens.clone(),
            platen_contacts: self.platen_contacts.clone(),
            events: self.events.clone(),
            time: self.time,
            step: self.step,
            dt: self.dt,
            critical_dt: self.critical_dt,
            ledger: self.ledger,
            initial_energy: self.initial_energy,
            energy_scale: self.energy_scale,
            loads_ready: self.loads_ready,
            pending_damping: self.pending_damping,
            input_slot: self.input_slot.clone(),
        };
        serde_json::to_string(&s).expect("state serialises")
    }

    /// Restores a simulation saved by `save_state`.
    pub fn from_state(json: &str, threads: usize) -> Result<Self> {
        let s: SavedState = serde_json::from_str(json).map_err(|e| Error::invalid("restart file", e.to_string(), "a state written by grainlink"))?;
        if s.format != STATE_FORMAT {
            return Err(Error::invalid("restart file format", s.format, STATE_FORMAT));
        }
        s.config.validate()?;
        let mut sim = Simulation::assemble(s.config, s.grains, s.bonds, s.platens, s.dt, s.critical_dt, threads)?;
        sim.contacts = s.contacts;
        sim.platen_contacts = s.platen_contacts;
        sim.events = s.events;
        sim.time = s.time;
        sim.step = s.step;
        sim.ledger = s.ledger;
        sim.initial_energy = s.initial_energy;
        sim.energy_scale = s.energy_scale;
        sim.loads_ready = s.loads_ready;
        sim.pending_damping = s.pending_damping;
        sim.input_slot = s.input_slot;
        Ok(sim)
    }
}
