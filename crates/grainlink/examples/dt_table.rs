//! The energy error of a free bonded sample over 40 ms against the time
//! step, for the table of docs/guide.md (time step):
//!
//!     cargo run --release -p grainlink --example dt_table
//!
//! Two samples, each free (no platens, no gravity, no damping) and thrown
//! into motion by random translational velocities (components uniform in
//! ±0.05 m/s, too slow to break a bond: every run checks none broke): the
//! 5×5 hexagonal patch of the tests and the paper's 33 discs (rows 6, 5, 6,
//! 5, 6, 5 of tangent discs of radius 4 mm, MODEL.md §7). Two bond laws: the
//! paper's kinked one (Ψ_n 10.8e6 N/m in traction, 200e6 in compression)
//! and a smooth one (200e6 N/m both ways). For each dt (a fraction of the
//! stable step `Simulation::critical_dt`, set as `Config::dt` so fractions
//! above the accepted one run too), the largest |E(t) − E(0)| / E(0) over
//! 40 ms, E = kinetic + elastic, sampled every step, the worst of five
//! random draws ("unstable": it grew past 1e3, or a bond broke). Prints a
//! markdown table. An argument gives other fractions: `-- 0.3,0.4`.

use grainlink::bond::BondLawKind;
use grainlink::{Config, Error, LinearElasticBrittle, Simulation, Vector};

const R: f64 = 0.004;

fn next_uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5
}

/// The largest relative energy error over `duration` (s) at dt = `fraction`
/// × the stable step; also the stable step (s).
fn energy_error(counts: &[usize], law: LinearElasticBrittle, fraction: f64, seed: u64, duration: f64) -> (f64, f64) {
    let (mut g, b) = grainlink::generate::triangular_rows(counts, R);
    let mut s = seed;
    for x in g.iter_mut() {
        x.velocity = Vector::new(0.1 * next_uniform(&mut s), 0.1 * next_uniform(&mut s));
    }
    let base = Config { bond_law: BondLawKind::LinearElasticBrittle(law), ..Config::default() };
    // Built at the default dt, then set: fractions above the accepted one run too.
    let mut sim = Simulation::new(base, &g, &b, &[], 1).unwrap();
    let critical = sim.critical_dt;
    sim.dt = fraction * critical;
    let total = |sim: &Simulation| {
        let e = sim.energy();
        e.kinetic + e.elastic_bonds + e.elastic_contacts
    };
    let e0 = total(&sim);
    let steps = (duration / sim.dt).ceil() as u64;
    let mut worst = 0.0f64;
    for _ in 0..steps {
        match sim.run(1) {
            // A rebuild of the lists finds dt above the accepted fraction: known, go on.
            Ok(()) | Err(Error::TimeStepTooLarge { .. }) => {}
            Err(_) => return (f64::INFINITY, critical),
        }
        let e = total(&sim);
        worst = worst.max(((e - e0) / e0).abs());
        if !worst.is_finite() || worst > 1e3 || !sim.events.is_empty() {
            return (f64::INFINITY, critical);
        }
    }
    // A bond broken: the motion grew past the threshold, as unstable.
    (if sim.events.is_empty() { worst } else { f64::INFINITY }, critical)
}

fn main() {
    let kinked = LinearElasticBrittle::default();
    let smooth = LinearElasticBrittle { tensile_stiffness: kinked.compressive_stiffness, ..kinked };
    let fractions: Vec<f64> = std::env::args()
        .nth(1)
        .map_or(vec![0.05, 0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6], |a| {
            a.split(',').map(|x| x.parse().unwrap()).collect()
        });
    let patch = [5usize; 5];
    let paper = [6usize, 5, 6, 5, 6, 5];
    let (_, crit_paper) = energy_error(&paper, kinked, 0.1, 1, 0.0);
    let old_paper = 2.0 * (2700.0 * std::f64::consts::PI * R * R * 0.06 / 200e6f64).sqrt();
    println!("stable step of the paper's sample: {crit_paper:.4e} s (the former 2·sqrt(m/k_max): {old_paper:.4e} s)\n");
    println!("| dt / stable step | dt, paper's sample (s) | 5×5 patch, kinked | 5×5 patch, smooth | paper's sample, kinked | paper's sample, smooth |");
    println!("|---|---|---|---|---|---|");
    for &f in &fractions {
        let mut cells = Vec::new();
        for counts in [&patch[..], &paper[..]] {
            for law in [kinked, smooth] {
                let worst = (1..=5).map(|seed| energy_error(counts, law, f, seed, 0.04).0).fold(0.0f64, f64::max);
                cells.push(if worst.is_finite() { format!("{:.2}%", 100.0 * worst) } else { "unstable".into() });
            }
        }
        println!("| {f} | {:.3e} | {} | {} | {} | {} |", f * crit_paper, cells[0], cells[1], cells[2], cells[3]);
    }
}
