//! Contracts every law must keep, run over every registered bond law,
//! contact law and rupture criterion (issue #20): the laws are found from
//! the registry (`BondLawKind::all_defaults`, `ContactLawKind::all_defaults`,
//! `CriterionKind::all_defaults`, read from the enums' schema), so a new law
//! gets these tests by itself. Bond laws are checked with every criterion
//! (a softening law's damage is measured with the criterion's load factor).
//!
//! - the balance of forces and moments of a loaded pair (MODEL.md §3, §5),
//!   and a platen taking the reaction of its contact;
//! - objectivity: a rigid motion of a loaded pair changes no load magnitude;
//! - the exchange of i and j gives the same loads, swapped;
//! - forces as the gradient of the elastic energy in the generalised
//!   displacements, where the law has an energy;
//! - the bond loop's speed path (`BondLawSpeedPaths::loads_below_onset`, and the
//!   block of lanes that runs it, sim/bond_block.rs) equal to the full law
//!   to the bit;
//! - a restart in the middle of a loading path going on bitwise.
//!
//! Inputs are random but repeatable (`common::next_uniform`). The one
//! hand-written list is `with_bond_law`'s match, which reaches a bond law's
//! own trait methods (the speed path is not on the enum): it is exhaustive,
//! so a variant added to `BondLawKind` does not compile until its arm (one
//! line) is written.

mod common;
use common::*;
use grainlink::bond::{
    bond_kinematics, bond_pair_load, reference_axis, BondEnd, BondKinematics, BondLawSpeedPaths, BondLoads, LawMemory,
    PairLoad,
};
use grainlink::contact::{
    contact_pair_load, grain_contact_kinematics, tangential_mobility, ContactKinematics, ContactLaw,
};
use grainlink::math::{disc_inertia, Rotation};
use grainlink::rupture::RuptureCriterion;
use grainlink::{
    BondLawKind, BondSpec, Config, ContactLawKind, ContactMemory, CriterionKind, GrainSpec, Simulation, Vector,
};

// ---------------------------------------------------------------- registry

/// The `type` tag of a law (as in scenario files).
fn tag<T: serde::Serialize>(law: &T) -> String {
    serde_json::to_value(law).unwrap()["type"].as_str().unwrap().to_string()
}

/// Every bond law with every criterion, from the registry.
fn bond_laws_and_criteria() -> Vec<(BondLawKind, CriterionKind)> {
    let (laws, criteria) = (BondLawKind::all_defaults(), CriterionKind::all_defaults());
    assert!(
        laws.len() >= 2 && criteria.len() >= 4,
        "the registry lists {} bond laws and {} criteria",
        laws.len(),
        criteria.len()
    );
    laws.iter().flat_map(|&l| criteria.iter().map(move |&c| (l, c))).collect()
}

fn contact_laws() -> Vec<ContactLawKind> {
    let laws = ContactLawKind::all_defaults();
    assert!(laws.len() >= 2, "the registry lists {} contact laws", laws.len());
    laws
}

/// A bond law's memory, whatever the law (`BondLaw::Memory`, its own
/// type), as its serde value: `Null` is the law's default (an unloaded bond).
type Memory = serde_json::Value;

fn typed<M: LawMemory>(m: &Memory) -> M {
    if m.is_null() {
        M::default()
    } else {
        serde_json::from_value(m.clone()).unwrap()
    }
}

fn erased<M: LawMemory>(m: &M) -> Memory {
    serde_json::to_value(m).unwrap()
}

/// One evaluation of a bond law from a memory: the full law's loads,
/// dissipation, new memory and its damage, and the speed path's, with
/// whether it held.
#[derive(Clone, Debug)]
struct Evaluation {
    loads: BondLoads,
    dissipated: f64,
    memory: Memory,
    damage: f64,
    fast_loads: BondLoads,
    fast_dissipated: f64,
    fast_memory: Memory,
    fast_holds: bool,
}

/// A computation with a concrete bond law (its own trait methods).
trait WithBondLaw {
    type Out;
    fn with<B: BondLawSpeedPaths + Copy>(self, law: &B) -> Self::Out;
}

/// The law inside `kind`, given to `w`. Exhaustive, no `_` arm: a variant
/// added to `BondLawKind` fails to compile here until it is listed.
fn with_bond_law<W: WithBondLaw>(kind: &BondLawKind, w: W) -> W::Out {
    match kind {
        BondLawKind::LinearElasticBrittle(l) => w.with(l),
        BondLawKind::LinearSoftening(l) => w.with(l),
    }
}

struct Evaluate<'a> {
    k: &'a BondKinematics,
    memory: &'a Memory,
    criterion: &'a dyn RuptureCriterion,
}

impl WithBondLaw for Evaluate<'_> {
    type Out = Evaluation;
    fn with<B: BondLawSpeedPaths + Copy>(self, law: &B) -> Evaluation {
        let (mut memory, mut fast_memory) = (typed::<B::Memory>(self.memory), typed::<B::Memory>(self.memory));
        let (loads, dissipated) = law.loads(self.k, &mut memory, self.criterion);
        let (fast_loads, fast_dissipated, fast_holds) = law.loads_below_onset(self.k, &mut fast_memory, self.criterion);
        Evaluation {
            loads,
            dissipated,
            memory: erased(&memory),
            damage: law.damage(&memory),
            fast_loads,
            fast_dissipated,
            fast_memory: erased(&fast_memory),
            fast_holds,
        }
    }
}

fn evaluate(law: &BondLawKind, k: &BondKinematics, memory: &Memory, criterion: &CriterionKind) -> Evaluation {
    with_bond_law(law, Evaluate { k, memory, criterion: criterion.as_dyn() })
}

struct ElasticEnergy<'a> {
    k: &'a BondKinematics,
    memory: &'a Memory,
}

impl WithBondLaw for ElasticEnergy<'_> {
    type Out = f64;
    fn with<B: BondLawSpeedPaths + Copy>(self, law: &B) -> f64 {
        law.elastic_energy(self.k, &typed::<B::Memory>(self.memory))
    }
}

/// The elastic energy of a bond of this law, kinematics and memory (J).
fn elastic_energy(law: &BondLawKind, k: &BondKinematics, memory: &Memory) -> f64 {
    with_bond_law(law, ElasticEnergy { k, memory })
}

fn load_bits(l: &BondLoads) -> [u64; 3] {
    [l.normal_force, l.tangential_force, l.moment].map(f64::to_bits)
}

/// A memory's every bit: its serde text, floats written to round-trip exactly.
fn memory_bits(m: &Memory) -> String {
    m.to_string()
}

/// Bond `n`'s memory in the simulation (`Null` for a law without memory).
fn bond_memory(sim: &Simulation, n: usize) -> Memory {
    sim.bonds.memory.to_json().get(n).cloned().unwrap_or(Memory::Null)
}

// ------------------------------------------------------- random bonded pairs

/// A bonded pair: the reference centres (the bond is made there, angles
/// 0), radii, and a deformed state (centres and angles).
#[derive(Clone, Copy, Debug)]
struct Pair {
    ref_i: Vector,
    ref_j: Vector,
    ri: f64,
    rj: f64,
    ci: Vector,
    cj: Vector,
    thi: f64,
    thj: f64,
}

/// Largest displacement (m) and turn (rad) of a random pair per unit of
/// `level`: about the paper's thresholds, f_n^r/Ψ_n = 139 µm, f_t^r/Ψ_t =
/// 214 µm, M^r/Ψ_γ = 0.029 rad (MODEL.md §3–4).
const DISPLACEMENT: f64 = 2e-4;
const TURN: f64 = 0.03;

/// A random pair: radii 0.5R to 1.5R, a random direction, deformed by
/// `level` times (DISPLACEMENT, TURN) at most in each component.
fn random_pair(seed: &mut u64, level: f64) -> Pair {
    let mut u = || next_uniform(seed);
    let (ri, rj) = (R * (1.0 + u()), R * (1.0 + u()));
    let ref_i = Vector::new(0.02 * u(), 0.02 * u());
    let ref_j = ref_i + Vector::from_angle(2.0 * std::f64::consts::PI * u()) * (ri + rj);
    let d = 2.0 * level * DISPLACEMENT;
    let ci = ref_i + Vector::new(d * u(), d * u());
    let cj = ref_j + Vector::new(d * u(), d * u());
    let (thi, thj) = (2.0 * level * TURN * u(), 2.0 * level * TURN * u());
    Pair { ref_i, ref_j, ri, rj, ci, cj, thi, thj }
}

impl Pair {
    fn d0(&self) -> f64 {
        (self.ref_j - self.ref_i).norm()
    }
    /// The two ends as the engine builds them (`bond_ends`): body-frame axes
    /// from the reference positions.
    fn ends(&self) -> (BondEnd, BondEnd) {
        let axis = reference_axis(self.ref_i, self.ref_j, self.d0());
        let end = |centre, radius, angle: f64, axis| BondEnd {
            centre,
            radius,
            angle,
            rotation: Rotation::from_angle(angle),
            axis,
        };
        (end(self.ci, self.ri, self.thi, axis), end(self.cj, self.rj, self.thj, -axis))
    }
    fn kinematics(&self) -> BondKinematics {
        let (a, b) = self.ends();
        bond_kinematics(&a, &b, self.d0())
    }
    /// Grain j's side as grain i and the other way round (the same bond
    /// stored as (j, i)).
    fn exchanged(&self) -> Pair {
        Pair {
            ref_i: self.ref_j,
            ref_j: self.ref_i,
            ri: self.rj,
            rj: self.ri,
            ci: self.cj,
            cj: self.ci,
            thi: self.thj,
            thj: self.thi,
        }
    }
    /// The deformed state moved rigidly: turned by φ about `pivot`, then
    /// shifted; both grains turn by φ. The reference state, which fixes the
    /// body-frame axes, is left alone.
    fn moved(&self, phi: f64, pivot: Vector, shift: Vector) -> Pair {
        let m = |c: Vector| pivot + (c - pivot).rotated(phi) + shift;
        Pair { ci: m(self.ci), cj: m(self.cj), thi: self.thi + phi, thj: self.thj + phi, ..*self }
    }
}

/// A memory the law made itself: the law evaluated on this bond (its
/// reference state) deformed along a short random path of levels up to
/// 1.5 `level`, so that a law with damage has damage of its own making
/// (and none below its onset).
fn history(law: &BondLawKind, criterion: &CriterionKind, pair: &Pair, seed: &mut u64, level: f64) -> Memory {
    let mut m = Memory::Null;
    for _ in 0..3 {
        let step = level * (1.0 + next_uniform(seed));
        let q = random_pair(seed, step);
        let p = Pair {
            ci: pair.ref_i + (q.ci - q.ref_i),
            cj: pair.ref_j + (q.cj - q.ref_j),
            thi: q.thi,
            thj: q.thj,
            ..*pair
        };
        m = evaluate(law, &p.kinematics(), &m, criterion).memory;
    }
    m
}

/// A random level of loading: a third below a fifth of the thresholds (so
/// well below any onset), the rest up to three times them.
fn random_level(seed: &mut u64) -> f64 {
    let u = next_uniform(seed) + 0.5;
    if u < 0.33 {
        0.6 * u
    } else {
        3.0 * u
    }
}

// ------------------------------------------------------------- balance

/// Expected: the loads a bond puts on its grains (MODEL.md §3, F_i at the
/// bond point X, torques (X − C) × F ∓ M_γ) have zero sum and zero moment
/// about any point, as the engine sums them on the grains: a free pair in
/// a run, deformed at random, after one step (no weight, no damping, no
/// other load). The force on j is −F_i, so Σf is zero to the bit; the
/// moment Σ (C_k − P) × f_k + τ_k is a sum of terms of size |f|·ℓ (ℓ the
/// pair's size and |P|) rounded to ~1e-16 each: below 1e-12 |f| ℓ.
#[test]
fn bond_loads_balance_their_forces_and_moments_in_a_run() {
    for (law, criterion) in bond_laws_and_criteria() {
        let mut seed = 11u64;
        let (mut loaded, mut worst) = (0, 0.0f64);
        for _ in 0..60 {
            let level = random_level(&mut seed);
            let p = random_pair(&mut seed, level);
            let (a, b) = (GrainSpec::new(1, p.ref_i, p.ri), GrainSpec::new(2, p.ref_j, p.rj));
            let config = Config { bond_law: law, criterion, ..Config::default() };
            let mut sim =
                Simulation::new(config, &[a, b], &[BondSpec { id: 1, grain_i: 1, grain_j: 2 }], &[], 1).unwrap();
            let (si, sj) = (sim.grains.slot_of(1).unwrap(), sim.grains.slot_of(2).unwrap());
            (sim.grains.position[si], sim.grains.position[sj]) = (p.ci, p.cj);
            sim.grains.set_angle(si, p.thi);
            sim.grains.set_angle(sj, p.thj);
            sim.run(1).unwrap();
            let g = &sim.grains;
            let (fi, fj) = (g.force[si], g.force[sj]);
            if fi.norm() == 0.0 {
                continue; // broken on this step: its load was taken off
            }
            loaded += 1;
            assert_eq!(fi + fj, Vector::ZERO, "{} / {}: Σf", tag(&law), tag(&criterion));
            for pivot in [Vector::ZERO, Vector::new(0.3 * next_uniform(&mut seed), 0.3 * next_uniform(&mut seed))] {
                let moment = (g.position[si] - pivot).cross(fi)
                    + g.torque[si]
                    + (g.position[sj] - pivot).cross(fj)
                    + g.torque[sj];
                let scale = fi.norm() * ((g.position[si] - pivot).norm() + (g.position[sj] - pivot).norm() + R);
                worst = worst.max(moment.abs() / scale);
                assert!(
                    moment.abs() <= 1e-12 * scale,
                    "{} / {}: moment {moment:e} N·m about {pivot:?}, scale {scale:e}",
                    tag(&law),
                    tag(&criterion)
                );
            }
        }
        assert!(loaded >= 30, "{} / {}: only {loaded} loaded pairs", tag(&law), tag(&criterion));
        eprintln!(
            "balance {} / {}: {loaded} loaded pairs, worst moment {worst:.1e} of |f| ℓ",
            tag(&law),
            tag(&criterion)
        );
    }
}

/// A random contact: grains of radii 0.5R..1.5R overlapping by up to
/// `overlap` (m), with velocities up to ±0.05 m/s and spins up to ±10 rad/s.
#[derive(Clone, Copy, Debug)]
struct Touch {
    ci: Vector,
    cj: Vector,
    ri: f64,
    rj: f64,
    vi: Vector,
    vj: Vector,
    wi: f64,
    wj: f64,
}

fn random_touch(seed: &mut u64, overlap: f64) -> Touch {
    let mut u = || next_uniform(seed);
    let (ri, rj) = (R * (1.0 + u()), R * (1.0 + u()));
    let ci = Vector::new(0.02 * u(), 0.02 * u());
    let cj = ci + Vector::from_angle(2.0 * std::f64::consts::PI * u()) * (ri + rj - overlap * (u() + 0.5));
    let v = |a: f64, b: f64| Vector::new(0.1 * a, 0.1 * b);
    Touch { ci, cj, ri, rj, vi: v(u(), u()), vj: v(u(), u()), wi: 20.0 * u(), wj: 20.0 * u() }
}

/// Expected: as for bonds, the contact loads on two grains balance (F_i =
/// −F_j at the contact point): two loose grains pressed together at random
/// (overlap up to 3 µm, f_n up to 600 N) and sliding, over 20 steps of a
/// run so that each law's memory (spring, last friction) builds up.
#[test]
fn contact_loads_balance_their_forces_and_moments_in_a_run() {
    for law in contact_laws() {
        let mut seed = 5u64;
        let (mut loaded, mut worst) = (0, 0.0f64);
        for _ in 0..40 {
            let t = random_touch(&mut seed, 3e-6);
            let mut a = GrainSpec::new(1, t.ci, t.ri);
            let mut b = GrainSpec::new(2, t.cj, t.rj);
            (a.velocity, a.angular_velocity, b.velocity, b.angular_velocity) = (t.vi, t.wi, t.vj, t.wj);
            let config = Config { contact_law: law, ..Config::default() };
            let mut sim = Simulation::new(config, &[a, b], &[], &[], 1).unwrap();
            for _ in 0..20 {
                sim.run(1).unwrap();
                let g = &sim.grains;
                let (fi, fj) = (g.force[0], g.force[1]);
                if fi.norm() == 0.0 {
                    continue;
                }
                loaded += 1;
                assert_eq!(fi + fj, Vector::ZERO, "{}: Σf", tag(&law));
                let pivot = Vector::new(0.1, -0.2);
                let moment =
                    (g.position[0] - pivot).cross(fi) + g.torque[0] + (g.position[1] - pivot).cross(fj) + g.torque[1];
                let scale = fi.norm() * ((g.position[0] - pivot).norm() + (g.position[1] - pivot).norm() + R);
                worst = worst.max(moment.abs() / scale);
                assert!(moment.abs() <= 1e-12 * scale, "{}: moment {moment:e} N·m, scale {scale:e}", tag(&law));
            }
            assert!(sim.contacts.memory.iter().all(|m| m.is_finite()));
        }
        assert!(loaded >= 150, "{}: only {loaded} loaded steps", tag(&law));
        eprintln!("balance {}: {loaded} loaded steps, worst moment {worst:.1e} of |f| ℓ", tag(&law));
    }
}

/// Expected: a platen takes the reaction of what it pushes (MODEL.md §5):
/// the force a grain pressed on a platen gets from it (no weight, no other
/// load) is minus the force the platen records, to the bit (the engine
/// adds ∓ the same pair load to each), for a platen of any direction, a
/// moving one, and a grain sliding and spinning on it, over 20 steps.
#[test]
fn a_platen_takes_the_reaction_of_its_contact_loads_in_a_run() {
    for law in contact_laws() {
        let mut seed = 7u64;
        let mut loaded = 0;
        for _ in 0..40 {
            let normal = Vector::from_angle(2.0 * std::f64::consts::PI * next_uniform(&mut seed));
            let (r, overlap) = (R * (1.0 + next_uniform(&mut seed)), 3e-6 * (next_uniform(&mut seed) + 0.5));
            let point = Vector::new(0.02 * next_uniform(&mut seed), 0.02 * next_uniform(&mut seed));
            let mut g = GrainSpec::new(1, point + normal * (r - overlap), r);
            g.velocity = normal.perp() * (0.2 * next_uniform(&mut seed)) - normal * 0.01;
            g.angular_velocity = 40.0 * next_uniform(&mut seed);
            let platen = grainlink::PlatenSpec {
                point,
                normal,
                velocity: normal.perp() * (0.1 * next_uniform(&mut seed)),
                material: 0,
                control: Default::default(),
            };
            let config = Config { contact_law: law, ..Config::default() };
            let mut sim = Simulation::new(config, &[g], &[], &[platen], 1).unwrap();
            for _ in 0..20 {
                sim.run(1).unwrap();
                let (f, reaction) = (sim.grains.force[0], sim.platens[0].force);
                if f.norm() > 0.0 {
                    loaded += 1;
                    assert!(
                        f.dot(normal) > 0.0 && f.perp().dot(normal).abs() > 0.0,
                        "{}: pushed away and rubbed: {f:?}",
                        tag(&law)
                    );
                }
                assert_eq!(f + reaction, Vector::ZERO, "{}: grain {f:?}, platen {reaction:?}", tag(&law));
            }
        }
        assert!(loaded >= 300, "{}: only {loaded} loaded steps", tag(&law));
    }
}

// ------------------------------------------------------------- objectivity

/// Expected: a bond's loads depend on the pair's deformation only, so a
/// rigid turn and shift of the deformed pair (centres turned about a
/// pivot, both grains turned by φ) changes no load, and the forces and
/// torques on the grains turn with the pair (MODEL.md §2, Eq. 1 is written
/// in the pair's own frame). The law's memory is the same in both.
/// Tolerance: d_n = |C_iC_j| − d0 is a difference of coordinates of up to
/// 1.5 m here, each rounded to ~3e-16 m, which Ψ_n = 2e8 N/m turns into
/// ~1e-7 N: loads are compared within 1e-9 of the thresholds' scale
/// (1500 N, 2.9 N·m; measured 2.6e-11) and the pair loads within 1e-9 of
/// |F| + 1500 N.
#[test]
fn bond_loads_are_objective() {
    for (law, criterion) in bond_laws_and_criteria() {
        let mut seed = 23u64;
        let mut worst = 0.0f64;
        for _ in 0..400 {
            let level = random_level(&mut seed);
            let p = random_pair(&mut seed, level);
            let m = history(&law, &criterion, &p, &mut seed, level);
            let e = evaluate(&law, &p.kinematics(), &m, &criterion);
            let phi = 2.0 * std::f64::consts::PI * next_uniform(&mut seed);
            let pivot = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            let shift = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            let q = p.moved(phi, pivot, shift);
            let eq = evaluate(&law, &q.kinematics(), &m, &criterion);
            let (l, lq) = (e.loads, eq.loads);
            let d = [
                (l.normal_force - lq.normal_force) / 1500.0,
                (l.tangential_force - lq.tangential_force) / 1500.0,
                (l.moment - lq.moment) / 2.9,
            ];
            let err = d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            worst = worst.max(err);
            assert!(err <= 1e-9, "{} / {}: loads {l:?} become {lq:?} under a rigid motion", tag(&law), tag(&criterion));
            assert!((e.damage - eq.damage).abs() <= 1e-9, "damage {:?} vs {:?}", e.memory, eq.memory);
            let pl = bond_pair_load(&p.kinematics(), &l, p.ci, p.cj);
            let plq = bond_pair_load(&q.kinematics(), &lq, q.ci, q.cj);
            let scale = pl.force_i.norm() + 1500.0;
            assert!(
                (plq.force_i - pl.force_i.rotated(phi)).norm() <= 1e-9 * scale,
                "F_i {:?} turned is not {:?}",
                pl.force_i,
                plq.force_i
            );
            let tscale = scale * (p.ri + p.rj) + 2.9;
            assert!(
                (plq.torque_i - pl.torque_i).abs() <= 1e-9 * tscale
                    && (plq.torque_j - pl.torque_j).abs() <= 1e-9 * tscale,
                "torques {pl:?} vs {plq:?}"
            );
        }
        eprintln!("objectivity {} / {}: worst load change {worst:.1e} of the thresholds", tag(&law), tag(&criterion));
    }
}

/// The kinematics of a random contact as the engine builds them
/// (`grain_contact_kinematics`, the mobility of paper-density discs).
fn touch_kinematics(t: &Touch, contacts_per_body: u32) -> ContactKinematics {
    let mass = |r: f64| 2700.0 * std::f64::consts::PI * r * r * 0.06;
    let (mi, mj) = (mass(t.ri), mass(t.rj));
    let mut k = grain_contact_kinematics(t.ci, t.ri, t.vi, t.wi, t.cj, t.rj, t.vj, t.wj);
    k.tangential_mobility =
        tangential_mobility(1.0 / mi, 1.0 / disc_inertia(mi, t.ri), t.ri, 1.0 / mj, 1.0 / disc_inertia(mj, t.rj), t.rj);
    k.contacts_per_body = contacts_per_body;
    k
}

const CONTACT_DT: f64 = 1.3e-6;
const MU: f64 = 0.3;

/// A contact law's memory of its own making: the law evaluated on the
/// contact over a few steps with random sliding velocities.
fn contact_history(law: &dyn ContactLaw, t: &Touch, n: u32, seed: &mut u64) -> ContactMemory {
    let mut m = ContactMemory::default();
    for _ in 0..4 {
        let mut k = touch_kinematics(t, n);
        k.tangential_velocity *= 1.0 + next_uniform(seed);
        law.loads(&k, MU, &mut m, CONTACT_DT);
    }
    m
}

/// Expected: a contact's loads depend only on the relative motion of its
/// grains, so a rigid turn φ and shift of the pair, with a superposed rigid
/// motion of velocity V and spin Ω (v_k → R v_k + V + Ω × R(C_k − pivot),
/// ω_k → ω_k + Ω), changes no load: overlap and sliding velocity at the
/// contact point are invariant, the memory (scalars along the pair's own
/// t) is the same. Forces turn with the pair. Tolerance: the overlap is a
/// difference of coordinates of up to L = 1.5 m, rounded to ~2 ε L each,
/// so f_n moves by up to k_n 8 ε L (5e-7 N at k_n = 2e8 N/m; measured
/// 8e-9 N), and friction by μ times that plus its sensitivity to the
/// sliding velocity (velocities of ~1 m/s rounded to 1e-16 m/s, times μ
/// f_n / v_reg ≤ 2e6 N·s/m: 1e-9 N): loads within (1 + μ) k_n 8 ε L +
/// 1e-9 (1 + μ) f_n + 1e-9 N.
#[test]
fn contact_loads_are_objective() {
    for law in contact_laws() {
        let l = law.as_dyn();
        let mut seed = 31u64;
        let mut worst = 0.0f64;
        for _ in 0..400 {
            let t = random_touch(&mut seed, 3e-6);
            let n = 1 + (4.0 * (next_uniform(&mut seed) + 0.5)) as u32;
            let m0 = contact_history(l, &t, n, &mut seed);
            let phi = 2.0 * std::f64::consts::PI * next_uniform(&mut seed);
            let pivot = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            let shift = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            let big_v = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            let spin = 2.0 * next_uniform(&mut seed);
            let pos = |c: Vector| pivot + (c - pivot).rotated(phi) + shift;
            let vel =
                |v: Vector, c: Vector| v.rotated(phi) + big_v + grainlink::math::spin_velocity(spin, pos(c) - pivot);
            let q = Touch {
                ci: pos(t.ci),
                cj: pos(t.cj),
                vi: vel(t.vi, t.ci),
                vj: vel(t.vj, t.cj),
                wi: t.wi + spin,
                wj: t.wj + spin,
                ..t
            };
            let (k, kq) = (touch_kinematics(&t, n), touch_kinematics(&q, n));
            let (mut m, mut mq) = (m0, m0);
            let (a, b) = (l.loads(&k, MU, &mut m, CONTACT_DT), l.loads(&kq, MU, &mut mq, CONTACT_DT));
            let tol = (1.0 + MU) * l.normal_stiffness() * 8.0 * f64::EPSILON * 1.5
                + 1e-9 * (1.0 + MU) * a.normal_force
                + 1e-9;
            let err = ((a.normal_force - b.normal_force).abs()).max((a.tangential_force - b.tangential_force).abs());
            worst = worst.max(err);
            assert!(err <= tol, "{}: loads {a:?} become {b:?} under a rigid motion (tolerance {tol:e} N)", tag(&law));
            // The spring moves by f_t's change over k_t.
            assert!(
                (m.spring - mq.spring).abs() * l.tangential_stiffness() <= tol
                    && (m.friction - mq.friction).abs() <= tol,
                "memory {m:?} vs {mq:?}"
            );
            let (pa, pb) = (contact_pair_load(&k, &a, t.ci, t.cj), contact_pair_load(&kq, &b, q.ci, q.cj));
            // The forces also turn by rounded sines and cosines: 1e-15 of them more.
            let tol = tol + 1e-15 * pa.force_i.norm();
            assert!(
                (pb.force_i - pa.force_i.rotated(phi)).norm() <= 2.0 * tol,
                "F_i {:?} turned is not {:?}",
                pa.force_i,
                pb.force_i
            );
            assert!(
                (pb.torque_i - pa.torque_i).abs() <= 2.0 * tol * R
                    && (pb.torque_j - pa.torque_j).abs() <= 2.0 * tol * R,
                "torques {pa:?} vs {pb:?}"
            );
        }
        eprintln!("objectivity {}: worst load change {worst:.1e} N", tag(&law));
    }
}

// ------------------------------------------------------------- exchange

/// Expected: the bond between grains a and b, stored as (a, b) or as
/// (b, a), is the same bond: the same loads, with the force on each grain
/// and the torques swapped. To the bit: the exchange negates n, t, I_iI_j
/// and γ exactly (IEEE negation), d_n and d_t are the same numbers, and a
/// law even in M_γ's sign (here through |M| or M² in the criteria)
/// gives the same f_n, f_t and −M_γ.
#[test]
fn exchanging_i_and_j_of_a_bond_swaps_its_loads_to_the_bit() {
    for (law, criterion) in bond_laws_and_criteria() {
        let mut seed = 41u64;
        for _ in 0..400 {
            let level = random_level(&mut seed);
            let p = random_pair(&mut seed, level);
            let m = history(&law, &criterion, &p, &mut seed, level);
            let x = p.exchanged();
            let (k, kx) = (p.kinematics(), x.kinematics());
            let (e, ex) = (evaluate(&law, &k, &m, &criterion), evaluate(&law, &kx, &m, &criterion));
            let who = format!("{} / {} at {p:?}", tag(&law), tag(&criterion));
            assert_eq!(load_bits(&ex.loads), load_bits(&BondLoads { moment: -e.loads.moment, ..e.loads }), "{who}");
            assert_eq!(memory_bits(&e.memory), memory_bits(&ex.memory), "{who}");
            assert_eq!(e.dissipated.to_bits(), ex.dissipated.to_bits(), "{who}");
            let (q, qx) = (bond_pair_load(&k, &e.loads, p.ci, p.cj), bond_pair_load(&kx, &ex.loads, x.ci, x.cj));
            assert_eq!(qx.force_i, -q.force_i, "{who}: force on the grain now i");
            assert_eq!((qx.torque_i, qx.torque_j), (q.torque_j, q.torque_i), "{who}: torques");
        }
    }
}

/// Expected: a contact seen from j is the same contact: the same normal
/// and friction force, the force on each grain swapped. Not to the bit:
/// the contact point is reached from C_i or from C_j (x = C_i + n (R_i −
/// δ/2) or C_j − n (R_j − δ/2)), equal within rounding of the coordinates
/// (~1e-18 m here), which moves the sliding velocity by ω × 1e-18 m/s; the
/// loads agree within 1e-12 of μ f_n + f_n, plus the friction's
/// sensitivity to the velocity (μ f_n/v_reg at most, 6e5 N·s/m: 1e-12 N).
#[test]
fn exchanging_i_and_j_of_a_contact_swaps_its_loads() {
    for law in contact_laws() {
        let l = law.as_dyn();
        let mut seed = 43u64;
        for _ in 0..400 {
            let t = random_touch(&mut seed, 3e-6);
            let n = 1 + (4.0 * (next_uniform(&mut seed) + 0.5)) as u32;
            let m0 = contact_history(l, &t, n, &mut seed);
            let x = Touch { ci: t.cj, cj: t.ci, ri: t.rj, rj: t.ri, vi: t.vj, vj: t.vi, wi: t.wj, wj: t.wi };
            let (k, kx) = (touch_kinematics(&t, n), touch_kinematics(&x, n));
            let (mut m, mut mx) = (m0, m0);
            let (a, b) = (l.loads(&k, MU, &mut m, CONTACT_DT), l.loads(&kx, MU, &mut mx, CONTACT_DT));
            let tol = 1e-12 * (a.normal_force * (1.0 + MU) + 1.0);
            assert_eq!(a.normal_force, b.normal_force, "{}: f_n", tag(&law));
            assert!(
                (a.tangential_force - b.tangential_force).abs() <= tol,
                "{}: f_t {} vs {}",
                tag(&law),
                a.tangential_force,
                b.tangential_force
            );
            let (pa, pb) = (contact_pair_load(&k, &a, t.ci, t.cj), contact_pair_load(&kx, &b, x.ci, x.cj));
            assert!((pb.force_i + pa.force_i).norm() <= tol, "{}: {pa:?} vs {pb:?}", tag(&law));
            assert!(
                (pb.torque_i - pa.torque_j).abs() <= tol * R && (pb.torque_j - pa.torque_i).abs() <= tol * R,
                "{}: {pa:?} vs {pb:?}",
                tag(&law)
            );
        }
    }
}

/// The run of `objectivity.rs`'s former test, for every law and criterion,
/// and thrown 750 times harder so that the bond breaks: grain 1 held in
/// place (free to turn), grain 2 thrown along and across the bond and
/// spun; the pair bonded as (1, 2) with grains stored 1, 2 and as (2, 1)
/// stored 2, 1. Expected: after 3 000 steps the same forces and torques on
/// each grain id, the same position and ruptures, within 1e-9 relative
/// (the tolerance of the former test; the bond part of the run is
/// symmetric to the bit, see the law-level test above, the contact
/// kinematics once it broke are not).
#[test]
fn exchanging_i_and_j_in_a_run_changes_nothing_physical() {
    for ((law, criterion), throw) in bond_laws_and_criteria().into_iter().flat_map(|lc| [(lc, 1.0), (lc, 750.0)]) {
        let run = |reverse: bool| {
            let mut a = GrainSpec::new(1, Vector::new(0.0, 0.0), R);
            let mut c = GrainSpec::new(2, Vector::new(2.0 * R * 0.6, 2.0 * R * 0.8), R);
            a.fixed_translation = true;
            c.velocity = Vector::new(0.02, -0.01) * throw;
            c.angular_velocity = 3.0 * throw.sqrt();
            let (grains, bond) = if reverse {
                (vec![c, a], BondSpec { id: 7, grain_i: 2, grain_j: 1 })
            } else {
                (vec![a, c], BondSpec { id: 7, grain_i: 1, grain_j: 2 })
            };
            let config = Config { bond_law: law, criterion, ..Config::default() };
            let mut sim = Simulation::new(config, &grains, &[bond], &[], 1).unwrap();
            sim.run(3000).unwrap();
            let (s1, s2) = (sim.grains.slot_of(1).unwrap(), sim.grains.slot_of(2).unwrap());
            let g = &sim.grains;
            (
                g.force[s1],
                g.force[s2],
                g.torque[s1],
                g.torque[s2],
                g.position[s2],
                sim.events.len(),
                sim.bond_damage()[0],
            )
        };
        let (a, b) = (run(false), run(true));
        let who = format!("{} / {}, thrown at {:.2} m/s", tag(&law), tag(&criterion), 0.0224 * throw);
        let close = |x: Vector, y: Vector| (x - y).norm() <= 1e-9 * x.norm().max(1e-9);
        if throw > 1.0 {
            assert!(a.5 == 1 || a.6 > 0.0, "{who}: the bond breaks or is damaged");
        }
        assert!(close(a.0, b.0) && close(a.1, b.1) && close(a.4, b.4), "{who}: {a:?} vs {b:?}");
        assert!(
            (a.2 - b.2).abs() <= 1e-9 * a.2.abs().max(1e-12) && (a.3 - b.3).abs() <= 1e-9 * a.3.abs().max(1e-12),
            "{who}: {a:?} vs {b:?}"
        );
        assert_eq!(a.5, b.5, "{who}: ruptures");
        assert!((a.6 - b.6).abs() <= 1e-9, "{who}: damage {} vs {}", a.6, b.6);
        eprintln!("exchange in a run, {who}: bitwise {}", format!("{a:?}") == format!("{b:?}"));
    }
}

// ------------------------------------------------------------- energy

/// f by central differences of U: (U(x + h) − U(x − h)) / 2h, and the
/// rounding it is due, 4 ε U_max / h (each U rounded to ε U_max, U_max the
/// largest of the terms it is summed from, the difference of two of them
/// over 2h, with a margin of 2).
fn central_difference(u: impl Fn(f64) -> f64, x: f64, h: f64, u_max: f64) -> (f64, f64) {
    let (up, down) = (u(x + h), u(x - h));
    ((up - down) / (2.0 * h), 4.0 * f64::EPSILON * up.abs().max(down.abs()).max(u_max) / h)
}

/// Expected: an elastic law's loads are the gradient of its elastic energy
/// in the generalised displacements, f_n = ∂U/∂d_n, f_t = ∂U/∂d_t, M_γ =
/// ∂U/∂γ (MODEL.md §3; with d_n = |C_iC_j| − d0 this is the force −∂U/∂C_j
/// along n), at the memory the law left (a damaged law: at fixed damage).
/// Central differences with h = 1e-4 of the displacement (never across
/// d_n = 0, where Ψ_n jumps): the truncation h² U‴/6 is nil for the
/// quadratic energies here and ~1e-8 relative for a smooth one, so the
/// tolerance is 1e-6 relative plus the rounding of the difference
/// (`central_difference`; a damaged energy is the undamaged one less the
/// damaged part, so its rounding is that of the undamaged energy, the law
/// at the default memory: up to 1e-7 of the load at 99 % damage).
#[test]
fn bond_loads_are_the_gradient_of_the_elastic_energy() {
    for (law, criterion) in bond_laws_and_criteria() {
        let mut seed = 53u64;
        let (mut damaged, mut worst) = (0, 0.0f64);
        for _ in 0..400 {
            let level = random_level(&mut seed);
            let p = random_pair(&mut seed, level);
            let m0 = history(&law, &criterion, &p, &mut seed, level);
            let k = p.kinematics();
            let e = evaluate(&law, &k, &m0, &criterion);
            damaged += (e.damage > 0.0) as usize;
            let energy = |dn: f64, dt: f64, g: f64| {
                elastic_energy(
                    &law,
                    &BondKinematics { normal_displacement: dn, tangential_displacement: dt, rotation: g, ..k },
                    &e.memory,
                )
            };
            let (dn, dt, g) = (k.normal_displacement, k.tangential_displacement, k.rotation);
            let u_max = elastic_energy(&law, &k, &Memory::Null);
            let checks = [
                ("f_n", e.loads.normal_force, central_difference(|x| energy(x, dt, g), dn, 1e-4 * dn.abs(), u_max)),
                ("f_t", e.loads.tangential_force, central_difference(|x| energy(dn, x, g), dt, 1e-4 * dt.abs(), u_max)),
                ("M_γ", e.loads.moment, central_difference(|x| energy(dn, dt, x), g, 1e-4 * g.abs(), u_max)),
            ];
            for (name, f, (fd, rounding)) in checks {
                let tol = 1e-6 * f.abs() + rounding;
                worst = worst.max((fd - f).abs() / tol);
                assert!(
                    (fd - f).abs() <= tol,
                    "{} / {}: {name} = {f:e}, ∂U = {fd:e} (tolerance {tol:e}) at {k:?}, {:?}",
                    tag(&law),
                    tag(&criterion),
                    e.memory
                );
            }
        }
        if law.damages() {
            assert!(damaged > 50, "{} / {}: only {damaged} damaged states drawn", tag(&law), tag(&criterion));
        }
        eprintln!(
            "energy {} / {}: worst error {worst:.2} of its tolerance, {damaged} damaged",
            tag(&law),
            tag(&criterion)
        );
    }
}

/// Expected: a contact's normal force is ∂U/∂δ of its elastic energy
/// (½ k_n δ², MODEL.md §5), and its friction is ∂U/∂s, s the tangential
/// spring, for a law with a tangential stiffness (elastic–frictional); a
/// law without one (tangential stiffness 0: the force–velocity friction)
/// keeps no tangential energy, ∂U/∂s = 0, its friction all dissipated.
/// Tolerances as for bonds (h = 1e-4 δ, 1e-4 s).
#[test]
fn contact_loads_are_the_gradient_of_the_elastic_energy() {
    for law in contact_laws() {
        let l = law.as_dyn();
        let mut seed = 59u64;
        let mut springs = 0;
        for _ in 0..400 {
            let t = random_touch(&mut seed, 3e-6);
            let n = 1 + (4.0 * (next_uniform(&mut seed) + 0.5)) as u32;
            let mut m = contact_history(l, &t, n, &mut seed);
            let k = touch_kinematics(&t, n);
            let f = l.loads(&k, MU, &mut m, CONTACT_DT);
            let (fd, rounding) = central_difference(|x| l.elastic_energy(x, &m), k.overlap, 1e-4 * k.overlap, 0.0);
            assert!(
                (fd - f.normal_force).abs() <= 1e-6 * f.normal_force + rounding,
                "{}: f_n = {}, ∂U/∂δ = {fd}",
                tag(&law),
                f.normal_force
            );
            let h = 1e-4 * m.spring.abs().max(1e-12);
            let (fs, rounding) = central_difference(
                |s| l.elastic_energy(k.overlap, &ContactMemory { spring: s, ..m }),
                m.spring,
                h,
                0.0,
            );
            if l.tangential_stiffness() > 0.0 {
                springs += (m.spring != 0.0) as usize;
                assert!(
                    (fs - f.tangential_force).abs() <= 1e-6 * f.tangential_force.abs() + rounding,
                    "{}: f_t = {}, ∂U/∂s = {fs} at {m:?}",
                    tag(&law),
                    f.tangential_force
                );
            } else {
                assert_eq!(fs, 0.0, "{}: no tangential stiffness, yet the energy depends on the spring", tag(&law));
            }
        }
        if l.tangential_stiffness() > 0.0 {
            assert!(springs > 300, "{}: springs loaded in {springs} draws", tag(&law));
        }
    }
}

// ------------------------------------------------------------- speed path

/// Expected (the trait's own contract, bond/mod.rs): whenever the speed
/// path `loads_below_onset` says it held, its loads, dissipation and memory
/// are the full law's to the bit; a law with damage must be drawn both
/// below its onset and past it (damage > 0) for the test to mean anything.
#[test]
fn the_speed_path_is_the_full_law_to_the_bit() {
    for (law, criterion) in bond_laws_and_criteria() {
        let mut seed = 61u64;
        let (mut held, mut not_held, mut damaged) = (0, 0, 0);
        for _ in 0..4000 {
            let level = random_level(&mut seed);
            let p = random_pair(&mut seed, level);
            let m = history(&law, &criterion, &p, &mut seed, level);
            let e = evaluate(&law, &p.kinematics(), &m, &criterion);
            damaged += (e.damage > 0.0) as usize;
            if !e.fast_holds {
                not_held += 1;
                continue;
            }
            held += 1;
            let who = format!("{} / {} at {p:?} from {m:?}", tag(&law), tag(&criterion));
            assert_eq!(load_bits(&e.fast_loads), load_bits(&e.loads), "{who}");
            assert_eq!(e.fast_dissipated.to_bits(), e.dissipated.to_bits(), "{who}");
            assert_eq!(memory_bits(&e.fast_memory), memory_bits(&e.memory), "{who}");
        }
        assert!(held > 1000, "{} / {}: the speed path held {held} times", tag(&law), tag(&criterion));
        if law.damages() {
            assert!(
                damaged > 1000 && not_held > 0,
                "{} / {}: {damaged} damaged, {not_held} past the speed path",
                tag(&law),
                tag(&criterion)
            );
        }
        eprintln!(
            "speed path {} / {}: held {held}, fell back {not_held}, damaged {damaged}",
            tag(&law),
            tag(&criterion)
        );
    }
}

/// Expected: the bond loop (blocks of lanes, which run the speed path and
/// the whole block again in full when a lane went past the onset,
/// sim/bond_block.rs) gives each grain the loads of the full law to the
/// bit: a 3 × 3 bonded patch whose grains are all driven at random
/// velocities and spins (so the kinematics are prescribed), loaded from
/// nothing to past the thresholds. Each step, from the memories before
/// it, the full law (`BondLaw::loads`) at the new positions gives each
/// bond's pair load; summed on each grain as the engine does (weight 0,
/// the contacts' pair loads in pair order, then the bonds in bond order)
/// they must be the grains' forces and torques, and the full law's
/// memory the bonds' (steps where a bond breaks are left out of the load
/// comparison: the rupture pass takes its load off again).
#[test]
fn the_bond_loop_gives_the_full_laws_bits() {
    for (law, criterion) in bond_laws_and_criteria() {
        let (mut g, b) = hex_patch(3, 3);
        let mut seed = 67u64;
        for s in g.iter_mut() {
            (s.fixed_translation, s.fixed_rotation) = (true, true);
            s.velocity = Vector::new(next_uniform(&mut seed), next_uniform(&mut seed));
            s.angular_velocity = 400.0 * next_uniform(&mut seed);
        }
        let config = Config { bond_law: law, criterion, ..Config::default() };
        let mut sim = Simulation::new(config, &g, &b, &[], 1).unwrap();
        let who = format!("{} / {}", tag(&law), tag(&criterion));
        let (mut all_below, mut some_past, mut compared) = (0, 0, 0);
        for _ in 0..400 {
            let before: Vec<Memory> = (0..sim.bonds.len()).map(|n| bond_memory(&sim, n)).collect();
            let intact = sim.bonds.intact.clone();
            let events = sim.events.len();
            sim.run(1).unwrap();
            let gr = &sim.grains;
            let mut force = vec![Vector::ZERO; gr.len()];
            let mut torque = vec![0.0; gr.len()];
            for (c, &(i, j)) in sim.contacts.pairs.iter().enumerate() {
                add(&mut force, &mut torque, i as usize, j as usize, &sim.contacts.pair_load[c]);
            }
            let mut past = false;
            for n in 0..sim.bonds.len() {
                if !intact[n] {
                    continue;
                }
                let k = sim.bonds.kinematics_of(n, gr);
                let e = evaluate(&law, &k, &before[n], &criterion);
                past |= !e.fast_holds;
                if law.damages() {
                    assert_eq!(
                        memory_bits(&bond_memory(&sim, n)),
                        memory_bits(&e.memory),
                        "{who}: memory of bond {n} at step {}",
                        sim.step
                    );
                }
                let (i, j) = (sim.bonds.i[n] as usize, sim.bonds.j[n] as usize);
                add(&mut force, &mut torque, i, j, &bond_pair_load(&k, &e.loads, gr.position[i], gr.position[j]));
            }
            if sim.events.len() > events {
                continue;
            }
            compared += 1;
            (all_below, some_past) = (all_below + !past as usize, some_past + past as usize);
            for k in 0..gr.len() {
                // == on values: a sum 0 + (−0) is +0 in one order of zeros and −0 in another.
                assert!(
                    gr.force[k] == force[k] && gr.torque[k] == torque[k],
                    "{who}: grain slot {k} at step {}: {:?}, {} against the full law's {:?}, {}",
                    sim.step,
                    gr.force[k],
                    gr.torque[k],
                    force[k],
                    torque[k]
                );
            }
        }
        assert!(
            !sim.events.is_empty() && compared > 200,
            "{who}: {} ruptures, {compared} steps compared",
            sim.events.len()
        );
        if law.damages() {
            assert!(
                all_below > 10 && some_past > 10,
                "{who}: {all_below} steps with every bond below its onset, {some_past} past it"
            );
        }
        eprintln!(
            "bond loop {who}: {compared} steps compared ({all_below} all on the speed path), {} ruptures",
            sim.events.len()
        );
    }
}

/// Adds a pair load to its grains as the engine does (`+F` on i, `−F` on j).
fn add(force: &mut [Vector], torque: &mut [f64], i: usize, j: usize, q: &PairLoad) {
    force[i] += q.force_i;
    force[j] -= q.force_i;
    torque[i] += q.torque_i;
    torque[j] += q.torque_j;
}

// ------------------------------------------------------------- restart

/// Every bit of a run's state that goes on: grains, platens, the bonds'
/// memory and state, the contacts' memory, the ledger.
fn state_bits(sim: &Simulation) -> Vec<u64> {
    let g = &sim.grains;
    let mut v = Vec::new();
    for k in 0..g.len() {
        v.extend(
            [
                g.position[k].x,
                g.position[k].y,
                g.angle[k],
                g.velocity[k].x,
                g.velocity[k].y,
                g.angular_velocity[k],
                g.force[k].x,
                g.force[k].y,
                g.torque[k],
            ]
            .map(f64::to_bits),
        );
    }
    for p in &sim.platens {
        v.extend([p.point.x, p.point.y, p.force.x, p.force.y].map(f64::to_bits));
    }
    for n in 0..sim.bonds.len() {
        v.extend(memory_bits(&bond_memory(sim, n)).bytes().map(u64::from));
        v.push(sim.bonds.intact[n] as u64);
    }
    for m in sim.contacts.memory.iter().chain(&sim.platen_contacts.list.memory) {
        v.extend([m.spring, m.sliding_velocity, m.friction].map(f64::to_bits));
    }
    let e = sim.energy();
    v.extend(
        [e.kinetic, e.elastic_bonds, e.friction, e.damping, e.bond_damage, e.rupture, e.balance_error]
            .map(f64::to_bits),
    );
    v
}

/// Expected: a run saved in the middle of its loading path and restored
/// (`save_state`, `from_state`) goes on bitwise as the run that did not
/// stop (ARCHITECTURE.md, restart): for every bond law, criterion and
/// contact law, a 3 × 3 bonded patch crushed between platens at 0.1 m/s
/// with local damping 0.3, saved at step 2 237 (not a multiple of the
/// 256-step energy check) and run to 4 000. Mid-path at the restart: bonds
/// loaded (up to 2–10 kN), a damaging law's bonds partly damaged (D up to
/// 0.3–0.7), the platen contacts holding their memory; by the end the
/// brittle bonds have broken (5 to 12 of 16). The
/// comparison covers grains, platens, bonds' memory, contacts' memory,
/// events and the energy ledger.
#[test]
fn a_restart_in_the_middle_of_a_loading_path_goes_on_bitwise() {
    let (g, b) = hex_patch(3, 3);
    let (first, total) = (2237, 4000);
    for (law, criterion) in bond_laws_and_criteria() {
        for contact in contact_laws() {
            let who = format!("{} / {} / {}", tag(&law), tag(&criterion), tag(&contact));
            let config =
                Config { bond_law: law, criterion, contact_law: contact, local_damping: 0.3, ..Config::default() };
            let make = || Simulation::new(config.clone(), &g, &b, &platens_around(&g, 0.1), 1).unwrap();
            let mut straight = make();
            straight.run(total).unwrap();
            let mut part = make();
            part.run(first).unwrap();
            let memories = part.platen_contacts.list.memory.iter().filter(|m| **m != ContactMemory::default()).count();
            assert!(memories > 0, "{who}: platen contacts hold memory at the restart");
            let loaded = part.bond_loads().iter().filter(|l| l.normal_force.abs() > 100.0).count();
            assert!(loaded > 0, "{who}: bonds loaded at the restart");
            let softening =
                part.bond_damage().iter().zip(&part.bonds.intact).filter(|(&d, &ok)| ok && d > 0.0 && d < 1.0).count();
            assert!(!law.damages() || softening > 0, "{who}: bonds partly damaged at the restart");
            let saved = part.save_state();
            drop(part);
            let mut restored = Simulation::from_state(&saved, 1).unwrap();
            restored.run(total - first).unwrap();
            assert!(
                law.damages() || !straight.events.is_empty(),
                "{who}: ruptures ({}) happened",
                straight.events.len()
            );
            assert!(state_bits(&straight) == state_bits(&restored), "{who}: the restored run differs");
            assert_eq!(straight.events, restored.events, "{who}");
            assert_eq!(straight.energy(), restored.energy(), "{who}: the whole ledger");
            eprintln!("restart {who}: {loaded} bonds loaded, {softening} softening, {memories} platen contacts with memory at the restart; {} ruptures, {:.2e} J of friction", straight.events.len(), straight.energy().friction);
        }
    }
}
