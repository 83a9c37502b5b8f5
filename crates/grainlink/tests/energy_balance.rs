//! The energy balance: kinetic + elastic + dissipated (friction, damping,
//! rupture) = initial + work of the platens, through loading, rupture and
//! frictional contact.

mod common;
use common::*;
use grainlink::{Config, ContactLawKind, CundallStrack, Simulation};

fn compress(config: Config) -> Simulation {
    let (g, b) = hex_patch(4, 4);
    let plat = platens_around(&g, 0.05);
    let mut sim = Simulation::new(config, &g, &b, &plat, 1).unwrap();
    sim.run(40_000).unwrap();
    sim
}

#[test]
fn the_energy_balance_closes_through_rupture_and_friction() {
    for law in [ContactLawKind::default(), ContactLawKind::CundallStrack(CundallStrack::default())] {
        for damping in [0.0, 0.3] {
            let sim = compress(Config { contact_law: law, local_damping: damping, ..Config::default() });
            let e = sim.energy();
            assert!(!sim.events.is_empty(), "bonds broke");
            assert!(e.external_work > 0.1, "work done: {e:?}");
            if damping > 0.0 {
                assert!(e.damping > 0.0);
            }
            // Tolerance: the work and the dissipations are integrated with
            // O(dt²) rules; 0.5% of the work put in.
            assert!(e.balance_error.abs() < 5e-3 * e.external_work, "{law:?} damping {damping}: {e:#?}");
        }
    }
}

#[test]
fn the_energy_balance_closes_with_softening_bonds() {
    use grainlink::{BondLawKind, LinearSoftening};
    let sim = compress(Config {
        bond_law: BondLawKind::LinearSoftening(LinearSoftening { fracture_energy: 0.2, ..Default::default() }),
        local_damping: 0.3,
        ..Config::default()
    });
    let e = sim.energy();
    assert!(e.bond_damage > 0.0 && !sim.events.is_empty(), "{e:#?}");
    assert!(e.balance_error.abs() < 5e-3 * e.external_work, "{e:#?}");
}
