//! Events emitted by the engine.

use crate::math::Vector;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A bond broke (MODEL.md §4). Emitted by the rupture pass, in bond id order within a step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BondBroken {
    /// Simulated time at the end of the step (s).
    pub time: f64,
    /// The step it broke in (steps since the start).
    pub step: u64,
    /// The bond's stable id.
    pub bond_id: u64,
    /// The ids of the bond's two grains.
    pub grain_i: u64,
    /// (see `grain_i`)
    pub grain_j: u64,
    /// The bond's contact point X (m).
    pub position: Vector,
    /// f_n (N), > 0 in traction.
    pub normal_force: f64,
    /// f_t (N).
    pub tangential_force: f64,
    /// M_γ (N·m).
    pub moment: f64,
    /// The criterion's terms (dimensionless; for the paraboloid: f_n/f_n^r, (f_t/f_t^r)², (M/M^r)²).
    pub terms: [f64; 3],
    /// ζ at rupture, ≥ 0.
    pub zeta: f64,
    /// Elastic energy the bond held when it broke (J).
    pub energy: f64,
}
