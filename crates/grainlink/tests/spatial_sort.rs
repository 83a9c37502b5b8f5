//! Grains sorted in space (Morton order) from time to time: ids, bonds,
//! events and outputs are unchanged by it, results agree with an unsorted
//! run to rounding, and a sorted run stays bitwise deterministic (restart,
//! 1 and 2 threads).

use grainlink::detect::CellList;
use grainlink::sim::in_order;
use grainlink::{BondSpec, Config, GrainSpec, PlatenSpec, Simulation, Vector};
use std::collections::BTreeSet;

/// A random packing (placement order, far from spatial order) with ids that
/// are not slots, bonded at contacts within a 0.1 mm gap.
fn packing() -> (Vec<GrainSpec>, Vec<BondSpec>, Vec<PlatenSpec>) {
    let (p, r) = grainlink::deposit::deposit(5000, 0.003, 0.005, 0.12, 11);
    let grains: Vec<GrainSpec> = (0..p.len()).map(|k| GrainSpec::new(7 * k as u64 + 3, p[k], r[k])).collect();
    let mut pairs = Vec::new();
    CellList::default().find_pairs(&p, &r, 1e-4, &mut pairs);
    let bonds = pairs
        .iter()
        .enumerate()
        .map(|(k, &(i, j))| BondSpec {
            id: 1000 + k as u64,
            grain_i: grains[i as usize].id,
            grain_j: grains[j as usize].id,
        })
        .collect();
    let top = p.iter().zip(&r).map(|(c, r)| c.y + r).fold(0.0, f64::max);
    let platens = vec![
        PlatenSpec {
            point: Vector::new(0.0, 0.0),
            normal: Vector::new(0.0, 1.0),
            velocity: Vector::ZERO,
            material: 0,
            control: Default::default(),
        },
        PlatenSpec {
            point: Vector::new(0.0, top),
            normal: Vector::new(0.0, -1.0),
            velocity: Vector::new(0.0, -3.0),
            material: 0,
            control: Default::default(),
        },
    ];
    (grains, bonds, platens)
}

fn make(sort_interval: u64, threads: usize) -> Simulation {
    let (g, b, p) = packing();
    let config = Config { sort_interval, local_damping: 0.3, gravity: [0.0, -9.81], ..Config::default() };
    Simulation::new(config, &g, &b, &p, threads).unwrap()
}

/// Positions by grain id.
fn by_id(sim: &Simulation) -> Vec<(u64, Vector)> {
    let mut v: Vec<(u64, Vector)> = sim.grains.id.iter().copied().zip(sim.grains.position.iter().copied()).collect();
    v.sort_by_key(|r| r.0);
    v
}

fn broken(sim: &Simulation) -> BTreeSet<u64> {
    sim.events.iter().map(|e| e.bond_id).collect()
}

#[test]
fn sorting_changes_neither_ids_nor_results() {
    let (g, b, _) = packing();
    let mut plain = make(0, 1);
    let mut sorted = make(100, 1);
    assert!(plain.input_slots().is_none());
    // Sorted at the start: slots are no longer the input order, ids still read in it.
    let slots = sorted.input_slots().expect("sorted at the start");
    assert!(slots.iter().enumerate().any(|(k, &s)| s as usize != k));
    assert_eq!(in_order(&sorted.grains.id, Some(slots)), g.iter().map(|s| s.id).collect::<Vec<_>>());
    // 600 steps through the first ruptures, sorted 6 times. (Later, as
    // fragments fly and collide, any change of rounding — the same run with
    // its grains given in reverse order, unsorted, too — grows ~10× per 100
    // steps: the dynamics is chaotic, so only this early window is compared.)
    let ids_by_slot_order =
        |s: &Simulation| -> Vec<u64> { s.bond_slots_by_id().iter().map(|&k| s.bonds.id[k as usize]).collect() };
    let before = ids_by_slot_order(&sorted); // kept by the engine until the next sort
    plain.run(600).unwrap();
    sorted.run(600).unwrap();
    // The bonds were renumbered by the sorts: the order by id is asked again, not the one kept.
    assert_eq!(ids_by_slot_order(&sorted), before);
    assert!(before.windows(2).all(|w| w[0] < w[1]), "bond slots in increasing id order");
    // Bonds keep their ids and grains; the same bonds broke.
    let pairs = |s: &Simulation| -> BTreeSet<(u64, u64, u64)> {
        (0..s.bonds.len())
            .map(|k| {
                (
                    s.bonds.id[k],
                    s.grains.id[s.bonds.i[k] as usize].min(s.grains.id[s.bonds.j[k] as usize]),
                    s.grains.id[s.bonds.i[k] as usize].max(s.grains.id[s.bonds.j[k] as usize]),
                )
            })
            .collect()
    };
    assert_eq!(pairs(&plain), pairs(&sorted));
    assert_eq!(pairs(&plain).len(), b.len());
    assert!(plain.events.len() >= 5, "bonds broke under the platen");
    assert_eq!(broken(&plain), broken(&sorted));
    assert_eq!(
        plain.events.iter().map(|e| e.step).collect::<Vec<_>>(),
        sorted.events.iter().map(|e| e.step).collect::<Vec<_>>()
    );
    // Only the order of additions differs: positions agree to rounding
    // (1e-12 m against grains of 3–5 mm).
    let worst = by_id(&plain).iter().zip(by_id(&sorted)).map(|(a, b)| (a.1 - b.1).norm()).fold(0.0, f64::max);
    assert!(worst < 1e-12, "largest difference {worst:e} m");
    let (ep, es) = (plain.energy(), sorted.energy());
    assert!((ep.elastic_bonds - es.elastic_bonds).abs() < 1e-9 * ep.elastic_bonds.abs().max(1e-9));
}

#[test]
fn a_sorted_run_is_bitwise_deterministic() {
    let bits = |s: &Simulation| -> Vec<u64> {
        by_id(s)
            .iter()
            .flat_map(|(_, p)| [p.x.to_bits(), p.y.to_bits()])
            .chain(s.grains.angular_velocity.iter().map(|w| w.to_bits()))
            .collect()
    };
    let mut straight = make(100, 1);
    straight.run(1000).unwrap();
    let mut two = make(100, 2);
    two.run(1000).unwrap();
    assert_eq!(bits(&straight), bits(&two), "1 and 2 threads");
    let mut first = make(100, 1);
    first.run(450).unwrap();
    let mut second = Simulation::from_state(&first.save_state(), 2).unwrap();
    second.run(550).unwrap();
    assert_eq!(bits(&straight), bits(&second), "saved, restored on 2 threads");
    assert_eq!(straight.events, second.events);
    assert_eq!(straight.energy(), second.energy());
}
