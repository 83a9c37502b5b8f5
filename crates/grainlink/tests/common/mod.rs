//! Helpers shared by the integration tests.
#![allow(dead_code)]

use grainlink::{BondSpec, Config, GrainSpec, PlatenSpec, Simulation, Vector};

/// The paper's grain: an aluminium cylinder of diameter 8 mm (MODEL.md §1).
pub const R: f64 = 0.004;

/// Mass of the paper's grain: ρ π R² L (kg).
pub fn paper_mass() -> f64 {
    2700.0 * std::f64::consts::PI * R * R * 0.06
}

/// Two tangent discs along x, bonded; grain 1 at the origin.
pub fn doublet(config: Config, hold_1: (bool, bool), hold_2: (bool, bool)) -> Simulation {
    let mut a = GrainSpec::new(1, Vector::new(0.0, 0.0), R);
    let mut b = GrainSpec::new(2, Vector::new(2.0 * R, 0.0), R);
    (a.fixed_translation, a.fixed_rotation) = hold_1;
    (b.fixed_translation, b.fixed_rotation) = hold_2;
    Simulation::new(config, &[a, b], &[BondSpec { id: 1, grain_i: 1, grain_j: 2 }], &[], 1).unwrap()
}

/// The next number of a linear congruential sequence (Knuth's MMIX
/// constants), uniform in [−0.5, 0.5): random but repeatable test inputs.
pub fn next_uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5
}

/// Gives every grain a random velocity (speed·u, speed·w), u and w from
/// `next_uniform` in turn from `seed` (so components in ±speed/2, m/s).
pub fn shake(grains: &mut [GrainSpec], seed: u64, speed: f64) {
    let mut seed = seed;
    for s in grains.iter_mut() {
        let (u, w) = (next_uniform(&mut seed), next_uniform(&mut seed));
        s.velocity = Vector::new(speed * u, speed * w);
    }
}

/// A hexagonal patch of `rows` rows of `cols` tangent discs, every tangent pair bonded.
pub fn hex_patch(rows: usize, cols: usize) -> (Vec<GrainSpec>, Vec<BondSpec>) {
    let mut g = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let x = 2.0 * R * c as f64 + if r % 2 == 1 { R } else { 0.0 };
            let y = R * 3f64.sqrt() * r as f64;
            g.push(GrainSpec::new((r * cols + c + 1) as u64, Vector::new(x, y + R), R));
        }
    }
    let b = grainlink::generate::bonds_at_contacts(&g, 1e-9);
    (g, b)
}

/// Horizontal platens below and above the given grains (touching, no overlap).
pub fn platens_around(g: &[GrainSpec], top_velocity: f64) -> Vec<PlatenSpec> {
    let ymin = g.iter().map(|s| s.position.y - s.radius).fold(f64::INFINITY, f64::min);
    let ymax = g.iter().map(|s| s.position.y + s.radius).fold(f64::NEG_INFINITY, f64::max);
    vec![
        PlatenSpec {
            point: Vector::new(0.0, ymin),
            normal: Vector::new(0.0, 1.0),
            velocity: Vector::ZERO,
            material: 0,
            control: Default::default(),
        },
        PlatenSpec {
            point: Vector::new(0.0, ymax),
            normal: Vector::new(0.0, -1.0),
            velocity: Vector::new(0.0, -top_velocity),
            material: 0,
            control: Default::default(),
        },
    ]
}

/// A 4 900-grain bonded patch (five chunks of 1 024, beyond the 4 096 from
/// which the step goes parallel on two threads) between platens, thrown
/// apart by random velocities (`shake`, seed 3, 24 m/s): bonds break at many
/// steps, in every chunk and across chunks, grains touch; local damping
/// 0.2, sorted in space every 100 steps, this Verlet skin (fraction of the
/// smallest radius), on `threads` threads.
pub fn shaken_patch(skin_fraction: f64, threads: usize) -> Simulation {
    let (mut g, b) = hex_patch(70, 70);
    shake(&mut g, 3, 24.0);
    let plat = platens_around(&g, 0.5);
    let config = Config { local_damping: 0.2, sort_interval: 100, skin_fraction, ..Config::default() };
    Simulation::new(config, &g, &b, &plat, threads).unwrap()
}
