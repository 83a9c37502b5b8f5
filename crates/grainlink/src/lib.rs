//! grainlink: a discrete element engine for cohesive granular media.
//!
//! 2D discs glued by bonds that carry force and moment (Delenne, El Youssoufi
//! & Bénet, C. R. Mécanique 330, 2002), broken by a rupture criterion, then
//! touching and rubbing as frictional contacts. See `ARCHITECTURE.md` and
//! `docs/theory.md` for the map from each equation to its code.

// `!(x < limit)` is how the engine's guards catch NaN as well as a value out
// of range (a NaN fails every comparison): clippy's preferred `partial_cmp`
// form would hide that intent.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// The parallel passes zip a grain's field slices into one tuple per chunk;
// naming each tuple type would not make them clearer.
#![allow(clippy::type_complexity)]

pub mod bench;
pub mod bond;
pub mod boundary;
mod buffers;
pub mod config;
pub mod contact;
pub mod deposit;
pub mod detect;
pub mod energy;
pub mod error;
pub mod events;
pub mod generate;
pub mod genesis;
pub mod huge_pages;
pub mod integrate;
pub mod loads;
pub mod math;
pub mod par;
pub mod restart;
pub mod rupture;
pub mod sim;
pub mod simd;
pub mod state;

pub use bond::{BondLawKind, BondSpec, LinearElasticBrittle, LinearSoftening};
pub use boundary::{ContactFeed, PlatenControl, PlatenSpec};
pub use config::Config;
pub use contact::{ContactLawKind, ContactMemory, CundallStrack, ViscousCoulomb};
pub use error::{Error, Result};
pub use events::BondBroken;
pub use math::Vector;
pub use rupture::{CriterionKind, LinearSum, MohrCoulomb, Paraboloid, SeparateThresholds};
pub use sim::Simulation;
pub use state::GrainSpec;
