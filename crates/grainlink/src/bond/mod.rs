//! Bonds: the cohesive joints between grains (MODEL.md §1–3).
//!
//! A bond stores its reference state (the angles locating its material points
//! on each grain and the reference centre distance); its kinematics are Eq. (1)
//! and its loads come from a [`BondLaw`].

pub mod linear;
pub mod memory;
pub mod softening;

use crate::error::{Error, Result};
use crate::math::{AngVector, Rotation, Vector};
use crate::state::Grains;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use crate::loads::{BondLoads, LoadFactor, PairLoad};
pub use linear::LinearElasticBrittle;
pub use memory::{BondMemories, LawMemory};
pub use softening::{LinearSoftening, SofteningMemory};

/// The local kinematics of a bond, Eq. (1), and its frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BondKinematics {
    /// n = C_iC_j / |C_iC_j|.
    pub normal: Vector,
    /// t = n turned by +90°.
    pub tangent: Vector,
    /// d_n = |C_iC_j| − d0 (m); > 0 is opening (traction).
    pub normal_displacement: f64,
    /// d_t = I_iI_j · t (m).
    pub tangential_displacement: f64,
    /// γ = θ_i − θ_j (rad).
    pub rotation: AngVector,
    /// The bond's contact point X = (I_i + I_j)/2 (m).
    pub contact_point: Vector,
    /// I_iI_j · n (m): the gap between the material points along n.
    pub normal_gap: f64,
    /// 1 / |C_iC_j| (1/m).
    pub inv_distance: f64,
}

/// Location of the material point I_i of a bond on grain i (MODEL.md §1):
/// I_i = C_i + R_i (cos(α_ij + θ_i), sin(α_ij + θ_i)), written as the
/// body-frame axis (cos α_ij, sin α_ij) turned by the grain's rotation θ_i.
#[inline]
pub fn material_point(centre: Vector, radius: f64, axis: Vector, rotation: Rotation) -> Vector {
    centre + rotation.apply(axis) * radius
}

/// One grain's side of a bond: its centre, radius, rotation and the bond's
/// body-frame axis on it.
#[derive(Clone, Copy, Debug)]
pub struct BondEnd {
    pub centre: Vector,
    pub radius: f64,
    pub angle: AngVector,
    pub rotation: Rotation,
    pub axis: Vector,
}

impl BondEnd {
    /// The end of a bond on grain slot `k`, with the grain's cached rotation.
    ///
    /// # Safety
    /// `k` is below the length of every slice of `g`.
    #[inline(always)]
    pub unsafe fn at(g: Poses<'_>, k: usize, axis: Vector) -> Self {
        BondEnd {
            centre: *g.position.get_unchecked(k),
            radius: *g.radius.get_unchecked(k),
            angle: *g.angle.get_unchecked(k),
            rotation: *g.rotation.get_unchecked(k),
            axis,
        }
    }
}

/// Bond kinematics, Eq. (1): d_n = |C_iC_j| − d0, d_t = I_iI_j · t, γ = θ_i − θ_j.
#[inline]
pub fn bond_kinematics(i: &BondEnd, j: &BondEnd, reference_distance: f64) -> BondKinematics {
    let (ci, cj, thi, thj) = (i.centre, j.centre, i.angle, j.angle);
    let cij = cj - ci;
    let dist = cij.norm();
    let inv_distance = 1.0 / dist;
    let normal = cij * inv_distance;
    let tangent = normal.perp();
    let ii = material_point(ci, i.radius, i.axis, i.rotation);
    let ij = material_point(cj, j.radius, j.axis, j.rotation);
    BondKinematics {
        normal,
        tangent,
        normal_displacement: dist - reference_distance,
        tangential_displacement: (ij - ii).dot(tangent),
        rotation: thi - thj,
        contact_point: (ii + ij) * 0.5,
        normal_gap: (ij - ii).dot(normal),
        inv_distance,
    }
}

/// The part of a bond's loads that is not the gradient of its elastic
/// energy E(d_n, d_t, γ), as a pair load G (force on i, −force on j,
/// torques): the loads act at X, off the line of centres, so their power
/// P = F_i·(v_i − v_j) + τ_i ω_i + τ_j ω_j is not −dE/dt but
/// P + dE/dt = G·V = f_n (ω_j − ω_i) n × (X − C_i) + f_t (I_iI_j·n)(ω̄ − φ̇),
/// ω̄ = (ω_i + ω_j)/2, φ̇ = (v_j − v_i)·t / |C_iC_j| the turn of the line of
/// centres. Third order in the deformation (zero at the reference), it is
/// the work the bonds do that no elastic energy accounts for, booked to
/// the ledger (`Ledger::bond_work`); it grows with the relative rotation
/// rate (a compressed bond between grains spinning at 10³ rad/s).
#[inline(always)]
pub fn nonpotential_load(k: &BondKinematics, loads: &BondLoads, ci: Vector) -> PairLoad {
    let arm = k.normal.cross(k.contact_point - ci);
    let shear = 0.5 * loads.tangential_force * k.normal_gap;
    PairLoad {
        force_i: k.tangent * (loads.tangential_force * k.normal_gap * k.inv_distance),
        torque_i: shear - loads.normal_force * arm,
        torque_j: shear + loads.normal_force * arm,
    }
}

/// Loads of a bond on its grains (MODEL.md §3): F_i = f_n n + f_t t at X,
/// torque_i = (X − C_i) × F_i − M_γ, torque_j = (X − C_j) × (−F_i) + M_γ.
/// Linear and angular momentum are kept exactly.
#[inline]
pub fn bond_pair_load(k: &BondKinematics, loads: &BondLoads, ci: Vector, cj: Vector) -> PairLoad {
    let f = k.normal * loads.normal_force + k.tangent * loads.tangential_force;
    PairLoad {
        force_i: f,
        torque_i: (k.contact_point - ci).cross(f) - loads.moment,
        torque_j: (k.contact_point - cj).cross(-f) + loads.moment,
    }
}

/// A bond law: the loads (f_n, f_t, M_γ) = ψ(d_n, d_t, γ) of Eq. (2), what
/// a law's author writes. A law is a function of the bond's kinematics and
/// its own memory (`Memory`, its own type); a law with damage reads the
/// load factor of the rupture criterion to know where damage starts. The
/// bond loop's speed paths are beside it (`BondLawSpeedPaths`), with defaults.
pub trait BondLaw: Sync + Send {
    /// What the law remembers of each bond from step to step (`()` when
    /// nothing: no memory is stored, nor written to restart files).
    type Memory: LawMemory;
    /// Whether the law has damage (memory and dissipation to keep); the
    /// brittle law has none and its loop skips that bookkeeping.
    const DAMAGES: bool = false;
    /// Loads carried by an intact bond, and the energy dissipated this step
    /// by damage (J); `s` the criterion's load factor (`LoadFactor`).
    fn loads<S: LoadFactor + ?Sized>(&self, k: &BondKinematics, memory: &mut Self::Memory, s: &S) -> (BondLoads, f64);
    /// Elastic energy the bond holds (J).
    fn elastic_energy(&self, k: &BondKinematics, memory: &Self::Memory) -> f64;
    /// Whether the bond breaks now, given its memory and the criterion's ζ
    /// of its loads: the brittle law at ζ ≥ 0, a softening law once fully damaged.
    fn fails(&self, memory: &Self::Memory, zeta: f64) -> bool;
    /// The damage D in [0, 1] of a bond of this memory (the fraction of its
    /// stiffness lost, for outputs); 0 for a law without damage.
    fn damage(&self, _memory: &Self::Memory) -> f64 {
        0.0
    }
    /// Checks a memory read from a restart file: `Err(what was expected)`.
    fn check_memory(&self, _memory: &Self::Memory) -> std::result::Result<(), &'static str> {
        Ok(())
    }
    /// Largest translational stiffness (N/m), for the stability limit.
    fn max_stiffness(&self) -> f64;
    /// Rotational stiffness (N·m/rad), for the stability limit.
    fn rotational_stiffness(&self) -> f64;
    /// Tangential stiffness (N/m), for the stability limit.
    fn tangential_stiffness(&self) -> f64;
    /// The stiffness of an undamaged bond along each pure path of Eq. (4):
    /// what the doublet laboratory measures and steps by.
    fn elastic_stiffness(&self) -> ElasticStiffness;
    /// Checks the parameters.
    fn validate(&self) -> Result<()>;
}

/// The speed paths of a bond law, which the bond loop (sim/bond_block.rs)
/// runs: each has a default from `BondLaw`'s methods, so a law's author
/// writes `impl BondLawSpeedPaths for MyLaw {}` and overrides only what
/// profiling asks for (the contract tests check the bits are the same).
pub trait BondLawSpeedPaths: BondLaw {
    /// `loads` by a shorter way that holds while a bond stays below the
    /// onset of damage, and whether it held: if so, the same values and
    /// memory as `loads` to the bit; if not, they are not to be used (the
    /// bond loop then runs `loads`). The default is `loads`, which always holds.
    #[inline]
    fn loads_below_onset<S: LoadFactor + ?Sized>(
        &self,
        k: &BondKinematics,
        memory: &mut Self::Memory,
        s: &S,
    ) -> (BondLoads, f64, bool) {
        let (loads, dissipated) = self.loads(k, memory, s);
        (loads, dissipated, true)
    }
}

/// A bond's stiffness at the reference state along each pure path (SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ElasticStiffness {
    /// Ψ_n in traction, d_n > 0 (N/m).
    pub tensile: f64,
    /// Ψ_n in compression, d_n < 0 (N/m).
    pub compressive: f64,
    /// Ψ_t (N/m).
    pub shear: f64,
    /// Ψ_γ (N·m/rad).
    pub rotational: f64,
}

/// The built-in bond laws, chosen by `type` in a material or scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum BondLawKind {
    /// The paper's linear, diagonal, elastic-brittle law, Eq. (4).
    LinearElasticBrittle(LinearElasticBrittle),
    /// Eq. (4) up to the criterion, then linear softening to zero over a fracture energy.
    LinearSoftening(LinearSoftening),
}

impl Default for BondLawKind {
    fn default() -> Self {
        BondLawKind::LinearElasticBrittle(LinearElasticBrittle::default())
    }
}

macro_rules! each_bond_law {
    ($self:expr, $l:ident => $e:expr) => {
        match $self {
            BondLawKind::LinearElasticBrittle($l) => $e,
            BondLawKind::LinearSoftening($l) => $e,
        }
    };
}

fn damages<B: BondLaw>(_: &B) -> bool {
    B::DAMAGES
}

/// Bond `b`'s memory under law `B` (the column bound to its type).
#[inline]
fn memory_of<B: BondLaw>(_: &B, memories: &BondMemories, b: usize) -> B::Memory {
    memories.of::<B::Memory>()[b]
}

/// Binds the column to `B`'s memory and checks each memory (a restart file's).
fn bind_memory<B: BondLaw>(law: &B, memories: &mut BondMemories, n: usize) -> Result<()> {
    memories.bind::<B::Memory>(n)?;
    for (k, m) in memories.of::<B::Memory>().iter().enumerate() {
        if let Err(expected) = law.check_memory(m) {
            return Err(Error::invalid(format!("bonds.memory[{k}]"), format!("{m:?}"), expected));
        }
    }
    Ok(())
}

impl BondLawKind {
    /// The law's `type` tag, as in scenario files.
    pub fn name(&self) -> String {
        serde_json::to_value(self).ok().and_then(|v| v["type"].as_str().map(str::to_string)).unwrap_or_default()
    }

    /// The law of `type` `name`, with its default parameters.
    pub fn by_name(name: &str) -> Result<Self> {
        serde_json::from_value(serde_json::json!({ "type": name })).map_err(|e| {
            let expected = e.to_string();
            let expected = expected.split_once("expected ").map_or(expected.as_str(), |(_, rest)| rest);
            Error::invalid("bond law", format!("{name:?}"), expected.replace('`', ""))
        })
    }

    /// Every built-in bond law, each with its default parameters, in the
    /// order of the enum (`variants_with_defaults`: read from the enum's
    /// schema, so a variant added to the enum is listed by itself).
    pub fn all_defaults() -> Vec<Self> {
        variants_with_defaults()
    }

    /// Whether the law has damage (a memory per bond).
    pub fn damages(&self) -> bool {
        each_bond_law!(self, l => damages(l))
    }
    pub fn validate(&self) -> Result<()> {
        each_bond_law!(self, l => l.validate())
    }
    pub fn max_stiffness(&self) -> f64 {
        each_bond_law!(self, l => l.max_stiffness())
    }
    pub fn rotational_stiffness(&self) -> f64 {
        each_bond_law!(self, l => l.rotational_stiffness())
    }
    pub fn tangential_stiffness(&self) -> f64 {
        each_bond_law!(self, l => l.tangential_stiffness())
    }
    pub fn elastic_stiffness(&self) -> ElasticStiffness {
        each_bond_law!(self, l => l.elastic_stiffness())
    }
    /// Makes the bonds' memory column the law's (`BondMemories::bind`: fresh
    /// memories, or those a restart file gave, each checked).
    pub fn bind_memory(&self, bonds: &mut Bonds) -> Result<()> {
        let n = bonds.len();
        each_bond_law!(self, l => bind_memory(l, &mut bonds.memory, n))
    }
    /// The elastic energy of bond `b` of these kinematics (J, before any stiffness factor).
    pub fn elastic_energy(&self, k: &BondKinematics, bonds: &Bonds, b: usize) -> f64 {
        each_bond_law!(self, l => l.elastic_energy(k, &memory_of(l, &bonds.memory, b)))
    }
    /// The damage D of bond `b` (0 for a law without damage).
    pub fn damage(&self, bonds: &Bonds, b: usize) -> f64 {
        each_bond_law!(self, l => l.damage(&memory_of(l, &bonds.memory, b)))
    }
    /// The loads of bond `b` of these kinematics and its memory (the memory is not
    /// changed: laws give the same loads again on the memory they updated).
    pub fn loads_now(&self, k: &BondKinematics, bonds: &Bonds, b: usize, s: &dyn LoadFactor) -> BondLoads {
        each_bond_law!(self, l => l.loads(k, &mut memory_of(l, &bonds.memory, b), s).0)
    }
}

/// Every variant of a family of laws tagged by `type` (`BondLawKind`,
/// `ContactLawKind`, `CriterionKind`), each with its default parameters, in
/// the order of the enum: the tags are read from the family's JSON schema
/// (the `type` constant of each branch of its `oneOf`, as the Python
/// package reads them) and each law is built by serde from `{"type": tag}`
/// (every law's struct is `#[serde(default)]`). Nothing lists the variants
/// by hand, so a law added to its enum is in the list by itself (the
/// contract tests, tests/law_contracts.rs, run over it). Panics if the
/// schema is not that of such a family, or a law has no defaults: both are
/// errors in the engine's declarations, not in any input.
pub fn variants_with_defaults<T: JsonSchema + serde::de::DeserializeOwned>() -> Vec<T> {
    let schema = schemars::schema_for!(T);
    let branches = schema.as_value()["oneOf"]
        .as_array()
        .unwrap_or_else(|| panic!("the schema of {} is no oneOf of tagged variants", T::schema_name()));
    branches
        .iter()
        .map(|branch| {
            let tag = branch["properties"]["type"]["const"]
                .as_str()
                .unwrap_or_else(|| panic!("a variant of {} without a `type` tag: {branch}", T::schema_name()));
            serde_json::from_value(serde_json::json!({ "type": tag }))
                .unwrap_or_else(|e| panic!("{} `{tag}` has no default parameters: {e}", T::schema_name()))
        })
        .collect()
}

/// What the user gives to create one bond; the reference state is read from
/// the grains' current positions when the bonds are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondSpec {
    pub id: u64,
    pub grain_i: u64,
    pub grain_j: u64,
}

/// All bonds, one array per field. Bonds are stored in canonical order
/// (slot_i < slot_j), sorted by (slot_i, slot_j), and keep their stable ids.
/// Their loads are not stored: `Simulation::bond_loads` computes them from
/// the state on demand.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Bonds {
    pub id: Vec<u64>,
    /// Storage slot of grain i (i < j).
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    /// d0: reference centre distance (m).
    pub reference_distance: Vec<f64>,
    pub intact: Vec<bool>,
    /// Whether the law failed under the last loads (the rupture pass breaks it).
    pub fails: Vec<bool>,
    /// Each bond's memory, of its law's own type (`BondLaw::Memory`),
    /// bound to it by the simulation (`BondLawKind::bind_memory`); written
    /// as the law's serde writes a list of them, `[]` for a law without.
    #[serde(default)]
    pub memory: BondMemories,
    /// Each bond's strength factor k (dimensionless, finite, > 0): the bond
    /// breaks where the criterion with every strength × k does
    /// (`rupture::StrengthScaled`). Empty when the bonds are uniform (the
    /// criterion's own strengths, k = 1, the default): the step then runs
    /// its code without factors, and a restart file without them is unchanged.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub strength_factor: Vec<f64>,
    /// Each bond's stiffness factor c (dimensionless, finite, > 0): its loads
    /// are c × the law's at the same displacements (`stiffness_scaled_loads`;
    /// laws whose loads are linear in their stiffnesses only, the brittle
    /// one). Empty when uniform (c = 1).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stiffness_factor: Vec<f64>,
}

/// The loads of a bond whose stiffnesses are `factor` × the law's: for a law
/// linear in its stiffnesses (Eq. (4): f_n = Ψ_n d_n, f_t = Ψ_t d_t,
/// M_γ = Ψ_γ γ, MODEL.md §3), `factor` × the law's loads at the same
/// kinematics; its elastic energy is `factor` × the law's likewise.
#[inline(always)]
pub fn stiffness_scaled_loads(loads: &BondLoads, factor: f64) -> BondLoads {
    BondLoads {
        normal_force: loads.normal_force * factor,
        tangential_force: loads.tangential_force * factor,
        moment: loads.moment * factor,
    }
}

/// The body-frame directions of a bond's material points (MODEL.md §1): the
/// bond is made in the reference state, where every grain's angle is 0, at
/// the point of the line of centres, so α_ij is the direction n0 of C_iC_j
/// then and α_ji = α_ij + π: axis_i = n0 = (C_j⁰ − C_i⁰)/d0, axis_j = −n0.
#[inline(always)]
pub fn reference_axis(reference_i: Vector, reference_j: Vector, reference_distance: f64) -> Vector {
    (reference_j - reference_i) * (1.0 / reference_distance)
}

/// What bond kinematics read of the grains: one slice per field.
#[derive(Clone, Copy)]
pub struct Poses<'a> {
    pub position: &'a [Vector],
    pub radius: &'a [f64],
    pub angle: &'a [AngVector],
    pub rotation: &'a [Rotation],
    pub reference_position: &'a [Vector],
}

impl Grains {
    /// The fields bond kinematics read.
    pub fn poses(&self) -> Poses<'_> {
        Poses {
            position: &self.position,
            radius: &self.radius,
            angle: &self.angle,
            rotation: &self.rotation,
            reference_position: &self.reference_position,
        }
    }
}

/// The ends of the bond of grain slots i and j, with the grains' cached rotations.
#[inline(always)]
pub fn bond_ends(g: &Grains, i: usize, j: usize, reference_distance: f64) -> (BondEnd, BondEnd) {
    assert!(i < g.len() && j < g.len(), "bond slots {i}, {j} beyond {} grains", g.len());
    // SAFETY: both slots were just checked, and every per-grain array has g.len() items.
    unsafe { bond_ends_unchecked(g.poses(), i, j, reference_distance) }
}

/// `bond_ends` without bounds checks, for the step's bond loop.
///
/// # Safety
/// `i` and `j` are below the length of every slice of `g`. (Bond slots
/// always are: bonds are built, restored and renumbered against their
/// grains, whose arrays all have one item per grain.)
#[inline(always)]
pub unsafe fn bond_ends_unchecked(g: Poses<'_>, i: usize, j: usize, reference_distance: f64) -> (BondEnd, BondEnd) {
    let axis = reference_axis(
        *g.reference_position.get_unchecked(i),
        *g.reference_position.get_unchecked(j),
        reference_distance,
    );
    (BondEnd::at(g, i, axis), BondEnd::at(g, j, -axis))
}

/// d0 = |C_iC_j| of the bond of id `id` between grain slots i and j, refused
/// when the grains overlap by more than half the sum of their radii.
fn checked_reference_distance(grains: &Grains, i: usize, j: usize, id: u64) -> Result<f64> {
    let d0 = (grains.position[j] - grains.position[i]).norm();
    let sum_r = grains.radius[i] + grains.radius[j];
    if !(d0 > 0.5 * sum_r) {
        return Err(Error::invalid(
            format!("reference distance of bond id {id} (grains {} and {})", grains.id[i], grains.id[j]),
            format!("{d0:e} m"),
            format!("more than half the sum of radii {sum_r:e} m: the grains overlap beyond sense"),
        ));
    }
    Ok(d0)
}

impl Bonds {
    /// Makes bonds from the grains' current (reference) state, where every
    /// grain's angle is 0 (their memory is given by the simulation, which
    /// knows the law). Lean on memory: O(M log M) with 16 bytes per bond of scratch.
    pub fn from_specs(specs: &[BondSpec], grains: &Grains) -> Result<Self> {
        let identity = grains.id.iter().enumerate().all(|(k, &id)| id == k as u64);
        let mut by_id: Vec<(u64, u32)> = Vec::new();
        if !identity {
            by_id = grains.id.iter().enumerate().map(|(k, &id)| (id, k as u32)).collect();
            by_id.sort_unstable();
        }
        let slot = |id: u64, bond: u64| -> Result<u32> {
            let found = if identity {
                (id < grains.len() as u64).then_some(id as u32)
            } else {
                by_id.binary_search_by_key(&id, |p| p.0).ok().map(|k| by_id[k].1)
            };
            found.ok_or_else(|| Error::invalid(format!("grain of bond id {bond}"), id, "the id of an existing grain"))
        };
        // (slot i, slot j, id), first sorted by id to find repeated ids.
        let mut rows: Vec<(u32, u32, u64)> = Vec::with_capacity(specs.len());
        for s in specs {
            let (a, b) = (slot(s.grain_i, s.id)?, slot(s.grain_j, s.id)?);
            if a == b {
                return Err(Error::invalid(format!("grains of bond id {}", s.id), s.grain_i, "two different grains"));
            }
            rows.push((a.min(b), a.max(b), s.id));
        }
        drop(by_id);
        rows.sort_unstable_by_key(|r| r.2);
        if let Some(w) = rows.windows(2).find(|w| w[0].2 == w[1].2) {
            return Err(Error::invalid("bond id", w[0].2, "ids unique among bonds"));
        }
        rows.sort_unstable_by_key(|r| (r.0, r.1));
        for w in rows.windows(2) {
            if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
                return Err(Error::invalid(
                    "bonds",
                    format!(
                        "ids {} and {} join the same grains {} and {}",
                        w[0].2, w[1].2, grains.id[w[0].0 as usize], grains.id[w[0].1 as usize]
                    ),
                    "at most one bond per pair of grains",
                ));
            }
        }
        let n = rows.len();
        let mut reference_distance = Vec::with_capacity(n);
        for &(i, j, id) in &rows {
            reference_distance.push(checked_reference_distance(grains, i as usize, j as usize, id)?);
        }
        Ok(Bonds {
            id: rows.iter().map(|r| r.2).collect(),
            i: rows.iter().map(|r| r.0).collect(),
            j: rows.iter().map(|r| r.1).collect(),
            reference_distance,
            intact: vec![true; n],
            fails: vec![false; n],
            memory: BondMemories::default(),
            strength_factor: Vec::new(),
            stiffness_factor: Vec::new(),
        })
    }

    /// Bonds of ids 0, 1, … joining the grain slots `i[k] < j[k]`, the pairs
    /// sorted and unique, as a generator makes them (no spec list, no
    /// scratch: 26 bytes a bond). Checked like `from_specs`.
    pub fn from_sorted_pairs(i: Vec<u32>, j: Vec<u32>, grains: &Grains) -> Result<Self> {
        let (n, m) = (grains.len(), i.len());
        if j.len() != m {
            return Err(Error::invalid("bond pairs", format!("{m} i and {} j", j.len()), "as many i as j"));
        }
        let mut reference_distance = Vec::with_capacity(m);
        for k in 0..m {
            let (a, b) = (i[k] as usize, j[k] as usize);
            if !(a < b && b < n) {
                return Err(Error::invalid(
                    format!("grains of bond {k}"),
                    format!("slots {a} and {b}"),
                    format!("slots i < j below {n}"),
                ));
            }
            if k > 0 && (i[k - 1], j[k - 1]) >= (i[k], j[k]) {
                return Err(Error::invalid(
                    format!("bond {k}"),
                    format!("({a}, {b}) after ({}, {})", i[k - 1], j[k - 1]),
                    "pairs sorted, each once",
                ));
            }
            reference_distance.push(checked_reference_distance(grains, a, b, k as u64)?);
        }
        Ok(Bonds {
            id: (0..m as u64).collect(),
            i,
            j,
            reference_distance,
            intact: vec![true; m],
            fails: vec![false; m],
            memory: BondMemories::default(),
            strength_factor: Vec::new(),
            stiffness_factor: Vec::new(),
        })
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    pub fn intact_count(&self) -> usize {
        self.intact.iter().filter(|&&b| b).count()
    }

    /// The strength factor of bond `b` (1 when the bonds are uniform).
    #[inline]
    pub fn strength_factor_of(&self, b: usize) -> f64 {
        self.strength_factor.get(b).copied().unwrap_or(1.0)
    }

    /// The stiffness factor of bond `b` (1 when the bonds are uniform).
    #[inline]
    pub fn stiffness_factor_of(&self, b: usize) -> f64 {
        self.stiffness_factor.get(b).copied().unwrap_or(1.0)
    }

    /// Checks strength or stiffness factors, one per bond (`key` names them
    /// in the error): each finite and > 0.
    pub fn check_strength_factors(&self, key: &str, factors: &[f64]) -> Result<()> {
        if !factors.is_empty() && factors.len() != self.len() {
            return Err(Error::invalid(
                key,
                format!("{} values", factors.len()),
                format!("one per bond ({}), or none", self.len()),
            ));
        }
        if let Some((k, v)) = factors.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
            return Err(Error::invalid(format!("{key}[{k}]"), v, "a finite factor > 0 (dimensionless)"));
        }
        Ok(())
    }

    /// The two ends of bond `b`, with the grains' cached rotations.
    #[inline]
    pub fn ends(&self, b: usize, g: &Grains) -> (BondEnd, BondEnd) {
        bond_ends(g, self.i[b] as usize, self.j[b] as usize, self.reference_distance[b])
    }

    /// Kinematics of bond `b` from the current grain state (as the step
    /// computes them, with the grains' rotations).
    pub fn kinematics_of(&self, b: usize, g: &Grains) -> BondKinematics {
        let (a, c) = self.ends(b, g);
        bond_kinematics(&a, &c, self.reference_distance[b])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `nonpotential_load` is what the loads' power P has beyond −dE/dt:
    /// G·V = P + dE/dt (dE/dt by central differences along the motion), for
    /// a compressed, sheared and twisted bond between grains spinning apart.
    #[test]
    fn the_nonpotential_load_is_the_power_beyond_the_energy_rate() {
        let (r, law, criterion) = (0.004, LinearElasticBrittle::default(), crate::rupture::Paraboloid::default());
        let (vi, wi, vj, wj) = (Vector::new(0.3, -0.2), 900.0, Vector::new(-0.1, 0.4), -700.0);
        let at = |h: f64| {
            let (ci, thi) = (Vector::new(0.0, 0.0) + vi * h, 0.02 + wi * h);
            let (cj, thj) = (Vector::new(2.0 * r - 2e-5, 1e-5) + vj * h, -0.015 + wj * h);
            let a = BondEnd {
                centre: ci,
                radius: r,
                angle: thi,
                rotation: Rotation::from_angle(thi),
                axis: Vector::new(1.0, 0.0),
            };
            let b = BondEnd {
                centre: cj,
                radius: r,
                angle: thj,
                rotation: Rotation::from_angle(thj),
                axis: Vector::new(-1.0, 0.0),
            };
            let k = bond_kinematics(&a, &b, 2.0 * r);
            let (loads, _) = law.loads(&k, &mut (), &criterion);
            (k, loads, ci, cj, law.elastic_energy(&k, &()))
        };
        let (k, loads, ci, cj, _) = at(0.0);
        assert!(loads.normal_force < -1e3 && loads.tangential_force.abs() > 1.0, "{loads:?}");
        let q = bond_pair_load(&k, &loads, ci, cj);
        let power = q.force_i.dot(vi - vj) + q.torque_i * wi + q.torque_j * wj;
        let h = 1e-9;
        let rate = (at(h).4 - at(-h).4) / (2.0 * h);
        let g = nonpotential_load(&k, &loads, ci);
        let nc = g.force_i.dot(vi - vj) + g.torque_i * wi + g.torque_j * wj;
        assert!(nc.abs() > 1e-3 * power.abs(), "not negligible here: {nc} of {power} W");
        assert!((nc - (power + rate)).abs() < 1e-4 * power.abs(), "G·V {nc} W, P + dE/dt {} W", power + rate);
    }

    #[test]
    fn sorted_pairs_make_the_same_bonds_as_specs_and_bad_pairs_are_refused() {
        let (specs, bond_specs) = crate::generate::hexagonal_lattice(4, 5, 0.004);
        let g = Grains::from_specs(&specs, &[2700.0], 0.06).unwrap();
        let (i, j) = crate::generate::hexagonal_lattice_pairs(4, 5);
        let a = Bonds::from_sorted_pairs(i.clone(), j.clone(), &g).unwrap();
        let b = Bonds::from_specs(&bond_specs, &g).unwrap();
        assert_eq!((&a.id, &a.i, &a.j, &a.reference_distance), (&b.id, &b.i, &b.j, &b.reference_distance));
        let err = |i: Vec<u32>, j: Vec<u32>| Bonds::from_sorted_pairs(i, j, &g).err().unwrap().to_string();
        assert!(err(vec![1, 0], vec![2, 1]).contains("sorted"));
        assert!(err(vec![2], vec![1]).contains("i < j"));
        assert!(err(vec![0], vec![99]).contains("below 20"));
    }

    #[test]
    fn a_law_is_found_by_its_type_with_its_defaults_and_an_unknown_name_is_refused_naming_the_laws() {
        for law in [
            BondLawKind::LinearElasticBrittle(LinearElasticBrittle::default()),
            BondLawKind::LinearSoftening(LinearSoftening::default()),
        ] {
            assert_eq!(BondLawKind::by_name(&law.name()).unwrap(), law);
        }
        assert_eq!(BondLawKind::default().name(), "linear_elastic_brittle");
        assert_eq!(
            BondLawKind::all_defaults(),
            [
                BondLawKind::LinearElasticBrittle(LinearElasticBrittle::default()),
                BondLawKind::LinearSoftening(LinearSoftening::default())
            ]
        );
        let e = BondLawKind::by_name("brittle").unwrap_err().to_string();
        assert!(
            e.contains("bond law")
                && e.contains("\"brittle\"")
                && e.contains("linear_elastic_brittle")
                && e.contains("linear_softening"),
            "{e}"
        );
    }

    #[test]
    fn reference_state_has_zero_kinematics() {
        let ci = Vector::new(0.0, 0.0);
        let cj = Vector::new(0.003, 0.004);
        let end = |c: Vector, r: f64, a: f64| BondEnd {
            centre: c,
            radius: r,
            angle: 0.0,
            rotation: Rotation::from_angle(0.0),
            axis: Vector::from_angle(a),
        };
        let k = bond_kinematics(&end(ci, 0.002, (cj - ci).angle()), &end(cj, 0.003, (ci - cj).angle()), 0.005);
        assert!(k.normal_displacement.abs() < 1e-18);
        assert!(k.tangential_displacement.abs() < 1e-18);
        assert_eq!(k.rotation, 0.0);
    }

    #[test]
    fn sliding_grain_j_along_t_gives_positive_tangential_displacement() {
        // i at origin, j at (2R, 0): t = +y; move j by +u along y (small), no rotation.
        let r = 0.004;
        let u = 1e-6;
        let end = |c: Vector, a: f64| BondEnd {
            centre: c,
            radius: r,
            angle: 0.0,
            rotation: Rotation::from_angle(0.0),
            axis: Vector::from_angle(a),
        };
        let k = bond_kinematics(&end(Vector::ZERO, 0.0), &end(Vector::new(2.0 * r, u), std::f64::consts::PI), 2.0 * r);
        // d_t = I_iI_j · t, I_j ≈ (r, u), I_i = (r, 0), t ≈ (−u/2r, 1)
        assert!((k.tangential_displacement - u).abs() < 1e-3 * u);
    }
}
