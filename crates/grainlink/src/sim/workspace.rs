//! The workspace of a simulation (rapier's pattern): what is not the state,
//! the config or the ledger — the tables derived from the state, the scratch
//! buffers of the passes, reused from step to step (no step allocates), and
//! the values one pass leaves for the next. A restart rebuilds it from the
//! state, except `pending_damping`, which the restart file carries.

use super::bond_chunks::BondChunks;
use super::neighbours::Neighbours;
use crate::error::Error;
use crate::par::Partial;

#[derive(Default)]
pub(crate) struct Workspace {
    // Derived from the state (rebuilt when bonds, slots or materials change).
    /// For bonds sorted by (i, j): bonds first_bond[k]..first_bond[k+1] have i = k.
    pub first_bond: Vec<u32>,
    /// How bonds are shared among threads (see `bond_chunks.rs`).
    pub chunks: BondChunks,
    /// The friction coefficient of each pair of materials, row-major (`Config::friction_matrix`).
    pub friction: Vec<f64>,
    pub n_materials: usize,
    /// The smallest radius squared (m²): a drift whose largest step is
    /// not below it (or NaN) makes the divergence check look grain by grain.
    pub step_limit2: f64,
    /// Slots of the grains with a driven degree of freedom.
    pub driven: Vec<u32>,
    /// `Simulation::bond_slots_by_id`, once asked for (emptied by a spatial sort).
    pub bond_slots_by_id: std::sync::OnceLock<Vec<u32>>,

    // Contact detection.
    /// The Verlet lists.
    pub neighbours: Neighbours,
    /// The candidate pairs that touch this step (scratch of `detect_contacts`).
    pub found: Vec<(u32, u32)>,
    /// Contacts (with grains and platens) of each grain this step, by slot.
    pub contact_count: Vec<u32>,
    /// Gershgorin rows of each grain's intact bonds (1/s²), and scratch for its contacts'.
    pub stability_rows: Vec<[f64; 2]>,
    pub contact_rows: Vec<[f64; 2]>,

    // What one pass leaves for the next.
    /// Partial results of the passes, one per chunk of grains or bonds.
    pub partial: Vec<Partial>,
    /// Whether the last bond pass flagged a bond for the rupture pass.
    pub any_fails: bool,
    /// Per chunk of grains, whether the next `kick_drift` must still kick and
    /// drift it (false: the last bond pass did); empty: every chunk.
    pub drift_due: Vec<bool>,
    /// The largest squared step of a grain among the chunks the last bond pass drifted (m²).
    pub drifted_step2: f64,
    /// Work of the damping over the first half kick of the next step (J),
    /// known when the loads are (booked to the ledger when the kick is made).
    pub pending_damping: f64,
    /// Set when a rebuild found dt above the accepted fraction of the stable step.
    pub time_step_breach: Option<Error>,
}

impl Workspace {
    /// A workspace of these derived tables, its buffers empty.
    pub fn new(first_bond: Vec<u32>, friction: Vec<f64>, n_materials: usize, step_limit2: f64) -> Self {
        Workspace { first_bond, friction, n_materials, step_limit2, ..Default::default() }
    }
}
