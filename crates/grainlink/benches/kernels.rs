//! Criterion benches of the kernels: bond kinematics + law, a contact law,
//! the cell-list search, and the kick-drift pass.
//!
//!     cargo bench -p grainlink --bench kernels

use criterion::{criterion_group, criterion_main, Criterion};
use grainlink::bond::{bond_kinematics, bond_pair_load, BondEnd, BondLaw};
use grainlink::contact::{grain_contact_kinematics, ContactLaw};
use grainlink::detect::CellList;
use grainlink::math::{Rotation, Vector};
use grainlink::{CundallStrack, LinearElasticBrittle, Paraboloid};
use std::hint::black_box;

fn kernels(c: &mut Criterion) {
    let law = LinearElasticBrittle::default();
    let criterion = Paraboloid::default();
    let r = 0.004;
    let end = |x: f64, th: f64, a: f64| BondEnd {
        centre: Vector::new(x, 0.0),
        radius: r,
        angle: th,
        rotation: Rotation::from_angle(th),
        axis: Vector::from_angle(a),
    };
    let (i, j) = (end(0.0, 1e-4, 0.0), end(2.0 * r + 1e-6, -2e-4, std::f64::consts::PI));
    c.bench_function("bond: kinematics + linear law + pair load", |b| {
        b.iter(|| {
            let k = bond_kinematics(black_box(&i), black_box(&j), 2.0 * r);
            let (l, _) = law.loads(&k, &mut (), &criterion);
            black_box(bond_pair_load(&k, &l, i.centre, j.centre))
        })
    });
    let contact = CundallStrack::default();
    c.bench_function("contact: kinematics + Cundall-Strack", |b| {
        let mut memory = grainlink::ContactMemory::default();
        b.iter(|| {
            let k = grain_contact_kinematics(
                Vector::ZERO,
                r,
                Vector::new(0.01, 0.0),
                1.0,
                black_box(Vector::new(2.0 * r - 1e-6, 1e-4)),
                r,
                Vector::ZERO,
                -1.0,
            );
            black_box(contact.loads(&k, 0.3, &mut memory, 1e-6))
        })
    });
    let (grains, _) = grainlink::generate::hexagonal_lattice(100, 100, r);
    let pos: Vec<Vector> = grains.iter().map(|g| g.position).collect();
    let rad = vec![r; pos.len()];
    c.bench_function("detect: cell list, 10 000 discs", |b| {
        let mut cells = CellList::default();
        let mut out = Vec::new();
        b.iter(|| {
            cells.find_pairs(black_box(&pos), &rad, 0.3 * r, &mut out);
            black_box(out.len())
        })
    });
    let mut state = grainlink::state::Grains::from_specs(&grains, &[2700.0], 0.06).unwrap();
    c.bench_function("integrate: kick + drift + rotation cache, 10 000 discs", |b| {
        let mut partial = Vec::new();
        b.iter(|| {
            black_box(grainlink::integrate::kick_drift(
                &mut state,
                1e-7,
                Vector::ZERO,
                &[],
                &mut partial,
                false,
                grainlink::simd::InstructionSet::detect(),
            ))
        })
    });
    let config = grainlink::Config::default();
    let (g, bonds) = grainlink::generate::hexagonal_lattice(100, 100, r);
    let mut sim = grainlink::Simulation::new(config, &g, &bonds, &[], 1).unwrap();
    c.bench_function("step: 10 000 bonded discs, no platen", |b| b.iter(|| sim.run(1).unwrap()));
}

criterion_group!(benches, kernels);
criterion_main!(benches);
