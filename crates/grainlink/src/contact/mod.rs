//! Contacts between touching grains not held by an intact bond, and between
//! grains and platens (MODEL.md §5): unilateral penalty normal force and
//! Coulomb friction, in the paper's force–velocity form or as the
//! elastic–frictional (Cundall–Strack) spring with history.

pub mod cundall_strack;
pub mod viscous_coulomb;

use crate::bond::PairLoad;
use crate::error::Result;
use crate::math::Vector;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use cundall_strack::CundallStrack;
pub use viscous_coulomb::ViscousCoulomb;

/// Kinematics of a contact: body i (a grain, or a platen) and grain j.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactKinematics {
    /// Unit normal from i to j.
    pub normal: Vector,
    /// n turned by +90°.
    pub tangent: Vector,
    /// δ = R_i + R_j − |C_iC_j| (m); > 0 when the bodies overlap.
    pub overlap: f64,
    /// Sliding velocity of j relative to i at the contact point, along t (m/s).
    pub tangential_velocity: f64,
    /// The contact point (m).
    pub contact_point: Vector,
    /// Tangential velocity of the contact point of j relative to i gained
    /// per unit tangential impulse on the pair (1/kg), `tangential_mobility`;
    /// 0 when both bodies are driven.
    pub tangential_mobility: f64,
    /// The most contacts (with grains and platens) that one grain of the
    /// pair touches this step, at least 1: the contacts of a body share its
    /// mobility when their friction is resolved together
    /// (`viscous_coulomb`'s relaxation).
    pub contacts_per_body: u32,
}

/// What a contact remembers from one step to the next, carried over while
/// its pair touches and reset to zero when it parts. Each law uses its own
/// fields: the elastic–frictional law the spring, the force–velocity law
/// the sliding velocity and friction it last saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactMemory {
    /// Elongation of the tangential spring (m), Cundall–Strack.
    pub spring: f64,
    /// Sliding velocity at the last evaluation (m/s), viscous_coulomb.
    pub sliding_velocity: f64,
    /// Friction force at the last evaluation (N), viscous_coulomb.
    pub friction: f64,
}

impl ContactMemory {
    /// Whether every field is finite (a restart's check).
    pub fn is_finite(&self) -> bool {
        self.spring.is_finite() && self.sliding_velocity.is_finite() && self.friction.is_finite()
    }
}

/// The mobility of a contact along its tangent (1/kg): for each free body,
/// 1/m + r²/I with r its arm to the contact point (a disc of I = m R²/2
/// pushed at its rim: 3/m). A platen, a driven translation or rotation adds
/// nothing (its inverse mass or inertia is 0).
#[inline]
pub fn tangential_mobility(
    inv_mass_i: f64,
    inv_inertia_i: f64,
    arm_i: f64,
    inv_mass_j: f64,
    inv_inertia_j: f64,
    arm_j: f64,
) -> f64 {
    inv_mass_i + arm_i * arm_i * inv_inertia_i + inv_mass_j + arm_j * arm_j * inv_inertia_j
}

/// Loads of a contact: f_n ≥ 0 is the repulsion magnitude; f_t is the
/// friction force on body i along t (on j: −f_t t).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactLoads {
    /// Repulsion f_n ≥ 0 (N).
    pub normal_force: f64,
    /// Friction on i along t (N).
    pub tangential_force: f64,
    /// Energy dissipated by friction during this step (J).
    pub dissipated: f64,
}

/// A contact law. `memory` is the pair's own history (`ContactMemory`).
pub trait ContactLaw: Sync + Send {
    fn loads(&self, k: &ContactKinematics, friction: f64, memory: &mut ContactMemory, dt: f64) -> ContactLoads;
    /// Elastic energy stored in the contact (J).
    fn elastic_energy(&self, overlap: f64, memory: &ContactMemory) -> f64;
    /// Normal stiffness k_n (N/m).
    fn normal_stiffness(&self) -> f64;
    /// Tangential stiffness (N/m), 0 when none.
    fn tangential_stiffness(&self) -> f64;
    fn validate(&self) -> Result<()>;
}

/// Unilateral penalty normal force (MODEL.md §5): f_n = k_n δ for δ > 0, else 0.
/// Never tension.
#[inline]
pub fn penalty_normal_force(normal_stiffness: f64, overlap: f64) -> f64 {
    if overlap > 0.0 {
        normal_stiffness * overlap
    } else {
        0.0
    }
}

/// Elastic energy of the penalty spring: ½ k_n δ² for δ > 0 (J).
#[inline]
pub fn penalty_energy(normal_stiffness: f64, overlap: f64) -> f64 {
    if overlap > 0.0 {
        0.5 * normal_stiffness * overlap * overlap
    } else {
        0.0
    }
}

/// Loads of a contact on its bodies: F_i = −f_n n + f_t t at the contact
/// point X; torques (X − C) × F on each body.
#[inline]
pub fn contact_pair_load(k: &ContactKinematics, l: &ContactLoads, ci: Vector, cj: Vector) -> PairLoad {
    let f = k.normal * (-l.normal_force) + k.tangent * l.tangential_force;
    PairLoad { force_i: f, torque_i: (k.contact_point - ci).cross(f), torque_j: (k.contact_point - cj).cross(-f) }
}

/// The built-in contact laws, chosen by `type`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ContactLawKind {
    /// The paper's: penalty contact, friction as a regularised force–velocity relation.
    ViscousCoulomb(ViscousCoulomb),
    /// Penalty contact, elastic–frictional tangential spring with history (Cundall & Strack 1979).
    CundallStrack(CundallStrack),
}

impl Default for ContactLawKind {
    fn default() -> Self {
        ContactLawKind::ViscousCoulomb(ViscousCoulomb::default())
    }
}

impl ContactLawKind {
    /// Every built-in contact law, each with its default parameters, in the
    /// order of the enum (read from the enum's schema by
    /// `bond::variants_with_defaults`, so a new variant is listed by itself).
    pub fn all_defaults() -> Vec<Self> {
        crate::bond::variants_with_defaults()
    }

    pub fn as_dyn(&self) -> &dyn ContactLaw {
        match self {
            ContactLawKind::ViscousCoulomb(l) => l,
            ContactLawKind::CundallStrack(l) => l,
        }
    }
}

/// Kinematics of a contact between grains i and j (or, with `ri` the
/// distance convention of a platen, any body i): the overlap, the frame and
/// the sliding velocity of j relative to i at the contact point.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn grain_contact_kinematics(
    ci: Vector,
    ri: f64,
    vi: Vector,
    wi: f64,
    cj: Vector,
    rj: f64,
    vj: Vector,
    wj: f64,
) -> ContactKinematics {
    let cij = cj - ci;
    let d = cij.norm();
    let normal = cij * (1.0 / d);
    let tangent = normal.perp();
    let overlap = ri + rj - d;
    let x = ci + normal * (ri - 0.5 * overlap);
    let vpi = vi + crate::math::spin_velocity(wi, x - ci);
    let vpj = vj + crate::math::spin_velocity(wj, x - cj);
    ContactKinematics {
        normal,
        tangent,
        overlap,
        tangential_velocity: (vpj - vpi).dot(tangent),
        contact_point: x,
        tangential_mobility: 0.0,
        contacts_per_body: 1,
    }
}

/// Contacts between grains found this step, in canonical sorted order
/// (i < j by slot), each with its memory carried over from the step before.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Contacts {
    pub pairs: Vec<(u32, u32)>,
    pub memory: Vec<ContactMemory>,
    pub kinematics: Vec<ContactKinematics>,
    pub loads: Vec<ContactLoads>,
    pub pair_load: Vec<PairLoad>,
    /// The previous step's list, kept to carry memory over (reused buffers).
    #[serde(skip)]
    old_pairs: Vec<(u32, u32)>,
    #[serde(skip)]
    old_memory: Vec<ContactMemory>,
}

impl Contacts {
    pub fn len(&self) -> usize {
        self.pairs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
    /// Replaces the list by `found` (sorted, unique), carrying each pair's
    /// memory over when it was already in contact. Allocation-free once the
    /// buffers have grown to the largest list seen.
    /// Returns the energy `released(memory)` summed over the contacts that
    /// ended (the tangential spring they still held, J).
    pub fn update(&mut self, found: &[(u32, u32)], released: impl Fn(&ContactMemory) -> f64) -> f64 {
        let lost =
            carry_memory(found, &mut self.pairs, &mut self.memory, &mut self.old_pairs, &mut self.old_memory, released);
        let n = self.pairs.len();
        self.kinematics.resize(n, ContactKinematics::default());
        self.loads.resize(n, ContactLoads::default());
        self.pair_load.resize(n, PairLoad::default());
        lost
    }
}

/// Replaces the list `pairs` by `found` (both sorted), carrying each pair's
/// memory over when it was already there; returns the sum of `released` over
/// the memories of pairs that ended. The old buffers are reused.
pub fn carry_memory<P: Ord + Copy, M: Copy + Default>(
    found: &[P],
    pairs: &mut Vec<P>,
    memory: &mut Vec<M>,
    old_pairs: &mut Vec<P>,
    old_memory: &mut Vec<M>,
    released: impl Fn(&M) -> f64,
) -> f64 {
    std::mem::swap(pairs, old_pairs);
    std::mem::swap(memory, old_memory);
    pairs.clear();
    memory.clear();
    let mut lost = 0.0;
    let mut k = 0;
    for &p in found {
        while k < old_pairs.len() && old_pairs[k] < p {
            lost += released(&old_memory[k]);
            k += 1;
        }
        let m = if k < old_pairs.len() && old_pairs[k] == p {
            k += 1;
            old_memory[k - 1]
        } else {
            M::default()
        };
        pairs.push(p);
        memory.push(m);
    }
    for m in &old_memory[k..] {
        lost += released(m);
    }
    lost
}
