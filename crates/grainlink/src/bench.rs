//! The throughput benchmark behind `grainlink bench` and `benches/lattice.rs`:
//! a bonded hexagonal lattice compressed between platens, contact detection
//! live, timed over a number of steps.

use crate::bond::{BondLawKind, Bonds};
use crate::boundary::PlatenSpec;
use crate::config::Config;
use crate::generate::{hexagonal_lattice_grains, hexagonal_lattice_pairs};
use crate::math::Vector;
use crate::sim::{InstructionSet, Simulation};
use crate::state::Grains;
use crate::Result;
use serde::Serialize;
use std::time::Instant;

/// What one benchmark run measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub discs: usize,
    pub bonds: usize,
    pub steps: u64,
    pub threads: usize,
    /// The vector instructions of the bond loop.
    pub instruction_set: InstructionSet,
    /// The bond law's `type` (its parameters the defaults: the paper's bond).
    pub bond_law: String,
    /// The time step (s).
    pub dt_s: f64,
    /// Building the sample and the engine (s).
    pub setup_s: f64,
    /// The timed steps (s).
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub broken_bonds: usize,
    pub neighbour_rebuilds: u64,
    /// FNV-1a hash of the bits of the final positions, angles and velocities.
    pub state_digest: String,
}

/// FNV-1a over the bits of positions, angles, velocities and angular velocities.
pub fn state_digest(sim: &Simulation) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    let g = &sim.grains;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for k in 0..g.len() {
        eat(g.position[k].x);
        eat(g.position[k].y);
        eat(g.angle[k]);
        eat(g.velocity[k].x);
        eat(g.velocity[k].y);
        eat(g.angular_velocity[k]);
    }
    format!("{h:016x}")
}

/// Compresses a square-ish bonded lattice of about `discs` discs of the
/// paper's size between two platens (upper one at 0.05 m/s, local damping
/// 0.7) for `steps` steps after 10 warm-up steps. The bond loop runs with
/// the widest vector instructions the processor has, or `isa`; bonds follow `bond_law`
/// (the paper's Eq. 4, or linear softening: its lanes also carry the
/// damage memory).
pub fn lattice_benchmark(
    discs: usize,
    steps: u64,
    threads: usize,
    isa: Option<InstructionSet>,
    bond_law: BondLawKind,
) -> Result<BenchReport> {
    let side = ((discs as f64).sqrt().round() as usize).max(2);
    let r = 0.004;
    let t0 = Instant::now();
    let config = Config { local_damping: 0.7, bond_law, ..Config::default() };
    // Built in stages, each list dropped once used: the peak memory is the engine's.
    let specs = hexagonal_lattice_grains(side, side, r);
    let grains = Grains::from_specs(&specs, &config.densities(), config.length)?;
    drop(specs);
    let (i, j) = hexagonal_lattice_pairs(side, side);
    let bonds = Bonds::from_sorted_pairs(i, j, &grains)?;
    let top = r + r * 3f64.sqrt() * (side - 1) as f64 + r;
    let platens = [
        PlatenSpec {
            point: Vector::new(0.0, 0.0),
            normal: Vector::new(0.0, 1.0),
            velocity: Vector::ZERO,
            material: 0,
            control: Default::default(),
        },
        PlatenSpec {
            point: Vector::new(0.0, top),
            normal: Vector::new(0.0, -1.0),
            velocity: Vector::new(0.0, -0.05),
            material: 0,
            control: Default::default(),
        },
    ];
    let mut sim = Simulation::from_parts(config, grains, bonds, &platens, threads)?;
    if let Some(isa) = isa {
        sim.set_instruction_set(isa)?;
    }
    sim.run(10)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let t = Instant::now();
    sim.run(steps)?;
    let wall_s = t.elapsed().as_secs_f64();
    let n = sim.grains.len();
    Ok(BenchReport {
        discs: n,
        bonds: sim.bonds.len(),
        steps,
        threads,
        instruction_set: sim.instruction_set(),
        bond_law: bond_law.name(),
        dt_s: sim.dt,
        setup_s,
        wall_s,
        particle_steps_per_s: n as f64 * steps as f64 / wall_s,
        broken_bonds: sim.bonds.len() - sim.bonds.intact_count(),
        neighbour_rebuilds: sim.neighbour_rebuilds(),
        state_digest: state_digest(&sim),
    })
}
