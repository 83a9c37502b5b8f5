//! A run that goes non-physical stops with an error naming the step, the
//! time, the grain (or platen) and the quantity (issue #16): a state gone
//! non-finite (named at the step and grain where it first did, not at the
//! periodic check), a grain or platen moving its radius or more in one step,
//! an energy balance error beyond `max_energy_error` of the energy in play.

mod common;
use common::*;
use grainlink::{Config, Error, GrainSpec, Simulation, Vector};

/// A 6 × 6 bonded patch of the paper's grains, at rest, no platens.
fn patch(config: Config) -> Simulation {
    let (g, b) = hex_patch(6, 6);
    Simulation::new(config, &g, &b, &[], 1).unwrap()
}

/// A NaN put into one grain's angular velocity after step 100 (grain id 14,
/// inside the patch, bonded to six others) spreads to its neighbours one
/// step later through the bonds: the error names grain 14 alone at step 101,
/// not a neighbour nor the periodic check's step 256.
#[test]
fn a_nan_is_named_at_the_step_and_grain_where_it_appeared() {
    for field in ["angular_velocity", "velocity"] {
        let mut sim = patch(Config::default());
        sim.run(100).unwrap();
        let k = sim.grains.slot_of(14).unwrap();
        match field {
            "angular_velocity" => sim.grains.angular_velocity[k] = f64::NAN,
            _ => sim.grains.velocity[k] = Vector::new(0.0, f64::INFINITY),
        }
        match sim.run(1000) {
            Err(Error::NonFinite { step, grain_id, others, time, .. }) => {
                assert_eq!((step, grain_id, others), (101, 14, 0), "{field}");
                assert_eq!(time, sim.time + sim.dt, "{field}: the time of the step being made");
            }
            other => panic!("{field}: expected NonFinite, got {other:?}"),
        }
    }
}

/// Gravity 1e20 m/s²: the first half kick gives v = g dt/2 ≈ 6.4e13 m/s and
/// a step of ~8e7 m, far more than the 4 mm radius. Every grain steps the
/// same: the error names the smallest id, at step 1, with the step length.
#[test]
fn gravity_of_1e20_stops_at_step_1_naming_a_grain_and_its_step() {
    let mut sim = patch(Config { gravity: [0.0, -1e20], ..Config::default() });
    let err = sim.run(1000).unwrap_err();
    match &err {
        Error::Diverged { step, subject, quantity, .. } => {
            assert_eq!((*step, subject.as_str(), *quantity), (1, "grain id 1", "step"))
        }
        other => panic!("expected Diverged, got {other:?}"),
    }
    let m = err.to_string();
    assert!(m.contains("step 1 ") && m.contains("grain id 1") && m.contains("radius, 4e-3 m"), "{m}");
}

/// A platen at 1e4 m/s moves 1e4 × dt ≈ 1.3e-2 m a step (dt ≈ 1.28e-6 s for
/// the paper's grains), three radii: refused at the first step, naming the
/// platen. 1e6 m/s (1.3 m a step) likewise. 1e3 m/s (1.3 mm, a third of a
/// radius) is not a step too far.
#[test]
fn a_platen_moving_a_radius_in_a_step_stops_the_run() {
    let (g, b) = hex_patch(6, 6);
    for speed in [1e4, 1e6] {
        let mut sim = Simulation::new(Config::default(), &g, &b, &platens_around(&g, speed), 1).unwrap();
        match sim.run(100) {
            Err(Error::Diverged { step, subject, quantity, value, .. }) => {
                assert_eq!((step, subject.as_str(), quantity), (1, "platen 1", "step"));
                let moved: f64 = value.split(' ').next().unwrap().parse().unwrap();
                assert!((moved - speed * sim.dt).abs() <= 1e-12 * moved, "{value}");
            }
            other => panic!("{speed} m/s: expected Diverged, got {other:?}"),
        }
    }
    let mut sim = Simulation::new(Config::default(), &g, &b, &platens_around(&g, 1e3), 1).unwrap();
    sim.run(1).unwrap();
}

/// A material at the density bound, 1e12 kg/m³: dt = 0.1 × 2·sqrt(m/k) ≈
/// 0.025 s, and a platen at 0.5 m/s moves 1.2 cm a step (a density of 1e300
/// gave 1e142 s, a platen 1e140 m away, and a cell grid of 5e16 bytes): the
/// run stops with an error at step 1, it does not abort.
#[test]
fn a_dense_material_whose_step_moves_the_platen_too_far_stops_with_an_error() {
    let (g, b) = hex_patch(6, 6);
    let mut config = Config::default();
    config.materials[0].density = 1e12;
    let mut sim = Simulation::new(config, &g, &b, &platens_around(&g, 0.5), 1).unwrap();
    assert!(sim.dt > 0.01, "dt = {}", sim.dt);
    assert!(matches!(sim.run(10), Err(Error::Diverged { step: 1, .. })));
}

/// Energy from nowhere: after 200 steps at rest, every free grain is given
/// 1 m/s by hand (a step of 1.3e-6 m, no work booked). The balance error is
/// then the whole kinetic energy, 36 × m/2 ≈ 0.15 J, the energy in play as
/// large (ratio ≈ 1 > 0.5): the check at step 256 stops the run. With the
/// check off (0) it runs on; a healthy run never trips it.
#[test]
fn energy_from_nowhere_trips_the_energy_check_at_the_next_check() {
    let run = |bound: f64| {
        let mut sim = patch(Config { max_energy_error: bound, ..Config::default() });
        sim.run(200).unwrap();
        for v in sim.grains.velocity.iter_mut() {
            *v = Vector::new(1.0, 0.0);
        }
        sim.run(400)
    };
    match run(0.5) {
        Err(Error::Diverged { step, subject, quantity, .. }) => {
            assert_eq!((step, subject.as_str(), quantity), (256, "energy balance", "error"))
        }
        other => panic!("expected Diverged, got {other:?}"),
    }
    run(0.0).unwrap();
    // A healthy run: the patch vibrating freely (grains shaken at 0.1 m/s,
    // bonds intact, dt = 0.1 of critical) keeps its balance to velocity
    // Verlet's oscillation of the energy, O((ω dt)²) with ω dt up to 0.2:
    // a few percent (measured 1.7e-2), ten times within the default bound.
    let (mut g, b) = hex_patch(6, 6);
    shake(&mut g, 7, 0.1);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    sim.run(2048).unwrap();
    let e = sim.energy();
    assert!(e.balance_error.abs() < 0.05 * (e.kinetic + e.elastic_bonds), "{e:?}");
}

/// A lone grain thrown at 5 000 m/s (4 mm radius, dt ≈ 1.28e-6 s: a step of
/// 6.4 mm) beside a slow one: the error names the fast grain, by its own
/// radius, and only when its step passes it.
#[test]
fn a_grain_stepping_past_its_radius_is_named() {
    let mut a = GrainSpec::new(5, Vector::new(0.0, 0.0), R);
    a.velocity = Vector::new(0.0, 0.5);
    let mut b = GrainSpec::new(9, Vector::new(0.1, 0.0), R);
    b.velocity = Vector::new(5000.0, 0.0);
    let mut sim = Simulation::new(Config::default(), &[a.clone(), b], &[], &[], 1).unwrap();
    match sim.run(3) {
        Err(Error::Diverged { step: 1, subject, .. }) => assert_eq!(subject, "grain id 9"),
        other => panic!("expected Diverged, got {other:?}"),
    }
    // 2 000 m/s: 2.6 mm a step, less than its radius: runs.
    let mut b = GrainSpec::new(9, Vector::new(0.1, 0.0), R);
    b.velocity = Vector::new(2000.0, 0.0);
    Simulation::new(Config::default(), &[a, b], &[], &[], 1).unwrap().run(3).unwrap();
}

/// The same kick given through `set_grain_velocity` is work done from
/// outside: ΔK = 36 × m/2 × (1 m/s)² is booked as external work, the balance
/// holds (to Verlet's oscillation, a few percent of the energy in play) and
/// the energy check does not trip over 1 000 steps.
#[test]
fn a_kick_through_set_grain_velocity_is_booked_as_external_work() {
    let mut sim = patch(Config::default());
    sim.run(200).unwrap();
    for id in 1..=36 {
        sim.set_grain_velocity(id, Vector::new(1.0, 0.0), 0.0).unwrap();
    }
    let e = sim.energy();
    let kick = 36.0 * 0.5 * paper_mass();
    assert!((e.external_work - kick).abs() <= 1e-12 * kick, "{e:?}");
    sim.run(1000).unwrap();
    let e = sim.energy();
    assert!(e.balance_error.abs() < 0.05 * kick, "{e:?}");
    assert!(
        sim.set_grain_velocity(99, Vector::ZERO, 0.0).is_err()
            && sim.set_grain_velocity(3, Vector::new(f64::NAN, 0.0), 0.0).is_err()
    );
}
