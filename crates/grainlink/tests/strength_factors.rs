//! Per-bond strength and stiffness factors (`Bonds::strength_factor`, `Bonds::stiffness_factor`; the heterogeneity of
//! issue #17): a bond of factor k breaks where the criterion with every
//! strength × k does (`rupture::StrengthScaled`; for the paraboloid of
//! Eq. (5), MODEL.md §4, ζ(f/k; S) = ζ(f; kS)); factors of exactly 1 are the
//! uniform bonds' bits; factors follow their bonds through spatial sorts and
//! restart files, and bad ones are refused naming the key.

mod common;
use common::*;
use grainlink::rupture::{LoadFactor, RuptureCriterion, StrengthScaled};
use grainlink::{Config, CriterionKind, LinearSoftening, MohrCoulomb, Simulation, Vector};

const HELD: (bool, bool) = (true, true);

/// Pulls a held doublet apart at v = 0.01 m/s until its bond breaks; the
/// first event's normal force (N) and the largest load increment of a step (N).
fn traction_rupture_force(config: Config, factor: Option<f64>) -> (f64, f64) {
    let mut sim = doublet(config, HELD, HELD);
    if let Some(k) = factor {
        sim.set_bond_strength_factors(&[k]).unwrap();
    }
    let v = 0.01;
    sim.grains.velocity[1] = Vector::new(v, 0.0);
    for _ in 0..20_000_000 {
        sim.run(1).unwrap();
        if let Some(e) = sim.events.first() {
            return (e.normal_force, 10.8e6 * v * sim.dt);
        }
    }
    panic!("the bond did not break");
}

/// Traction, brittle law: the uniform bond breaks at f_n^r = 1500 N (Eq. 5
/// with f_t = M = 0); the bond of factor k at k × 1500 N, within one step's
/// load increment Ψ_n v dt (Eq. 4) above it.
#[test]
fn a_bond_of_strength_factor_k_breaks_at_k_times_the_uniform_load() {
    let (uniform, inc) = traction_rupture_force(Config::default(), None);
    assert!((1500.0..=1500.0 + inc).contains(&uniform), "uniform: {uniform} N");
    for k in [0.55, 1.8] {
        let (f, inc) = traction_rupture_force(Config::default(), Some(k));
        assert!(
            f >= k * 1500.0 && f <= k * 1500.0 + inc,
            "k = {k}: {f} N, expected {} N + at most {inc} N",
            k * 1500.0
        );
    }
    // Mohr–Coulomb's tension cut-off scales the same way (its criterion is
    // homogeneous of degree 0 in loads and strengths).
    let mc = Config {
        criterion: CriterionKind::MohrCoulomb(MohrCoulomb { tensile_strength: 1000.0, ..MohrCoulomb::default() }),
        ..Config::default()
    };
    let (f, inc) = traction_rupture_force(mc, Some(2.5));
    assert!(f >= 2500.0 && f <= 2500.0 + inc, "Mohr–Coulomb, k = 2.5: {f} N");
}

/// The softening law reads the criterion for its onset of damage: with
/// factor k its peak traction is k × f_n^r (the load factor s = 1 on the
/// scaled surface), within 1% (the step's increment and the damage of the
/// step that crosses the onset).
#[test]
fn the_softening_law_peaks_at_k_times_the_strength() {
    let config =
        Config { bond_law: grainlink::BondLawKind::LinearSoftening(LinearSoftening::default()), ..Config::default() };
    for k in [1.0, 1.6] {
        let mut sim = doublet(config.clone(), HELD, HELD);
        sim.set_bond_strength_factors(&[k]).unwrap();
        sim.grains.velocity[1] = Vector::new(0.01, 0.0);
        let mut peak = 0.0f64;
        while sim.events.is_empty() {
            sim.run(1).unwrap();
            peak = peak.max(sim.bond_loads()[0].normal_force);
        }
        assert!((peak - k * 1500.0).abs() < 0.01 * k * 1500.0, "k = {k}: peak {peak} N");
    }
}

/// `StrengthScaled` is the criterion of strengths × k: ζ of loads f under
/// factor k equals ζ of the paraboloid with every strength × k, and k = 1 is
/// the criterion's own bits (the analytic identity of MODEL.md §4, Eq. 5).
#[test]
fn the_scaled_criterion_is_the_criterion_of_scaled_strengths() {
    let p = grainlink::Paraboloid::default();
    let l = grainlink::bond::BondLoads { normal_force: 700.0, tangential_force: -500.0, moment: 1.1 };
    let k = 1.37;
    let big =
        grainlink::Paraboloid { tensile_strength: k * 1500.0, shear_strength: k * 900.0, moment_strength: k * 2.9 };
    let s = StrengthScaled::new(p, k);
    assert!((s.zeta(&s.terms(&l)) - big.zeta(&big.terms(&l))).abs() < 1e-14);
    assert!((s.load_factor(&l) - big.load_factor(&l)).abs() < 1e-14);
    let one = StrengthScaled::new(p, 1.0);
    assert_eq!(one.terms(&l), p.terms(&l));
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let g = &sim.grains;
    let mut v: Vec<(u64, [u64; 5])> = (0..g.len())
        .map(|k| {
            (
                g.id[k],
                [
                    g.position[k].x.to_bits(),
                    g.position[k].y.to_bits(),
                    g.velocity[k].x.to_bits(),
                    g.velocity[k].y.to_bits(),
                    g.angular_velocity[k].to_bits(),
                ],
            )
        })
        .collect();
    v.sort_by_key(|r| r.0);
    v.into_iter().flat_map(|r| r.1).collect()
}

/// Factors in [0.5, 1.5) by bond id, from `next_uniform`.
fn factors(m: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..m).map(|_| 1.0 + next_uniform(&mut s)).collect()
}

/// Factors of exactly 1 take the scaled lanes (loads × 1/1) and give the
/// uniform bonds' bits: a compressed patch through its first ruptures.
#[test]
fn factors_of_one_are_the_uniform_bits() {
    let (g, b) = hex_patch(6, 6);
    let make = || {
        Simulation::new(Config { local_damping: 0.3, ..Config::default() }, &g, &b, &platens_around(&g, 0.2), 1)
            .unwrap()
    };
    let mut uniform = make();
    let mut ones = make();
    ones.set_bond_strength_factors(&vec![1.0; b.len()]).unwrap();
    uniform.run(20_000).unwrap();
    ones.run(20_000).unwrap();
    assert!(!uniform.events.is_empty(), "bonds broke");
    assert_eq!(bits(&uniform), bits(&ones));
    assert_eq!(uniform.events, ones.events);
}

/// Factors change which bonds break (the same run, factors in [0.5, 1.5));
/// they follow their bonds through the spatial sorts (a bond's factor read
/// by id is the one given) and the run is bitwise the same on 1 and 2
/// threads and through a restart file.
#[test]
fn factors_follow_their_bonds_through_sorts_threads_and_restarts() {
    let m = shaken_patch(0.25, 1).bonds.len();
    let k = factors(m, 17);
    let make = |threads: usize| {
        let mut s = shaken_patch(0.25, threads);
        s.set_bond_strength_factors(&k).unwrap();
        s
    };
    let by_id = |s: &Simulation| -> Vec<f64> {
        s.bond_slots_by_id().iter().map(|&b| s.bonds.strength_factor[b as usize]).collect()
    };
    let mut straight = make(1);
    assert!(straight.input_slots().is_some(), "sorted in space at the start");
    assert!(straight.bonds.stiffness_factor.is_empty());
    assert_eq!(by_id(&straight), k);
    straight.run(900).unwrap();
    assert_eq!(by_id(&straight), k, "after 9 sorts");
    let mut uniform = shaken_patch(0.25, 1);
    uniform.run(900).unwrap();
    assert!(straight.events.len() > 10 && straight.events != uniform.events, "the factors changed the ruptures");
    let mut two = make(2);
    two.run(900).unwrap();
    assert_eq!(bits(&straight), bits(&two), "1 and 2 threads");
    let mut first = make(1);
    first.run(400).unwrap();
    let saved = first.save_state();
    assert!(saved.contains("\"strength_factor\""));
    let mut second = Simulation::from_state(&saved, 1).unwrap();
    second.run(500).unwrap();
    assert_eq!(bits(&straight), bits(&second), "saved and restored");
    assert_eq!(straight.events, second.events);
    assert_eq!(straight.energy(), second.energy());
    // Uniform bonds write no factors: their restart files are unchanged.
    assert!(!uniform.save_state().contains("strength_factor"));
}

#[test]
fn bad_factors_are_refused_naming_the_key() {
    let mut sim = doublet(Config::default(), HELD, HELD);
    for (bad, says) in [
        (vec![0.0], "bonds.strength_factor[0]"),
        (vec![f64::NAN], "bonds.strength_factor[0]"),
        (vec![-1.0], "bonds.strength_factor[0]"),
        (vec![f64::INFINITY], "bonds.strength_factor[0]"),
        (vec![1.0, 1.0], "one per bond"),
    ] {
        let e = sim.set_bond_strength_factors(&bad).unwrap_err().to_string();
        assert!(e.contains(says) && e.contains("finite factor > 0") || e.contains("one per bond (1)"), "{bad:?}: {e}");
    }
    sim.set_bond_strength_factors(&[2.0]).unwrap();
    let saved = sim.save_state().replace("\"strength_factor\":[2.0]", "\"strength_factor\":[-2.0]");
    assert!(saved.contains("[-2.0]"));
    let e = Simulation::from_state(&saved, 1).err().unwrap().to_string();
    assert!(e.contains("state.bonds.strength_factor[0]") && e.contains("-2"), "{e}");
}

/// The scaled lanes give the same bits on every instruction set the
/// processor has (as the uniform ones, tests/instruction_sets.rs), with the
/// brittle and the softening law, through ruptures.
#[test]
fn every_instruction_set_gives_the_same_bits_with_factors() {
    use grainlink::sim::InstructionSet;
    let sets: Vec<InstructionSet> = [InstructionSet::Baseline, InstructionSet::Avx2, InstructionSet::Avx512]
        .into_iter()
        .filter(|s| s.available())
        .collect();
    assert!(sets.contains(&InstructionSet::Baseline));
    if sets.len() == 1 {
        eprintln!("every_instruction_set_gives_the_same_bits_with_factors: SKIPPED, only the baseline runs here (nothing compared)");
        return;
    }
    for law in [grainlink::BondLawKind::default(), grainlink::BondLawKind::LinearSoftening(LinearSoftening::default())]
    {
        let run = |isa: InstructionSet| {
            // `shaken_patch`'s sample and settings, with this law.
            let (mut g, b) = hex_patch(70, 70);
            shake(&mut g, 3, 24.0);
            let config = Config { bond_law: law, local_damping: 0.2, sort_interval: 100, ..Config::default() };
            let mut s = Simulation::new(config, &g, &b, &platens_around(&g, 0.5), 1).unwrap();
            s.set_bond_strength_factors(&factors(b.len(), 23)).unwrap();
            if !law.damages() {
                s.set_bond_stiffness_factors(&factors(b.len(), 29)).unwrap();
            }
            s.set_instruction_set(isa).unwrap();
            s.run(900).unwrap();
            let damaged = s.bond_damage().iter().filter(|&&d| d > 0.0).count();
            (bits(&s), s.events.clone(), s.energy(), damaged)
        };
        let first = run(sets[0]);
        assert!(!first.1.is_empty() || first.3 > 0, "bonds broke or were damaged ({})", law.name());
        for &isa in &sets[1..] {
            let other = run(isa);
            assert!(
                first.0 == other.0 && first.1 == other.1 && first.2 == other.2 && first.3 == other.3,
                "{isa:?} differs from {:?} ({})",
                sets[0],
                law.name()
            );
        }
    }
}

/// Traction of a held doublet whose bond has stiffness factor c (brittle
/// law): at every step f_n = c Ψ_n d_n (Eq. (4), MODEL.md §3, Ψ_n = 10.8e6
/// N/m) to 1e-9, the strength unchanged (breaks at 1500 N within one step's
/// increment c Ψ_n v dt), the energy at the break ½ f_n²/(c Ψ_n) to 1e-9;
/// the stable step is 1/sqrt(c) of the uniform one (every bond stiffness
/// × c, above the contact law's in every entry, so λ_bound × c exactly).
#[test]
fn a_stiffness_factor_c_gives_c_times_the_load_at_the_same_displacement() {
    let uniform_dt = doublet(Config::default(), HELD, HELD).dt;
    for c in [0.4, 4.0] {
        let mut sim = doublet(Config::default(), HELD, HELD);
        sim.set_bond_stiffness_factors(&[c]).unwrap();
        if c > 1.0 {
            assert!((sim.dt / uniform_dt - 1.0 / c.sqrt()).abs() < 1e-12, "dt {} s against {} s", sim.dt, uniform_dt);
        } else {
            assert!(sim.dt >= uniform_dt, "softer bonds do not lower the step");
        }
        let v = 0.01;
        sim.grains.velocity[1] = Vector::new(v, 0.0);
        let mut steps = 0;
        while sim.events.is_empty() {
            sim.run(1).unwrap();
            steps += 1;
            if sim.events.is_empty() {
                let (k, l) = (sim.bonds.kinematics_of(0, &sim.grains), sim.bond_loads()[0]);
                assert!(
                    (l.normal_force - c * 10.8e6 * k.normal_displacement).abs() <= 1e-9 * l.normal_force.abs().max(1.0)
                );
                let e = sim.energy().elastic_bonds;
                assert!((e - 0.5 * c * 10.8e6 * k.normal_displacement.powi(2)).abs() <= 1e-9 * e.max(1e-12));
            }
            assert!(steps < 50_000_000);
        }
        let e = sim.events[0];
        assert!(
            e.normal_force >= 1500.0 && e.normal_force <= 1500.0 + c * 10.8e6 * v * sim.dt,
            "c = {c}: {} N",
            e.normal_force
        );
        let u = 0.5 * e.normal_force * e.normal_force / (c * 10.8e6);
        assert!((e.energy - u).abs() < 1e-9 * u);
    }
}

/// Stiffness factors: refused for the softening law (its loads are not
/// linear in its stiffnesses), after the first step, and bad values; a run
/// with both factors goes on bitwise through a restart file.
#[test]
fn stiffness_factors_are_checked_and_restart_bitwise() {
    let soft =
        Config { bond_law: grainlink::BondLawKind::LinearSoftening(LinearSoftening::default()), ..Config::default() };
    let e = doublet(soft, HELD, HELD).set_bond_stiffness_factors(&[2.0]).unwrap_err().to_string();
    assert!(
        e.contains("bonds.stiffness_factor") && e.contains("linear_softening") && e.contains("linear_elastic_brittle"),
        "{e}"
    );
    let mut sim = doublet(Config::default(), HELD, HELD);
    for bad in [0.0, -1.0, f64::NAN] {
        let e = sim.set_bond_stiffness_factors(&[bad]).unwrap_err().to_string();
        assert!(e.contains("bonds.stiffness_factor[0]") && e.contains("finite factor > 0"), "{e}");
    }
    sim.run(1).unwrap();
    assert!(sim.set_bond_stiffness_factors(&[2.0]).unwrap_err().to_string().contains("before the first step"));

    let (g, b) = hex_patch(6, 6);
    let make = || {
        let mut s =
            Simulation::new(Config { local_damping: 0.3, ..Config::default() }, &g, &b, &platens_around(&g, 0.2), 1)
                .unwrap();
        s.set_bond_strength_factors(&factors(b.len(), 5)).unwrap();
        s.set_bond_stiffness_factors(&factors(b.len(), 6)).unwrap();
        s
    };
    let mut straight = make();
    straight.run(20_000).unwrap();
    let mut first = make();
    first.run(7_777).unwrap();
    let saved = first.save_state();
    assert!(saved.contains("\"stiffness_factor\""));
    let mut second = Simulation::from_state(&saved, 1).unwrap();
    second.run(20_000 - 7_777).unwrap();
    assert!(!straight.events.is_empty(), "bonds broke");
    assert_eq!(bits(&straight), bits(&second));
    assert_eq!(straight.events, second.events);
    assert_eq!(straight.energy(), second.energy());
    // The energy balance holds with stiffer and softer bonds (loads and energy scaled together).
    let r = straight.energy();
    assert!(r.balance_error.abs() < 1e-3 * r.external_work.abs().max(1e-9), "{r:?}");
    let bad = saved.replace("\"stiffness_factor\":[", "\"stiffness_factor\":[-1.0,");
    assert!(Simulation::from_state(&bad, 1).err().unwrap().to_string().contains("state.bonds.stiffness_factor"));
}
