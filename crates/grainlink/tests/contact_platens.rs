//! Contacts and platens (MODEL.md §5): unilateral penalty, Coulomb friction
//! in both forms, platen reactions.

mod common;
use common::*;
use grainlink::{Config, ContactLawKind, CundallStrack, GrainSpec, PlatenSpec, Simulation, Vector};

const G: f64 = 9.81;

fn floor() -> PlatenSpec {
    PlatenSpec {
        point: Vector::ZERO,
        normal: Vector::new(0.0, 1.0),
        velocity: Vector::ZERO,
        material: 0,
        control: Default::default(),
    }
}

/// A grain resting on the floor at its static overlap m g / k_n.
fn resting_grain(v: Vector, hold_rotation: bool) -> GrainSpec {
    let delta = paper_mass() * G / 200e6;
    let mut g = GrainSpec::new(1, Vector::new(0.0, R - delta), R);
    g.velocity = v;
    g.fixed_rotation = hold_rotation;
    g
}

#[test]
fn a_grain_sliding_on_a_platen_decelerates_at_mu_g() {
    // Expected: a = μ g while sliding (Coulomb), for both friction forms.
    for law in [ContactLawKind::default(), ContactLawKind::CundallStrack(CundallStrack::default())] {
        for hold in [true, false] {
            let config = Config { gravity: [0.0, -G], contact_law: law, ..Config::default() };
            let mut sim =
                Simulation::new(config, &[resting_grain(Vector::new(0.2, 0.0), hold)], &[], &[floor()], 1).unwrap();
            let (v0, t0) = (sim.grains.velocity[0].x, sim.time);
            // A free disc also spins up; its slip v − ωR falls at 3μg and ends
            // near 23 ms: measure over 10 ms.
            sim.run(8_000).unwrap();
            let (v1, t1) = (sim.grains.velocity[0].x, sim.time);
            let slip = v1 - sim.grains.angular_velocity[0] * -R;
            assert!(slip > 0.02, "still sliding: slip {slip} m/s");
            let a = (v0 - v1) / (t1 - t0);
            assert!(
                (a - 0.3 * G).abs() < 0.02 * 0.3 * G,
                "{law:?}, rotation held {hold}: a = {a} m/s², μg = {}",
                0.3 * G
            );
        }
    }
}

#[test]
fn elastic_frictional_grain_rests_below_the_friction_angle_and_slides_above() {
    // Rotation held (a disc free to turn would roll down any slope). Incline
    // by tilting gravity by β: rest when tan β < μ = 0.3 (β < 16.7°); above,
    // slide at a = g (sin β − μ cos β).
    let run = |beta_deg: f64| {
        let b = beta_deg.to_radians();
        let config = Config {
            gravity: [G * b.sin(), -G * b.cos()],
            contact_law: ContactLawKind::CundallStrack(CundallStrack::default()),
            local_damping: 0.0,
            ..Config::default()
        };
        let mut g = resting_grain(Vector::ZERO, true);
        g.position.y = R - paper_mass() * G * b.cos() / 200e6;
        let mut sim = Simulation::new(config, &[g], &[], &[floor()], 1).unwrap();
        sim.run(5_000).unwrap();
        let x1 = sim.grains.position[0].x;
        let t1 = sim.time;
        sim.run(20_000).unwrap();
        (x1, sim.grains.position[0].x, sim.time - t1, sim.grains.velocity[0].x)
    };
    for beta in [5.0, 15.0] {
        let (x1, x2, _, _) = run(beta);
        // At rest: the tangential spring holds it within m g sin β / k_t (~ 10 nm).
        assert!((x2 - x1).abs() < 1e-7, "β = {beta}°: moved {} m", x2 - x1);
    }
    for beta in [18.0f64, 30.0] {
        let b = beta.to_radians();
        let expected = G * (b.sin() - 0.3 * b.cos());
        let (x1, x2, _, v) = run(beta);
        assert!(x2 - x1 > 1e-6, "β = {beta}°: slides");
        // Started from rest 25 000 steps ago: a = v / t.
        let t = 25_000.0
            * Simulation::new(Config::default(), &[resting_grain(Vector::ZERO, true)], &[], &[floor()], 1).unwrap().dt;
        let a = v / t;
        assert!((a - expected).abs() < 0.02 * expected, "β = {beta}°: a = {a}, expected {expected}");
    }
}

#[test]
fn contact_gives_no_force_when_apart_and_never_tension() {
    // Two loose grains approach, collide and part: the normal force is ≥ 0
    // at every step and 0 whenever they are apart.
    let mut a = GrainSpec::new(1, Vector::new(0.0, 0.0), R);
    let mut b = GrainSpec::new(2, Vector::new(2.0 * R + 1e-5, 0.0), R);
    a.velocity = Vector::new(0.5, 0.0);
    b.velocity = Vector::new(-0.5, 0.0);
    let mut sim = Simulation::new(Config::default(), &[a, b], &[], &[], 1).unwrap();
    let mut touched = false;
    for _ in 0..2_000 {
        sim.run(1).unwrap();
        let gap = (sim.grains.position[1] - sim.grains.position[0]).norm() - 2.0 * R;
        let f = sim.grains.force[0].x; // on grain 1, along +x: repulsion is negative
        if gap > 0.0 {
            assert_eq!(f, 0.0);
        } else {
            touched = true;
            assert!(f <= 0.0, "tension {f} N at gap {gap} m");
            assert!((f + 200e6 * (-gap)).abs() < 1e-6 * f.abs());
        }
    }
    assert!(touched);
    assert!(sim.grains.velocity[0].x < 0.0, "they bounced apart");
}

#[test]
fn platen_reaction_is_the_sum_of_its_contact_forces_and_platens_balance() {
    // A bonded patch squeezed between two platens, then held still with
    // damping until static: (1) the reaction read on each platen equals the
    // sum of k_n δ over the grains touching it, computed here from the
    // positions; (2) the two reactions balance.
    let (g, b) = hex_patch(3, 3);
    let plat = platens_around(&g, 0.01);
    let config = Config { local_damping: 0.7, ..Config::default() };
    let mut sim = Simulation::new(config, &g, &b, &plat, 1).unwrap();
    sim.run(2_000).unwrap(); // 25 µm of travel
    sim.set_platen_velocity(1, Vector::ZERO).unwrap();
    sim.run(100_000).unwrap();
    for (w, p) in sim.platens.iter().enumerate() {
        let mut sum = Vector::ZERO;
        for k in 0..sim.grains.len() {
            let delta = sim.grains.radius[k] - (sim.grains.position[k] - p.point).dot(p.normal);
            if delta > 0.0 {
                sum -= p.normal * (200e6 * delta);
            }
        }
        // Friction adds a tangential part: compare normal components exactly, and bound the rest by μ.
        assert!((p.force.dot(p.normal) - sum.dot(p.normal)).abs() < 1e-9 * sum.norm(), "platen {w}");
        assert!(p.force.dot(p.normal.perp()).abs() <= 0.3 * sum.norm() + 1e-9);
    }
    let (top, bottom) = (sim.platens[1].force, sim.platens[0].force);
    assert!(sim.platens[1].normal_force() > 100.0, "the sample is loaded: {} N", sim.platens[1].normal_force());
    assert!((top + bottom).norm() < 1e-6 * top.norm(), "top {top:?} + bottom {bottom:?}");
}

/// A disc resting on the floor, its rotation held (a free disc would roll),
/// pushed sideways by a force F = s·m·g through a tilted gravity, with the
/// paper's force–velocity Coulomb law (μ = 0.3, v_reg = 1e-4 m/s).
fn pushed_disc(s: f64) -> Simulation {
    let config = Config { gravity: [s * G, -G], ..Config::default() };
    Simulation::new(config, &[resting_grain(Vector::ZERO, true)], &[], &[floor()], 1).unwrap()
}

#[test]
fn a_disc_pushed_below_mu_fn_creeps_no_faster_than_the_regularised_law_allows() {
    // Expected (MODEL.md §5, regularised): below μ f_n the friction balances
    // F at the sliding velocity v = v_reg·F/(μ f_n) = 1e-4 · 0.2/0.3 m/s, and
    // not faster: in effect the disc sticks (the viscous form of earlier
    // versions let it creep at F/c_t = 8e-5 m/s whatever μ).
    let mut sim = pushed_disc(0.2);
    sim.run(2_000).unwrap();
    let (x0, t0) = (sim.grains.position[0].x, sim.time);
    sim.run(20_000).unwrap();
    let v = (sim.grains.position[0].x - x0) / (sim.time - t0);
    let bound = 1e-4 * 0.2 / 0.3;
    assert!(v > 0.0 && v <= bound * (1.0 + 1e-6), "creeps at {v} m/s, bound {bound}");
    assert!(v > 0.99 * bound, "the creep is the law's own, v_reg·F/(μ f_n): {v} m/s against {bound}");
}

#[test]
fn a_disc_pushed_above_mu_fn_accelerates_at_f_minus_mu_fn_over_m() {
    // Expected: a = (F − μ f_n)/m = (0.5 − 0.3) g once sliding (Coulomb).
    let mut sim = pushed_disc(0.5);
    sim.run(2_000).unwrap();
    let (v0, t0) = (sim.grains.velocity[0].x, sim.time);
    sim.run(20_000).unwrap();
    let a = (sim.grains.velocity[0].x - v0) / (sim.time - t0);
    assert!((a - 0.2 * G).abs() < 1e-3 * 0.2 * G, "a = {a} m/s², expected {}", 0.2 * G);
}

#[test]
fn friction_dissipates_what_the_friction_force_works() {
    // A disc sliding on the floor at 0.2 m/s (rotation held) until it stops:
    // only friction acts along x, so the work of the friction forces is the
    // loss of horizontal kinetic energy ½ m v0² (work–energy theorem); the
    // ledger's friction must be that, within the O(dt) of the scheme.
    for law in [ContactLawKind::default(), ContactLawKind::CundallStrack(CundallStrack::default())] {
        let config = Config { gravity: [0.0, -G], contact_law: law, ..Config::default() };
        let mut sim =
            Simulation::new(config, &[resting_grain(Vector::new(0.2, 0.0), true)], &[], &[floor()], 1).unwrap();
        let m = paper_mass();
        let kx = |s: &Simulation| 0.5 * m * s.grains.velocity[0].x.powi(2);
        let k0 = kx(&sim);
        sim.run(60_000).unwrap(); // 77 ms: it stops after 0.2 / (0.3 g) = 68 ms
        assert!(sim.grains.velocity[0].x.abs() < 1e-3, "{law:?}: stopped ({} m/s)", sim.grains.velocity[0].x);
        let work = k0 - kx(&sim);
        let booked = sim.energy().friction;
        assert!((booked - work).abs() < 2e-3 * work, "{law:?}: friction booked {booked} J, work {work} J");
    }
}

/// A disc squeezed between a floor and a ceiling by N = k_n δ on each, its
/// rotation free, pushed along the platens by a body force F (gravity along
/// x only, so both contacts carry the same N).
fn squeezed_disc(force: f64, delta: f64) -> Simulation {
    let a = force / paper_mass();
    let config = Config { gravity: [a, 0.0], ..Config::default() };
    let g = GrainSpec::new(1, Vector::new(0.0, R - delta), R);
    let ceiling = PlatenSpec { point: Vector::new(0.0, 2.0 * (R - delta)), normal: Vector::new(0.0, -1.0), ..floor() };
    Simulation::new(config, &[g], &[], &[floor(), ceiling], 1).unwrap()
}

#[test]
fn a_disc_squeezed_between_two_platens_sticks_below_the_sum_of_mu_fn() {
    // Two frictional contacts on one body, solved together (MODEL.md §5,
    // regularised): at rest the two frictions are equal (the balance of
    // moments) and sum to F, so each contact creeps at v_reg·(F/2)/(μN):
    // 1e-4 · 30/60 = 5e-5 m/s for N = 200 N, F = 60 N < 2μN = 120 N.
    let (n, f) = (200e6 * 1e-6, 60.0);
    let mut sim = squeezed_disc(f, 1e-6);
    sim.run(4_000).unwrap();
    let (x0, t0) = (sim.grains.position[0].x, sim.time);
    sim.run(20_000).unwrap();
    let v = (sim.grains.position[0].x - x0) / (sim.time - t0);
    let creep = 1e-4 * (f / 2.0) / (0.3 * n);
    assert!((v - creep).abs() < 0.02 * creep, "creeps at {v} m/s, the law's {creep}");
    assert!(
        sim.grains.angular_velocity[0].abs() * R < 0.02 * creep,
        "no rolling: ω = {}",
        sim.grains.angular_velocity[0]
    );
    // Above 2μN (F = 180 N): it slides, at (F − 2μN)/m.
    let mut sim = squeezed_disc(180.0, 1e-6);
    sim.run(2_000).unwrap();
    let (v0, t0) = (sim.grains.velocity[0].x, sim.time);
    sim.run(10_000).unwrap();
    let a = (sim.grains.velocity[0].x - v0) / (sim.time - t0);
    let expected = (180.0 - 2.0 * 0.3 * n) / paper_mass();
    assert!((a - expected).abs() < 1e-3 * expected, "a = {a} m/s², expected {expected}");
}
