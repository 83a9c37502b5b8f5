//! A rigid motion of a bonded cluster gives no bond load, and swapping i and
//! j in a bond changes nothing physical (MODEL.md §2).

mod common;
use common::*;
use grainlink::{BondSpec, Config, GrainSpec, Simulation, Vec2};

/// The largest |d_n| (m), |d_t| (m) and |γ| (rad) over the bonds: their
/// displacements from the reference state (Eq. 1), from which the law gives
/// the loads; all zero when no bond is loaded.
fn largest_bond_displacements(sim: &Simulation) -> (f64, f64, f64) {
    let mut m = (0.0f64, 0.0f64, 0.0f64);
    for b in 0..sim.bonds.len() {
        let k = sim.bonds.kinematics_of(b, &sim.grains);
        m.0 = m.0.max(k.normal_displacement.abs());
        m.1 = m.1.max(k.tangential_displacement.abs());
        m.2 = m.2.max(k.rotation.abs());
    }
    m
}

#[test]
fn rigid_translation_and_quarter_turn_keep_zero_bond_loads() {
    let (g, b) = hex_patch(3, 4);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    let pivot = Vec2::new(0.011, -0.003);
    let shift = Vec2::new(0.5, -0.25);
    for turn in [std::f64::consts::FRAC_PI_2, 2.5, -std::f64::consts::PI] {
        for k in 0..sim.grains.len() {
            let p = g[k].position;
            sim.grains.position[k] = pivot + (p - pivot).rotated(turn) + shift;
            sim.grains.set_angle(k, turn);
        }
        let (dn, dt, gamma) = largest_bond_displacements(&sim);
        // Round-off on coordinates of order 1 m: ~1e-16 m relative to 8 mm discs.
        assert!(dn < 1e-14 && dt < 1e-14 && gamma < 1e-14, "turn {turn}: d_n {dn}, d_t {dt}, γ {gamma}");
    }
}

#[test]
fn a_turn_without_the_grains_turning_is_not_rigid() {
    // The counter-test: moving the centres of a quarter turn while leaving
    // θ = 0 is no rigid motion, and the bonds must see it (d_t ≠ 0).
    let (g, b) = hex_patch(2, 3);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    for k in 0..sim.grains.len() {
        sim.grains.position[k] = g[k].position.rotated(std::f64::consts::FRAC_PI_2);
    }
    assert!(largest_bond_displacements(&sim).1 > 1e-3);
}

#[test]
fn swapping_i_and_j_changes_nothing_physical() {
    // The same pair, bonded as (1, 2) with grains stored 1, 2, and as (2, 1)
    // with grains stored 2, 1: after the same loading the forces on each grain
    // id, and the rupture, agree.
    let run = |reverse: bool| {
        let mut a = GrainSpec::new(1, Vec2::new(0.0, 0.0), R);
        let mut c = GrainSpec::new(2, Vec2::new(2.0 * R * 0.6, 2.0 * R * 0.8), R);
        a.fixed_translation = true;
        c.velocity = Vec2::new(0.02, -0.01);
        c.angular_velocity = 3.0;
        let (grains, bond) = if reverse {
            (vec![c.clone(), a.clone()], BondSpec { id: 7, grain_i: 2, grain_j: 1 })
        } else {
            (vec![a.clone(), c.clone()], BondSpec { id: 7, grain_i: 1, grain_j: 2 })
        };
        let mut sim = Simulation::new(Config::default(), &grains, &[bond], &[], 1).unwrap();
        sim.run(3000).unwrap();
        let s1 = sim.grains.slot_of(1).unwrap();
        let s2 = sim.grains.slot_of(2).unwrap();
        (sim.grains.force[s1], sim.grains.force[s2], sim.grains.torque[s1], sim.grains.torque[s2], sim.grains.position[s2], sim.events.len())
    };
    let (a, b) = (run(false), run(true));
    let close = |x: Vec2, y: Vec2| (x - y).norm() <= 1e-9 * x.norm().max(1e-9);
    assert!(close(a.0, b.0) && close(a.1, b.1) && close(a.4, b.4), "{a:?} vs {b:?}");
    assert!((a.2 - b.2).abs() <= 1e-9 * a.2.abs().max(1e-12) && (a.3 - b.3).abs() <= 1e-9 * a.3.abs().max(1e-12));
    assert_eq!(a.5, b.5);
}
