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

/// What broke: with Cundall–Strack and local damping 0.3, post-rupture
/// fragments spin (ω_i − ω_j ≈ 1.3e3 rad/s) while bonds still carry ~4 kN
/// of compression; the paper's loads act at the contact point X, off the
/// line of centres, and do work that ½Ψ_n d_n² + ½Ψ_t d_t² + ½Ψ_γ γ² does
/// not hold (~5e-2 J here, 1e-3 J a step at its peak), which the balance
/// showed as an error of 0.64% that did not shrink with dt. Booked as
/// `bond_work`, the error is the scheme's: it shrinks with dt.
#[test]
fn the_bonds_nonpotential_work_is_booked_and_the_error_shrinks_with_dt() {
    let run = |dt_fraction: f64| {
        let (g, b) = hex_patch(4, 4);
        let plat = platens_around(&g, 0.05);
        let config = Config {
            contact_law: ContactLawKind::CundallStrack(CundallStrack::default()),
            local_damping: 0.3,
            dt_fraction,
            ..Config::default()
        };
        let mut sim = Simulation::new(config, &g, &b, &plat, 1).unwrap();
        sim.run((40_000.0 * 0.35 / dt_fraction) as u64).unwrap();
        let e = sim.energy();
        assert!(!sim.events.is_empty() && e.external_work > 0.1, "{e:#?}");
        e
    };
    let (coarse, fine) = (run(0.35), run(0.175));
    assert!(coarse.bond_work.abs() > 1e-2, "the bonds' non-potential work is booked: {coarse:#?}");
    let rel = |e: &grainlink::energy::EnergyReport| e.balance_error.abs() / e.external_work;
    assert!(rel(&coarse) < 2e-3, "{coarse:#?}");
    assert!(rel(&fine) < 0.6 * rel(&coarse), "the error shrinks with dt: {} then {}", rel(&coarse), rel(&fine));
}
