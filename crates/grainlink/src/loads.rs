//! The loads pair interactions exchange, shared by the bond laws, the
//! rupture criteria and the contact laws (which otherwise do not know one
//! another): a bond's loads in its own frame, a pair's loads on its two
//! grains, and the load factor a law with damage measures itself by.

use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// The loads a bond carries (MODEL.md §3): f_n > 0 is traction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondLoads {
    /// f_n (N), > 0 in traction.
    pub normal_force: f64,
    /// f_t (N).
    pub tangential_force: f64,
    /// M_γ (N·m).
    pub moment: f64,
}

/// Loads of one pair interaction on its two grains, ready to be summed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairLoad {
    /// Force on grain i (N); grain j gets the opposite.
    pub force_i: Vector,
    /// Torque on grain i (N·m).
    pub torque_i: f64,
    /// Torque on grain j (N·m).
    pub torque_j: f64,
}

/// The load factor s ≥ 0 of a bond's loads (dimensionless): the loads
/// divided by s lie on the rupture surface (s = 1 on it, s > 1 beyond),
/// homogeneous of degree 1 in the loads (MODEL.md §4). All a bond law with
/// damage needs of the rupture criterion (every `RuptureCriterion` is one).
pub trait LoadFactor {
    fn load_factor(&self, loads: &BondLoads) -> f64;
}
