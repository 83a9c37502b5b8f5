//! The bond loop is compiled for several vector instruction sets (baseline,
//! AVX2, AVX-512) and the widest the processor has is used. Each lane does
//! the scalar code's operations in the same order with correctly rounded
//! square roots and divisions and no fused multiply-add, so every
//! instruction set must give the same bits: positions, velocities, events,
//! the laws' memory and the energy ledger, through ruptures, with the
//! brittle and the softening law.

use grainlink::bond::{BondLawKind, LinearSoftening};
use grainlink::detect::CellList;
use grainlink::sim::InstructionSet;
use grainlink::{BondSpec, Config, GrainSpec, PlatenSpec, Simulation, Vector};

/// A random packing of 5 000 discs (several chunks of grains, so bonds
/// evaluated both in place and from the table of outgoing bonds), bonded
/// at contacts, crushed fast enough that bonds break within 600 steps.
fn crushed(bond_law: BondLawKind, isa: InstructionSet) -> Simulation {
    let (p, r) = grainlink::deposit::deposit(5000, 0.003, 0.005, 0.12, 5);
    let grains: Vec<GrainSpec> = (0..p.len()).map(|k| GrainSpec::new(k as u64, p[k], r[k])).collect();
    let mut pairs = Vec::new();
    CellList::default().find_pairs(&p, &r, 1e-4, &mut pairs);
    let bonds: Vec<BondSpec> = pairs
        .iter()
        .enumerate()
        .map(|(k, &(i, j))| BondSpec { id: k as u64, grain_i: i as u64, grain_j: j as u64 })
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
    let config = Config { bond_law, local_damping: 0.3, gravity: [0.0, -9.81], ..Config::default() };
    let mut sim = Simulation::new(config, &grains, &bonds, &platens, 1).unwrap();
    sim.set_instruction_set(isa).unwrap();
    sim.run(600).unwrap();
    sim
}

/// Every bit the run produced.
fn bits(s: &Simulation) -> Vec<u64> {
    let g = &s.grains;
    let mut v: Vec<u64> = Vec::new();
    for k in 0..g.len() {
        v.extend(
            [g.position[k].x, g.position[k].y, g.angle[k], g.velocity[k].x, g.velocity[k].y, g.angular_velocity[k]]
                .map(f64::to_bits),
        );
    }
    // The laws' memories, as the restart file writes them (floats exact).
    v.extend(serde_json::to_string(&s.bonds.memory).unwrap().bytes().map(u64::from));
    let e = s.energy();
    v.extend([e.kinetic, e.elastic_bonds, e.friction, e.damping, e.bond_damage].map(f64::to_bits));
    v
}

#[test]
fn every_instruction_set_gives_the_same_bits() {
    let (sets, missing): (Vec<InstructionSet>, Vec<InstructionSet>) =
        [InstructionSet::Baseline, InstructionSet::Avx2, InstructionSet::Avx512]
            .into_iter()
            .partition(|s| s.available());
    if sets.len() == 1 {
        // Nothing to compare: say so rather than pass silently.
        eprintln!("every_instruction_set_gives_the_same_bits: SKIPPED, only the baseline instruction set runs on this processor (nothing compared)");
        return;
    }
    if !missing.is_empty() {
        eprintln!("every_instruction_set_gives_the_same_bits: {missing:?} not compared (this processor lacks them)");
    }
    let softening = BondLawKind::LinearSoftening(LinearSoftening { fracture_energy: 0.2, ..Default::default() });
    for law in [BondLawKind::default(), softening] {
        let reference = crushed(law, InstructionSet::Baseline);
        assert!(reference.events.len() >= 5, "bonds broke under the platen ({:?})", law);
        if law.damages() {
            assert!(reference.bond_damage().iter().any(|&d| d > 0.0 && d < 1.0), "bonds are softening");
        }
        for &isa in &sets[1..] {
            let other = crushed(law, isa);
            assert_eq!(other.instruction_set(), isa);
            assert_eq!(reference.events, other.events, "{isa:?}: the same ruptures, same loads, same steps");
            assert!(bits(&reference) == bits(&other), "{isa:?} differs from the baseline ({law:?})");
        }
    }
}

#[test]
fn an_instruction_set_the_processor_lacks_is_refused() {
    let (g, b, p) = (vec![GrainSpec::new(0, Vector::new(0.0, 0.1), 0.004)], vec![], vec![]);
    let mut sim = Simulation::new(Config::default(), &g, &b, &p, 1).unwrap();
    assert!(sim.set_instruction_set(InstructionSet::Baseline).is_ok());
    for isa in [InstructionSet::Avx2, InstructionSet::Avx512] {
        assert_eq!(sim.set_instruction_set(isa).is_ok(), isa.available());
    }
    assert!(InstructionSet::detect().available());
}
