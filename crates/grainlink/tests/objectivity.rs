//! A rigid motion of a bonded cluster gives no bond displacement (MODEL.md
//! §2). That a rigid motion of a loaded pair changes no load, and that
//! swapping i and j changes nothing physical, is checked for every law in
//! law_contracts.rs.

mod common;
use common::*;
use grainlink::{Config, Simulation, Vector};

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
    let pivot = Vector::new(0.011, -0.003);
    let shift = Vector::new(0.5, -0.25);
    for turn in [std::f64::consts::FRAC_PI_2, 2.5, -std::f64::consts::PI] {
        for (k, spec) in g.iter().enumerate() {
            let p = spec.position;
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
    for (k, spec) in g.iter().enumerate() {
        sim.grains.position[k] = spec.position.rotated(std::f64::consts::FRAC_PI_2);
    }
    assert!(largest_bond_displacements(&sim).1 > 1e-3);
}
