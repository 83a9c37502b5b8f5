//! One bond loaded in traction, compression, shear, torque and combined
//! loading. Expected values: Eq. (4) slopes and Eq. (5) thresholds
//! (MODEL.md §3–4).

mod common;
use common::*;
use grainlink::rupture::RuptureCriterion;
use grainlink::{Config, Paraboloid, Vector};

const HELD: (bool, bool) = (true, true);

/// Runs one step at a time until the bond breaks (or `max_steps`). `drive`
/// sets the driven grain's velocities before each step; `check` is given the
/// bond's kinematics and loads after each step the bond survives (the tests
/// check there that the loads equal the stiffness times the displacement).
/// Returns the first `BondBroken` event, or `None` if the bond held for
/// `max_steps` steps.
fn load_until_rupture(
    sim: &mut grainlink::Simulation,
    max_steps: u64,
    mut drive: impl FnMut(&mut grainlink::Simulation),
    mut check: impl FnMut(&grainlink::bond::BondKinematics, &grainlink::bond::BondLoads),
) -> Option<grainlink::BondBroken> {
    for _ in 0..max_steps {
        drive(sim);
        sim.run(1).unwrap();
        if let Some(e) = sim.events.first() {
            return Some(*e);
        }
        check(&sim.bonds.kinematics_of(0, &sim.grains), &sim.bond_loads()[0]);
    }
    None
}

#[test]
fn traction_is_linear_and_breaks_at_1500_n() {
    let v = 0.01;
    let mut sim = doublet(Config::default(), HELD, HELD);
    let dt = sim.dt;
    sim.grains.velocity[1] = Vector::new(v, 0.0);
    let e = load_until_rupture(
        &mut sim,
        10_000_000,
        |_| {},
        |k, l| {
            assert!((l.normal_force - 10.8e6 * k.normal_displacement).abs() <= 1e-9 * l.normal_force.abs().max(1.0));
            assert!(l.tangential_force.abs() < 1e-6 && l.moment.abs() < 1e-9);
        },
    )
    .expect("the bond breaks in traction");
    let increment = 10.8e6 * v * dt;
    assert!(e.normal_force >= 1500.0 && e.normal_force <= 1500.0 + increment, "f_n at rupture = {}", e.normal_force);
    assert!(e.terms[0] >= 1.0 && e.zeta >= 0.0);
    // Energy held = ½ f²/Ψ at the threshold (Eq. 4).
    let u = 0.5 * e.normal_force * e.normal_force / 10.8e6;
    assert!((e.energy - u).abs() < 1e-9 * u);
}

#[test]
fn compression_is_stiffer_and_never_breaks() {
    let v = 0.01;
    let mut sim = doublet(Config::default(), HELD, HELD);
    sim.grains.velocity[1] = Vector::new(-v, 0.0);
    // Down to d_n = −1e-4 m: f_n = −20 kN, over ten times the traction threshold.
    let steps = (1e-4 / (v * sim.dt)) as u64;
    let e = load_until_rupture(
        &mut sim,
        steps,
        |_| {},
        |k, l| {
            assert!((l.normal_force - 200e6 * k.normal_displacement).abs() <= 1e-9 * l.normal_force.abs().max(1.0));
        },
    );
    assert!(e.is_none());
    assert!(sim.bond_loads()[0].normal_force < -19_000.0);
}

#[test]
fn pure_shear_is_linear_and_breaks_at_900_n() {
    // Grain 2 moves along the bond's current tangent, steered so d_n stays 0
    // (rotations held, as by the paper's jaws).
    let v = 0.01;
    let mut sim = doublet(Config::default(), HELD, HELD);
    let dt = sim.dt;
    let e = load_until_rupture(
        &mut sim,
        10_000_000,
        |s| {
            let k = s.bonds.kinematics_of(0, &s.grains);
            s.grains.velocity[1] = k.tangent * v - k.normal * (k.normal_displacement / dt);
        },
        |k, l| {
            assert!(k.normal_displacement.abs() < 1e-12);
            assert!(
                (l.tangential_force - 4.2e6 * k.tangential_displacement).abs()
                    <= 1e-9 * l.tangential_force.abs().max(1.0)
            );
        },
    )
    .expect("the bond breaks in shear");
    let increment = 4.2e6 * v * dt;
    assert!(
        e.tangential_force >= 900.0 - 1e-6 && e.tangential_force <= 900.0 + increment,
        "f_t = {}",
        e.tangential_force
    );
}

#[test]
fn pure_torque_is_linear_and_breaks_at_2_9_nm() {
    // Centres held; the grains turn in opposite senses, so the bond point
    // stays put and only γ grows (d_t = 0, d_n = 0).
    let w = 1.0;
    let mut sim = doublet(Config::default(), HELD, HELD);
    let dt = sim.dt;
    sim.grains.angular_velocity[0] = 0.5 * w;
    sim.grains.angular_velocity[1] = -0.5 * w;
    let e = load_until_rupture(
        &mut sim,
        10_000_000,
        |_| {},
        |k, l| {
            assert!(k.tangential_displacement.abs() < 1e-12 && k.normal_displacement.abs() < 1e-12);
            assert!((l.moment - 101.0 * k.rotation).abs() <= 1e-9 * l.moment.abs().max(1e-3));
        },
    )
    .expect("the bond breaks in torque");
    let increment = 101.0 * w * dt;
    assert!(e.moment >= 2.9 && e.moment <= 2.9 + increment, "M = {}", e.moment);
}

#[test]
fn combined_loading_breaks_where_zeta_crosses_zero() {
    // Traction with shear and torque together: the bond must hold while the
    // paraboloid's ζ < 0 and break on the first step where ζ ≥ 0.
    let criterion = Paraboloid::default();
    for (vn, vt, w) in [(0.004, 0.01, 0.0), (-0.002, 0.01, 2.0), (0.003, 0.0, 1.5), (0.001, 0.004, 1.0)] {
        let mut sim = doublet(Config::default(), HELD, HELD);
        let dt = sim.dt;
        sim.grains.angular_velocity[1] = -w;
        let mut last_zeta = f64::NAN;
        let e = load_until_rupture(
            &mut sim,
            10_000_000,
            |s| {
                let k = s.bonds.kinematics_of(0, &s.grains);
                s.grains.velocity[1] = k.normal * vn + k.tangent * vt;
            },
            |_, l| {
                last_zeta = criterion.zeta(&criterion.terms(l));
                assert!(last_zeta < 0.0);
            },
        )
        .expect("the bond breaks under combined loading");
        assert!(e.zeta >= 0.0 && last_zeta < 0.0);
        assert!(e.zeta - last_zeta < 0.01, "ζ jumped by {} in one step (dt = {dt})", e.zeta - last_zeta);
        if vn < 0.0 {
            // Compression strengthens: the shear load at rupture exceeds 900 N.
            assert!((e.tangential_force / 900.0).powi(2) + (e.moment / 2.9).powi(2) > 1.0);
        }
    }
}

#[test]
fn a_broken_bond_never_heals() {
    let mut sim = doublet(Config::default(), HELD, HELD);
    sim.grains.velocity[1] = Vector::new(0.05, 0.0);
    while sim.events.is_empty() {
        sim.run(100).unwrap();
    }
    // Push the grains back together past the reference: a contact, not a bond.
    sim.grains.velocity[1] = Vector::new(-0.05, 0.0);
    sim.run(20_000).unwrap();
    assert!(!sim.bonds.intact[0]);
    assert_eq!(sim.events.len(), 1);
    assert_eq!(sim.contacts.len(), 1, "the pair touches again as a contact");
    assert!(sim.contacts.loads[0].normal_force > 0.0);
}
