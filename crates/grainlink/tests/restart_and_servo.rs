//! A run saved and restored goes on bitwise as if it had not stopped; a
//! force-controlled platen holds its target.

mod common;
use common::*;
use grainlink::{Config, ContactLawKind, CundallStrack, PlatenControl, Simulation, Vector};

fn bits(sim: &Simulation) -> Vec<u64> {
    let g = &sim.grains;
    g.position
        .iter()
        .zip(&g.velocity)
        .flat_map(|(p, v)| [p.x.to_bits(), p.y.to_bits(), v.x.to_bits(), v.y.to_bits()])
        .chain(g.angle.iter().map(|a| a.to_bits()))
        .chain(g.angular_velocity.iter().map(|a| a.to_bits()))
        .chain(sim.platens.iter().map(|p| p.force.y.to_bits()))
        .collect()
}

#[test]
fn a_restored_run_is_bitwise_the_uninterrupted_one() {
    // Through rupture, frictional contacts with history (Cundall–Strack springs) and damping.
    let (g, b) = hex_patch(5, 5);
    let config = Config {
        contact_law: ContactLawKind::CundallStrack(CundallStrack::default()),
        local_damping: 0.3,
        ..Config::default()
    };
    let make = || Simulation::new(config.clone(), &g, &b, &platens_around(&g, 0.1), 1).unwrap();
    let mut straight = make();
    straight.run(30_000).unwrap();
    let mut first = make();
    first.run(12_345).unwrap();
    let saved = first.save_state();
    drop(first);
    let mut second = Simulation::from_state(&saved, 1).unwrap();
    second.run(30_000 - 12_345).unwrap();
    assert!(!straight.events.is_empty() && straight.energy().friction > 0.0, "rupture and friction happened");
    assert_eq!(bits(&straight), bits(&second));
    assert_eq!(straight.events, second.events);
    assert_eq!(straight.energy(), second.energy());
}

#[test]
fn a_force_controlled_platen_holds_its_target() {
    let (g, b) = hex_patch(3, 3);
    let mut plat = platens_around(&g, 0.0);
    plat[1].control = PlatenControl::Force { target: 2000.0, gain: 1e-5, max_speed: 0.05 };
    let config = Config { local_damping: 0.7, ..Config::default() };
    let mut sim = Simulation::new(config, &g, &b, &plat, 1).unwrap();
    // The platens' friction (μ 0.3) holds the patch's spreading, then lets it
    // go at the regularised law's creep v_reg·f_t/(μ f_n): the tangential
    // loads relax with a time constant of about 0.16 s here (measured), so
    // the platen comes to rest within 1e-6 m/s after about 0.6 s.
    sim.run(700_000).unwrap();
    let f = sim.platens[1].normal_force();
    assert!((f - 2000.0).abs() < 1.0, "force {f} N");
    assert!(sim.platens[1].velocity.norm() < 1e-6);
    // Static equilibrium: the lower platen carries the same force.
    assert!((sim.platens[0].normal_force() - f).abs() < 1e-3 * f);
    let _ = Vector::ZERO;
}

#[test]
fn a_corrupt_restart_file_is_refused() {
    let e = Simulation::from_state("{\"format\": \"x\"}", 1).err().unwrap().to_string();
    assert!(e.contains("restart file"), "{e}");
}
