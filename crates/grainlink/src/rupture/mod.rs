//! Rupture criteria (MODEL.md §4), separate from the bond laws: after the
//! loads of a step are known, one pass walks the intact bonds in id order,
//! breaks those whose criterion is reached and emits a `BondBroken` event.

pub mod paraboloid;

use crate::bond::BondLoads;
use crate::error::Result;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use paraboloid::Paraboloid;

/// A rupture criterion κ(f_n, f_t, M_γ) = 0, Eq. (3), written as
/// ζ = Σ terms − 1: the bond holds while ζ < 0 and breaks when ζ ≥ 0.
pub trait RuptureCriterion: Sync + Send {
    /// The criterion's three terms, from the normal force, the tangential
    /// force and the moment (dimensionless).
    fn terms(&self, loads: &BondLoads) -> [f64; 3];
    fn validate(&self) -> Result<()>;
}

/// ζ from the criterion's terms, Eq. (5): ζ = Σ terms − 1.
#[inline]
pub fn zeta(terms: &[f64; 3]) -> f64 {
    terms[0] + terms[1] + terms[2] - 1.0
}

/// The built-in criteria, chosen by `type`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum CriterionKind {
    /// The paper's paraboloid, Eq. (5).
    Paraboloid(Paraboloid),
}

impl Default for CriterionKind {
    fn default() -> Self {
        CriterionKind::Paraboloid(Paraboloid::default())
    }
}

impl CriterionKind {
    pub fn validate(&self) -> Result<()> {
        match self {
            CriterionKind::Paraboloid(c) => c.validate(),
        }
    }
}
