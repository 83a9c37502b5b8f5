//! Throughput of the whole step on a bonded hexagonal lattice compressed
//! between platens, contact detection live. Prints particle-steps per second.
//!
//!     cargo bench -p grainlink --bench lattice -- [side] [steps] [threads]
//!
//! Defaults: a 100 × 100 lattice (10 000 discs), 2 000 steps, 1 thread.

use grainlink::{BondSpec, Config, GrainSpec, PlatenSpec, Simulation, Vec2};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let side = *args.first().unwrap_or(&100);
    let steps = *args.get(1).unwrap_or(&2000) as u64;
    let threads = *args.get(2).unwrap_or(&1);
    let r = 0.004;
    let mut grains = Vec::with_capacity(side * side);
    for row in 0..side {
        for col in 0..side {
            let x = r + 2.0 * r * col as f64 + if row % 2 == 1 { r } else { 0.0 };
            let y = r + r * 3f64.sqrt() * row as f64;
            grains.push(GrainSpec::new((row * side + col) as u64, Vec2::new(x, y), r));
        }
    }
    // Bonds to the right neighbour and the two above: the tangent pairs.
    let mut bonds = Vec::new();
    let id = |row: usize, col: usize| (row * side + col) as u64;
    for row in 0..side {
        for col in 0..side {
            let mut add = |j: u64| bonds.push(BondSpec { id: bonds.len() as u64, grain_i: id(row, col), grain_j: j });
            if col + 1 < side {
                add(id(row, col + 1));
            }
            if row + 1 < side {
                let (a, b) = if row % 2 == 0 { (col as isize - 1, col as isize) } else { (col as isize, col as isize + 1) };
                for c in [a, b] {
                    if c >= 0 && (c as usize) < side {
                        add(id(row + 1, c as usize));
                    }
                }
            }
        }
    }
    let top = r + r * 3f64.sqrt() * (side - 1) as f64 + r;
    let platens = [
        PlatenSpec { point: Vec2::new(0.0, 0.0), normal: Vec2::new(0.0, 1.0), velocity: Vec2::ZERO, material: 0, control: Default::default() },
        PlatenSpec { point: Vec2::new(0.0, top), normal: Vec2::new(0.0, -1.0), velocity: Vec2::new(0.0, -0.05), material: 0, control: Default::default() },
    ];
    let config = Config { local_damping: 0.7, ..Config::default() };
    let t0 = Instant::now();
    let mut sim = Simulation::new(config, &grains, &bonds, &platens, threads).expect("valid lattice");
    let setup = t0.elapsed().as_secs_f64();
    sim.run(10).unwrap(); // warm-up
    let t = Instant::now();
    sim.run(steps).unwrap();
    let wall = t.elapsed().as_secs_f64();
    let n = sim.grains.len();
    println!(
        "{{\"discs\": {n}, \"bonds\": {}, \"steps\": {steps}, \"threads\": {threads}, \"setup_s\": {setup:.3}, \"wall_s\": {wall:.3}, \"particle_steps_per_s\": {:.4e}, \"broken_bonds\": {}, \"platen_force_N\": {:.1}}}",
        sim.bonds.len(),
        n as f64 * steps as f64 / wall,
        sim.bonds.len() - sim.bonds.intact_count(),
        sim.platens[1].normal_force()
    );
}
