//! Conservation with damping off (MODEL.md §3: loads at the bond point keep
//! linear and angular momentum exactly; §6: velocity Verlet).

mod common;
use common::*;
use grainlink::{BondLawKind, BondSpec, Config, GrainSpec, LinearSoftening, Simulation, Vector};

#[test]
fn momentum_and_angular_momentum_are_kept_to_round_off() {
    // A bonded patch and two loose grains thrown at it: bonds, rupture and
    // contacts all act, and no external load.
    let (mut g, b) = hex_patch(3, 4);
    let mut seed = 1u64;
    for s in g.iter_mut() {
        let u = next_uniform(&mut seed);
        s.velocity = Vector::new(0.3 * u, -0.2 * u);
        s.angular_velocity = 40.0 * u;
    }
    let mut bullet = GrainSpec::new(100, Vector::new(0.012, 0.03), R);
    bullet.velocity = Vector::new(0.0, -20.0);
    g.push(bullet);
    let mut other = GrainSpec::new(101, Vector::new(-0.02, 0.006), R * 0.7);
    other.velocity = Vector::new(4.0, 0.0);
    g.push(other);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    let (p0, l0) = (sim.grains.momentum(), sim.grains.angular_momentum());
    let mut touched = 0;
    for _ in 0..20_000 {
        sim.run(1).unwrap();
        touched = touched.max(sim.contacts.len());
    }
    assert!(
        touched > 0 && !sim.events.is_empty(),
        "the test must exercise contacts ({touched}) and rupture ({})",
        sim.events.len()
    );
    let (p1, l1) = (sim.grains.momentum(), sim.grains.angular_momentum());
    let pscale = (0..sim.grains.len()).map(|k| sim.grains.mass(k)).sum::<f64>() * 4.0;
    assert!((p1 - p0).norm() < 1e-12 * pscale, "Δp = {:?}", p1 - p0);
    let lscale = pscale * 0.05;
    assert!((l1 - l0).abs() < 1e-12 * lscale, "ΔL = {}", l1 - l0);
}

#[test]
fn a_damaging_law_keeps_momentum_across_the_chunks_the_step_cuts_the_grains_into() {
    // 3 600 grains, sorted in space, cut into four chunks of 1 024 slots: a
    // bond across two chunks is evaluated by a pass of its own and its loads
    // added by two tasks (one per end), its damage written once; the pair
    // loads must stay opposite (MODEL.md §3), or momentum would drift by
    // ~ΔD × 1e3 N × dt per step (it did, by 1e2 kg·m/s, when the i side was
    // given undamaged loads). Random velocities (±15 m/s) damage bonds
    // everywhere; no external load, damping off.
    let (mut g, b) = hex_patch(60, 60);
    let mut seed = 5u64;
    for s in g.iter_mut() {
        let (u, w) = (next_uniform(&mut seed), next_uniform(&mut seed));
        (s.velocity, s.angular_velocity) = (Vector::new(30.0 * u, 30.0 * w), 400.0 * (u - w));
    }
    let config = Config { bond_law: BondLawKind::LinearSoftening(LinearSoftening::default()), ..Config::default() };
    let mut sim = Simulation::new(config, &g, &b, &[], 1).unwrap();
    let (p0, l0) = (sim.grains.momentum(), sim.grains.angular_momentum());
    sim.run(1_500).unwrap();
    let damaged = sim.bond_damage().iter().zip(&sim.bonds.intact).filter(|(&d, &ok)| ok && d > 0.0).count();
    assert!(
        damaged > 1_000 && !sim.events.is_empty(),
        "{damaged} bonds damaged and intact, {} broken",
        sim.events.len()
    );
    let (p1, l1) = (sim.grains.momentum(), sim.grains.angular_momentum());
    // Scales: Σm × the largest speed, and that times the sample's size (0.5 m).
    let pscale = (0..sim.grains.len()).map(|k| sim.grains.mass(k)).sum::<f64>() * 15.0;
    assert!((p1 - p0).norm() < 1e-12 * pscale, "Δp = {:?}, scale {pscale:e}", p1 - p0);
    assert!((l1 - l0).abs() < 1e-12 * pscale * 0.5, "ΔL = {:e}", l1 - l0);
}

/// d_n of the bond between the two grains of a free doublet.
fn normal_displacement(sim: &Simulation) -> f64 {
    sim.bonds.kinematics_of(0, &sim.grains).normal_displacement
}

#[test]
fn free_doublet_vibrates_with_the_analytic_period_and_keeps_energy() {
    // Two free grains, bonded, opening and closing with small amplitude.
    // Analytic period of the bilinear spring (MODEL.md §3), reduced mass m/2:
    // T = π sqrt(μ/Ψ_traction) + π sqrt(μ/Ψ_compression).
    let mut a = GrainSpec::new(1, Vector::new(0.0, 0.0), R);
    let mut c = GrainSpec::new(2, Vector::new(2.0 * R, 0.0), R);
    a.velocity = Vector::new(-1e-3, 0.0);
    c.velocity = Vector::new(1e-3, 0.0);
    // dt = 0.025 dt_crit: Verlet's energy error wanders (bounded, no trend) by
    // O((ω dt)²) at each pass through the stiffness kink at d_n = 0: ±0.7% of
    // the energy per period at the default 0.1 dt_crit, ±0.05% here.
    let config = Config { dt_fraction: 0.025, ..Config::default() };
    let mut sim = Simulation::new(config, &[a, c], &[BondSpec { id: 1, grain_i: 1, grain_j: 2 }], &[], 1).unwrap();
    let mu = 0.5 * paper_mass();
    let period = std::f64::consts::PI * ((mu / 10.8e6).sqrt() + (mu / 200e6).sqrt());
    let total = |s: &Simulation| {
        let e = s.energy();
        e.kinetic + e.elastic_bonds
    };
    let e0 = total(&sim);
    let steps = 100_000usize;
    let mut energy = Vec::with_capacity(steps);
    let mut crossings = Vec::new(); // (interpolated time, step index)
    let mut prev = normal_displacement(&sim);
    for s in 0..steps {
        sim.run(1).unwrap();
        let dn = normal_displacement(&sim);
        if prev < 0.0 && dn >= 0.0 {
            // Linear interpolation of the up-crossing time.
            crossings.push((sim.time - sim.dt * dn / (dn - prev), s));
        }
        prev = dn;
        energy.push(total(&sim));
    }
    // Mean energy of each period (between up-crossings): the step-to-step
    // fluctuation of Verlet averages out. The drift is the least-squares trend
    // of these means over the whole run.
    let n = crossings.len();
    let means: Vec<(f64, f64)> = crossings
        .windows(2)
        .map(|w| (w[0].0, energy[w[0].1..w[1].1].iter().sum::<f64>() / (w[1].1 - w[0].1) as f64))
        .collect();
    let (mt, me) = (
        means.iter().map(|p| p.0).sum::<f64>() / means.len() as f64,
        means.iter().map(|p| p.1).sum::<f64>() / means.len() as f64,
    );
    let slope = means.iter().map(|p| (p.0 - mt) * (p.1 - me)).sum::<f64>()
        / means.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    let drift = (slope * sim.time).abs();
    let wander = means.iter().map(|p| (p.1 - me).abs()).fold(0.0, f64::max);
    assert!(wander < 1e-3 * e0, "per-period energy wanders by {wander:e} J of {e0:e} J");
    assert!(sim.events.is_empty());
    let measured = (crossings[n - 1].0 - crossings[0].0) / (n - 1) as f64;
    assert!((measured - period).abs() < 0.005 * period, "period {measured:e} s vs analytic {period:e} s");
    assert!(drift < 1e-4 * e0, "energy drift {drift:e} J over {steps} steps, energy {e0:e} J");
}

#[test]
fn one_and_two_threads_give_bitwise_identical_runs() {
    // Every grain sums its loads in one fixed order and every energy is
    // summed by fixed chunks, so the thread count cannot change a bit. A
    // run with rupture and contacts: 4 900 grains (over the 4 096 from which
    // the step goes parallel: 5 chunks of 1 024) and ~14 500 bonds; random
    // velocities (±15 m/s: more kinetic energy than the bonds can hold)
    // break bonds and make contacts.
    let run = |threads: usize| {
        let (mut g, b) = hex_patch(70, 70);
        shake(&mut g, 11, 30.0);
        let plat = platens_around(&g, 0.2);
        let config = Config { local_damping: 0.2, ..Config::default() };
        let mut sim = Simulation::new(config, &g, &b, &plat, threads).unwrap();
        sim.run(1_500).unwrap();
        assert!(
            sim.events.len() > 100 && sim.contacts.len() > 100,
            "{} events, {} contacts",
            sim.events.len(),
            sim.contacts.len()
        );
        let bits: Vec<u64> = sim
            .grains
            .position
            .iter()
            .zip(&sim.grains.velocity)
            .flat_map(|(p, v)| [p.x.to_bits(), p.y.to_bits(), v.x.to_bits(), v.y.to_bits()])
            .chain(sim.grains.angle.iter().map(|a| a.to_bits()))
            .collect();
        (bits, sim.events.len(), format!("{:?}", sim.energy()))
    };
    assert_eq!(run(1), run(2));
}
