//! The Verlet lists only say which pairs to look at: the contacts of a
//! step are the candidates that touch, so the skin, and when the lists are
//! rebuilt, must not change a bit (`sim/neighbours.rs`). A thin skin makes
//! the lists go stale every few steps, a thick one seldom; the bound on
//! displacements (the sum of each step's largest step) passes the limit
//! long before most grains moved that far, and the centres are then
//! compared with those at the build.

mod common;
use common::*;
use grainlink::Simulation;

/// `common::shaken_patch` with this skin on two threads, after 400 steps.
fn shaken(skin_fraction: f64) -> Simulation {
    let mut sim = shaken_patch(skin_fraction, 2);
    sim.run(400).unwrap();
    sim
}

fn bits(sim: &Simulation) -> (Vec<u64>, String, String, usize) {
    let g = &sim.grains;
    let state = (0..g.len())
        .flat_map(|k| {
            [g.position[k].x, g.position[k].y, g.velocity[k].x, g.velocity[k].y, g.angle[k], g.angular_velocity[k]]
        })
        .map(f64::to_bits)
        .collect();
    (state, format!("{:?}", sim.events), format!("{:?}", sim.energy()), sim.contacts.len())
}

#[test]
fn the_skin_and_the_rebuilds_change_no_bit() {
    let runs: Vec<Simulation> = [0.02, 0.3, 1.5].into_iter().map(shaken).collect();
    assert!(
        runs[0].events.len() > 50 && runs[0].contacts.len() > 10,
        "{} ruptures, {} contacts",
        runs[0].events.len(),
        runs[0].contacts.len()
    );
    for (s, run) in runs.iter().enumerate().skip(1) {
        assert!(bits(run) == bits(&runs[0]), "skin {s} differs from the thinnest");
    }
    let rebuilds: Vec<u64> = runs.iter().map(|s| s.neighbour_rebuilds()).collect();
    assert!(rebuilds[0] > 2 * rebuilds[1] && rebuilds[1] >= rebuilds[2], "rebuilds by skin: {rebuilds:?}");
}
