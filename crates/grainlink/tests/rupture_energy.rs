//! The energy ledger across a rupture (issue #16): a broken bond carries no
//! load from the step it breaks, so the balance does not jump when it does.

mod common;
use common::*;
use grainlink::{Config, GrainSpec, Simulation, Vector};

/// A doublet along x, grain 2 driven away along x at `v` (m/s), grain 1
/// free, thrown the other way at `v`: the bond is pulled in traction until
/// it breaks (Eq. 5, 1500 N; the peak load of the free grain on its spring,
/// 2v sqrt(Ψ_n m), passes 1500 N from v = 2.6 m/s).
/// Returns the balance error (J) just before the rupture step, after it,
/// and `after` steps later, with the event.
fn traction_break(v: f64, after: u64) -> (f64, f64, f64, grainlink::BondBroken, Simulation) {
    let mut a = GrainSpec::new(1, Vector::new(0.0, 0.0), R);
    a.velocity = Vector::new(-v, 0.0);
    let mut b = GrainSpec::new(2, Vector::new(2.0 * R, 0.0), R);
    b.fixed_translation = true;
    b.velocity = Vector::new(v, 0.0);
    let bond = grainlink::BondSpec { id: 1, grain_i: 1, grain_j: 2 };
    let mut sim = Simulation::new(Config::default(), &[a, b], &[bond], &[], 1).unwrap();
    let mut before = sim.energy().balance_error;
    while sim.events.is_empty() {
        assert!(sim.step < 100_000, "the bond breaks");
        before = sim.energy().balance_error;
        sim.run(1).unwrap();
    }
    let at = sim.energy().balance_error;
    sim.run(after).unwrap();
    let later = sim.energy().balance_error;
    let e = sim.events[0];
    (before, at, later, e, sim)
}

/// Expected: the ledger books the bond's energy at the break as lost and
/// nothing else changes, so the balance error stays where it was: across
/// the rupture step and the 100 steps after (the free grain then flies at
/// constant speed), it moves by less than 1e-3 of the energy the bond held
/// (the tolerance). The error velocity Verlet leaves is of order
/// (ω dt)²/4 of the energy, ω² = Ψ_n/m for the free grain on a driven one:
/// 5e-4 at the default dt; the load left on for the next half kick moved it
/// by 2.8% at 3 m/s (8% in the case). Also the free grain's velocity after the break is what the
/// last step's loads gave it, not a further dt F/(2m) (0.12 m/s at 1.5 kN).
#[test]
fn the_balance_does_not_jump_when_a_bond_breaks_in_traction() {
    for v in [3.0, 5.0] {
        let (before, at, later, e, sim) = traction_break(v, 100);
        assert!(e.normal_force > 1500.0 && e.energy > 0.1, "{e:?}");
        let (jump, drift) = ((at - before).abs(), (later - before).abs());
        eprintln!("v = {v} m/s: balance change {:.2e} over the rupture step, {:.2e} 100 steps on, of the {:.4} J the bond held", jump / e.energy, drift / e.energy, e.energy);
        assert!(
            jump < 1e-3 * e.energy && drift < 1e-3 * e.energy,
            "v = {v}: balance {before:e} → {at:e} → {later:e} J, bond held {} J",
            e.energy
        );
        // The free grain moves freely after the break: no force on it.
        assert_eq!(sim.grains.force[0], Vector::ZERO);
        let kick = sim.dt * e.normal_force / (2.0 * paper_mass());
        assert!(kick > 0.01, "the kick the test would see: {kick} m/s");
    }
}

/// The same, with the state looked at once before and once after (one run
/// across the rupture): the ledger's rupture term is the bond's energy.
#[test]
fn the_rupture_term_of_the_ledger_is_the_energy_the_bond_held() {
    let (_, _, _, e, sim) = traction_break(3.0, 10);
    let r = sim.energy();
    assert!(
        (r.rupture - e.energy).abs() < 1e-12 * e.energy && (r.held_by_broken_bonds - e.energy).abs() < 1e-12 * e.energy,
        "{r:#?}"
    );
}
