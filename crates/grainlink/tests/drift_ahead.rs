//! Within `run(n)`, a step's bond pass goes on with the next step's first
//! half kick and drift for the chunks of grains where no bond breaks
//! (`Simulation::bond_pass`): the same operations on the same values as the
//! plain step, so a run must give the bits of one-step runs, where the state
//! is whole after every step (MODEL.md §6: velocity Verlet, in one order).

mod common;
use common::*;
use grainlink::{Config, Simulation};

/// The shaken patch of `common::shaken_patch` at the default skin.
fn shaken(threads: usize) -> Simulation {
    shaken_patch(Config::default().skin_fraction, threads)
}

/// Every bit of the grains' state, the events and the energy ledger.
fn bits(sim: &Simulation) -> (Vec<u64>, String, String) {
    let g = &sim.grains;
    let state = (0..g.len())
        .flat_map(|k| {
            [
                g.position[k].x,
                g.position[k].y,
                g.velocity[k].x,
                g.velocity[k].y,
                g.angle[k],
                g.angular_velocity[k],
                g.rotation[k].cos,
                g.rotation[k].sin,
                g.force[k].x,
                g.force[k].y,
                g.torque[k],
            ]
        })
        .map(f64::to_bits)
        .collect();
    (state, format!("{:?}", sim.events), format!("{:?}", sim.energy()))
}

#[test]
fn a_run_gives_the_bits_of_one_step_runs_with_bonds_breaking_in_its_steps() {
    let steps = 700;
    let mut whole = shaken(1);
    whole.run(steps).unwrap();
    let mut stepped = shaken(1);
    for _ in 0..steps {
        stepped.run(1).unwrap();
    }
    let breaking_steps = whole.events.iter().map(|e| e.step).collect::<std::collections::BTreeSet<_>>().len();
    assert!(
        breaking_steps > 50 && whole.contacts.len() > 10,
        "bonds broke at {breaking_steps} steps, {} contacts",
        whole.contacts.len()
    );
    assert!(bits(&whole) == bits(&stepped), "run({steps}) and {steps} × run(1) differ");
    let mut two = shaken(2);
    two.run(steps).unwrap();
    assert!(bits(&two) == bits(&stepped), "run({steps}) on 2 threads and {steps} × run(1) differ");
}
