//! The time step (issue #16): the stable step 2/sqrt(λ_bound) bounds every
//! mode of the network, the accepted and default fractions of it keep a
//! free bonded sample's energy, and a step above the accepted one is
//! refused, at the start or when contacts made during a run lower it.

mod common;
use common::*;
use grainlink::bond::BondLawKind;
use grainlink::config::MAX_DT_FRACTION;
use grainlink::sim::{gershgorin_bound, stable_time_step};
use grainlink::{BondSpec, Config, Error, GrainSpec, LinearElasticBrittle, Simulation, Vector};

/// The paper's sample (MODEL.md §7; python/grainlink/samples.py
/// delenne2002): rows 6, 5, 6, 5, 6, 5 of tangent discs of radius 4 mm,
/// the rows of 5 shifted by R; every tangent pair bonded (77 bonds).
fn paper_sample() -> (Vec<GrainSpec>, Vec<BondSpec>) {
    let (g, b) = grainlink::generate::triangular_rows(&[6, 5, 6, 5, 6, 5], R);
    assert_eq!((g.len(), b.len()), (33, 77));
    (g, b)
}

/// The paper's law with the compression stiffness both ways: the stiffest
/// linearisation of the kinked law, and the "smooth" law of the table.
fn smooth() -> LinearElasticBrittle {
    let l = LinearElasticBrittle::default();
    LinearElasticBrittle { tensile_stiffness: l.compressive_stiffness, ..l }
}

fn config_of(law: LinearElasticBrittle) -> Config {
    Config { bond_law: BondLawKind::LinearElasticBrittle(law), ..Config::default() }
}

/// The largest eigenvalue of M^{-1/2} K M^{-1/2} (1/s²), computed without
/// the engine's bound: K is the Hessian of the engine's own elastic energy
/// (`Simulation::energy`, Eq. 1 and 4) by central second differences about
/// the reference state, smooth law (so every bond at the compression
/// stiffness), M the grains' masses and inertias; all eigenvalues by cyclic
/// Jacobi rotations.
fn true_lambda_max(g: &[GrainSpec], b: &[BondSpec]) -> f64 {
    let mut sim = Simulation::new(config_of(smooth()), g, b, &[], 1).unwrap();
    let n = 3 * g.len();
    let h = [1e-7, 1e-7, 1e-7 / R];
    let (x0, a0) = (sim.grains.position.clone(), sim.grains.angle.clone());
    let mut energy_at = |moves: &[(usize, f64)]| {
        for k in 0..g.len() {
            sim.grains.position[k] = x0[k];
            sim.grains.set_angle(k, a0[k]);
        }
        for &(p, s) in moves {
            let k = p / 3;
            match p % 3 {
                0 => sim.grains.position[k].x += s * h[0],
                1 => sim.grains.position[k].y += s * h[1],
                _ => sim.grains.set_angle(k, a0[k] + s * h[2]),
            }
        }
        sim.energy().elastic_bonds
    };
    let mass = |p: usize| {
        let m = 2700.0 * std::f64::consts::PI * g[p / 3].radius * g[p / 3].radius * 0.06;
        if p % 3 == 2 {
            0.5 * m * g[p / 3].radius * g[p / 3].radius
        } else {
            m
        }
    };
    let mut a = vec![0.0; n * n];
    for p in 0..n {
        for q in p..n {
            let mut e =
                |sp: f64, sq: f64| if p == q { energy_at(&[(p, sp + sq)]) } else { energy_at(&[(p, sp), (q, sq)]) };
            let k = (e(1.0, 1.0) - e(1.0, -1.0) - e(-1.0, 1.0) + e(-1.0, -1.0)) / (4.0 * h[p % 3] * h[q % 3]);
            a[p * n + q] = k / (mass(p) * mass(q)).sqrt();
            a[q * n + p] = a[p * n + q];
        }
    }
    // Cyclic Jacobi: rotate off-diagonal entries to zero until they are negligible.
    for _sweep in 0..50 {
        let off: f64 = (0..n)
            .flat_map(|p| (0..n).filter(move |&q| q != p).map(move |q| (p, q)))
            .map(|(p, q)| a[p * n + q] * a[p * n + q])
            .sum();
        let diag: f64 = (0..n).map(|p| a[p * n + p] * a[p * n + p]).sum();
        if off <= 1e-24 * diag {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let (c, s) = (1.0 / (t * t + 1.0).sqrt(), t / (t * t + 1.0).sqrt());
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
            }
        }
    }
    (0..n).map(|p| a[p * n + p]).fold(f64::NEG_INFINITY, f64::max)
}

/// The bound of the network alone (no contacts), as the engine computes it.
fn network_bound(g: &[GrainSpec], b: &[BondSpec], law: LinearElasticBrittle) -> f64 {
    let sim = Simulation::new(config_of(law), g, b, &[], 1).unwrap();
    gershgorin_bound(&sim.config, &sim.grains, &sim.bonds, &[], &[], &mut Vec::new())
}

/// The former critical step 2·sqrt(m/k_max), k_max = 200e6 N/m: the unit of the figures.
fn former_critical() -> f64 {
    2.0 * (paper_mass() / 200e6).sqrt()
}

/// Expected: λ_bound ≥ λ_max for a free pair, the 5×5 patch and the
/// paper's sample. Independent checks of the λ_max computed: for the pair,
/// the normal mode of two masses on a spring, λ = 2 Ψ_n/m (Ψ_n = 200e6
/// N/m), within the Hessian's 1e-6; the patch's and the sample's limits
/// 2/sqrt(λ_max) at 0.42–0.43 × the former critical step, the issue's
/// eigen-solves (0.415–0.435 allowed).
#[test]
fn the_gershgorin_bound_is_above_the_largest_eigenvalue() {
    let pair = (
        vec![GrainSpec::new(1, Vector::ZERO, R), GrainSpec::new(2, Vector::new(2.0 * R, 0.0), R)],
        vec![BondSpec { id: 1, grain_i: 1, grain_j: 2 }],
    );
    let lambda = true_lambda_max(&pair.0, &pair.1);
    let analytic = 2.0 * 200e6 / paper_mass();
    assert!((lambda - analytic).abs() < 1e-6 * analytic, "pair: λ_max {lambda:e}, 2Ψ_n/m {analytic:e}");
    for law in [LinearElasticBrittle::default(), smooth()] {
        let bound = network_bound(&pair.0, &pair.1, law);
        assert!(bound >= lambda, "pair: bound {bound:e} < λ_max {lambda:e}");
        // The pair's bound is close: its normal rows are exact, the shear–rotation coupling adds 2√2 Ψ_t/m.
        assert!(bound < 1.05 * lambda, "pair: bound {bound:e}");
    }
    for (name, (g, b)) in [("5×5 patch", hex_patch(5, 5)), ("paper's sample", paper_sample())] {
        let lambda = true_lambda_max(&g, &b);
        let ratio = stable_time_step(lambda) / former_critical();
        eprintln!(
            "{name}: λ_max {lambda:e} 1/s², limit {ratio:.4} × the former critical step, bound / λ_max {:.3}",
            network_bound(&g, &b, smooth()) / lambda
        );
        assert!((0.415..0.435).contains(&ratio), "{name}: limit {ratio} × the former critical step");
        for law in [LinearElasticBrittle::default(), smooth()] {
            let bound = network_bound(&g, &b, law);
            assert!(bound >= lambda, "{name}: bound {bound:e} < λ_max {lambda:e}");
        }
    }
}

/// The largest |E(t) − E(0)| / E(0) of a free sample (no damping, gravity
/// or platens; E kinetic + elastic) over 40 ms at dt = `fraction` × the
/// stable step, random translational velocities (±0.05 m/s, `shake`, too
/// slow to break a bond, checked), sampled every step; the worst of three draws.
fn energy_error(sample: &(Vec<GrainSpec>, Vec<BondSpec>), law: LinearElasticBrittle, fraction: f64) -> f64 {
    let mut worst = 0.0f64;
    for seed in 1..=3 {
        let mut g = sample.0.clone();
        shake(&mut g, seed, 0.1);
        let critical = Simulation::new(config_of(law), &g, &sample.1, &[], 1).unwrap().critical_dt;
        let config = Config { dt: Some(fraction * critical), ..config_of(law) };
        let mut sim = Simulation::new(config, &g, &sample.1, &[], 1).unwrap();
        let total = |s: &Simulation| {
            let e = s.energy();
            e.kinetic + e.elastic_bonds + e.elastic_contacts
        };
        let e0 = total(&sim);
        for _ in 0..(0.04 / sim.dt).ceil() as u64 {
            sim.run(1).unwrap();
            worst = worst.max(((total(&sim) - e0) / e0).abs());
        }
        assert!(sim.events.is_empty(), "no bond breaks");
    }
    worst
}

/// Expected, at the largest accepted dt (0.4 × the stable step): the energy
/// stays within the 25% over 40 ms, kinked law and smooth law
/// (measured, examples/dt_table, five draws: kinked 8.9–11.9%, smooth 3.6–3.8%).
/// At the default (0.35, 1.271e-6 s on the paper's sample, today's
/// 1.276e-6 s): kinked law within 10%, the top of what the issue measured
/// at today's default (3–10%; measured here 6.9–8.5%); smooth law within
/// (ω_max dt)²/4 = 5.5%, velocity Verlet's energy error on its fastest mode
/// (ω_max dt = 2 × 0.35/1.49, 1.49 the true limit over the stable step:
/// 0.425/0.284 of the former critical step) (measured 2.8–2.9%).
#[test]
fn the_energy_of_a_free_patch_stays_bounded_at_the_accepted_and_default_steps() {
    assert_eq!(MAX_DT_FRACTION, 0.4);
    assert_eq!(Config::default().dt_fraction, 0.35);
    for (name, sample) in [("5×5 patch", hex_patch(5, 5)), ("paper's sample", paper_sample())] {
        for (law, default_tolerance) in [(LinearElasticBrittle::default(), 0.10), (smooth(), 0.055)] {
            let at_max = energy_error(&sample, law, MAX_DT_FRACTION);
            assert!(at_max < 0.25, "{name}, {law:?}: {at_max} at the largest accepted dt");
            let at_default = energy_error(&sample, law, Config::default().dt_fraction);
            eprintln!(
                "{name}, Ψ_n⁺ = {:e} N/m: {:.2}% at 0.4, {:.2}% at the default",
                law.tensile_stiffness,
                100.0 * at_max,
                100.0 * at_default
            );
            assert!(at_default < default_tolerance, "{name}, {law:?}: {at_default} at the default dt");
        }
    }
}

/// Expected: the default dt of the paper's sample is no larger than today's
/// 0.1 × 2·sqrt(m/k_max) = 1.2762e-6 s, and within 1% of it (same accuracy).
#[test]
fn the_default_step_of_the_paper_sample_is_that_of_before() {
    let (g, b) = paper_sample();
    let sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    let before = 0.1 * former_critical();
    assert!(sim.dt <= before && sim.dt > 0.99 * before, "dt {:e} s, before {before:e} s", sim.dt);
}

/// Expected: a dt above 0.4 × the stable step is refused by
/// `Simulation::new` (`TimeStepTooLarge`, naming the limit), and so is a
/// `dt_fraction` above 0.4 (`InvalidInput`); 0.4 itself is accepted.
#[test]
fn a_step_above_the_accepted_fraction_is_refused() {
    let (g, b) = paper_sample();
    let stable = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap().critical_dt;
    let over = Config { dt: Some(0.41 * stable), ..Config::default() };
    match Simulation::new(over, &g, &b, &[], 1) {
        Err(Error::TimeStepTooLarge { dt, limit, critical, fraction, step: None }) => {
            assert!(dt == 0.41 * stable && limit == 0.4 * stable && critical == stable && fraction == 0.4);
        }
        other => panic!("expected TimeStepTooLarge, got {:?}", other.err()),
    }
    assert!(matches!(
        Simulation::new(Config { dt_fraction: 0.41, ..Config::default() }, &g, &b, &[], 1),
        Err(Error::InvalidInput { .. })
    ));
    assert!(Simulation::new(Config { dt_fraction: 0.4, ..Config::default() }, &g, &b, &[], 1).is_ok());
}

/// Contacts made during a run: nine light dense discs (radius 2 mm,
/// density 4 × 2700 kg/m³, the centre's mass m) close in on a centre disc
/// of 4 mm, unbonded, from 1 mm away at 0.5 m/s. Apart, the stable step is
/// the six-neighbour bound's, translation row 6 (2k + 2√2 k_t)/m (k = 200e6
/// N/m, k_t = 4.2e6 N/m, the bond's shear; docs/theory.md); once all nine
/// are within reach of the centre, its row is 9 × 2k/m (contacts of the
/// paper's law have no tangential spring): the stable step falls by
/// sqrt(6 (2k + 2√2 k_t) / (9 · 2k)) = 0.829, below dt / 0.4 at the default
/// 0.35 (eight would give 0.879: 0.4 × 0.879 > 0.35, no stop). Expected: the
/// run stops after the step at which the nine touch the centre, with
/// `TimeStepTooLarge { step: Some(_) }` naming it, not before (they start
/// 1 mm apart and take some 1 500 steps to close it).
#[test]
fn a_run_stops_when_contacts_lower_the_stable_step_below_the_accepted_one() {
    let mut config = Config::default();
    config.materials.push(grainlink::config::Material { name: "dense".into(), density: 4.0 * 2700.0 });
    let mut g = vec![GrainSpec::new(0, Vector::ZERO, R)];
    for k in 0..9 {
        let u = Vector::new(1.0, 0.0).rotated(2.0 * std::f64::consts::PI / 9.0 * k as f64);
        let mut s = GrainSpec::new(k + 1, u * (R + 0.002 + 0.001), 0.002);
        s.material = 1;
        s.velocity = u * -0.5;
        g.push(s);
    }
    let mut sim = Simulation::new(config, &g, &[], &[], 1).unwrap();
    let start = sim.critical_dt;
    let (k, kt) = (200e6, 4.2e6);
    let expected = (6.0 * (2.0 * k + 2.0 * 2f64.sqrt() * kt) / (9.0 * 2.0 * k)).sqrt();
    match sim.run(20_000) {
        Err(e @ Error::TimeStepTooLarge { step: Some(step), critical, .. }) => {
            assert!(step == sim.step && step > 100, "stopped at step {step}");
            assert!(
                (critical / start - expected).abs() < 1e-9,
                "stable step {critical:e} s from {start:e} s, ratio {} expected {expected}",
                critical / start
            );
            assert!(e.to_string().contains(&format!("at step {step}")), "{e}");
            assert_eq!(sim.contacts.len(), 9, "stopped when the nine touch");
        }
        other => panic!("expected TimeStepTooLarge mid-run, got {other:?}"),
    }
}
