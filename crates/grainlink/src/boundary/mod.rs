//! Rigid platens: straight walls, fixed or moving at a prescribed velocity
//! (MODEL.md §5, §7). Grains touch them with the same contact law as grains.

use crate::bond::PairLoad;
use crate::contact::{ContactKinematics, ContactLoads, Contacts};
use crate::error::{Error, Result};
use crate::math::{spin_velocity, Vector};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How a platen is driven.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlatenControl {
    /// At its prescribed velocity.
    #[default]
    Velocity,
    /// A servo (as PFC's): each step the platen moves along its normal (into
    /// the sample while the force is below target) at
    /// v = gain × (target − measured compressive force), at most max_speed.
    Force {
        /// Target compressive force (N).
        target: f64,
        /// Servo gain (m/s per N).
        gain: f64,
        /// Largest speed (m/s).
        max_speed: f64,
    },
}

/// What the user gives to create a platen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlatenSpec {
    /// A point of the platen's surface (m).
    pub point: Vector,
    /// Normal pointing from the platen into the sample (normalised on creation).
    pub normal: Vector,
    /// Prescribed velocity (m/s).
    pub velocity: Vector,
    /// Material index (for friction).
    pub material: usize,
    /// Velocity or force control.
    pub control: PlatenControl,
}

/// A platen and what it measures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Platen {
    pub point: Vector,
    pub normal: Vector,
    pub velocity: Vector,
    pub material: u16,
    pub control: PlatenControl,
    /// Travel since the start (m).
    pub displacement: Vector,
    /// Force the grains exert on the platen at the last step (N): the
    /// reaction the press must supply is its opposite.
    pub force: Vector,
}

impl Platen {
    pub fn from_spec(s: &PlatenSpec, k: usize, materials: usize) -> Result<Self> {
        let n = s.normal.norm();
        let valid = n > 0.0 && n.is_finite() && s.point.is_finite() && s.velocity.is_finite();
        if !valid {
            return Err(Error::invalid(
                format!("platen {k}"),
                format!("{s:?}"),
                "finite point and velocity and a non-zero normal",
            ));
        }
        if let PlatenControl::Force { target, gain, max_speed } = s.control {
            for (name, v) in [("target", target), ("gain", gain), ("max_speed", max_speed)] {
                if !v.is_finite() || (name != "target" && v <= 0.0) {
                    return Err(Error::invalid(
                        format!("platen {k} force control {name}"),
                        v,
                        "finite (gain and max_speed > 0)",
                    ));
                }
            }
        }
        if s.material >= materials {
            return Err(Error::invalid(
                format!("material of platen {k}"),
                s.material,
                format!("an index below {materials}"),
            ));
        }
        Ok(Platen {
            point: s.point,
            normal: s.normal * (1.0 / n),
            velocity: s.velocity,
            material: s.material as u16,
            control: s.control,
            displacement: Vector::ZERO,
            force: Vector::ZERO,
        })
    }

    /// Compressive force on the platen (N): the grains' push along −normal,
    /// positive when the sample is compressed.
    pub fn normal_force(&self) -> f64 {
        -self.force.dot(self.normal)
    }

    /// The servo of a force-controlled platen (PFC's): v = gain × (target −
    /// measured compressive force) along the normal (into the sample), clamped
    /// to ±max_speed (m/s).
    pub fn servo_velocity(&self) -> Option<Vector> {
        match self.control {
            PlatenControl::Velocity => None,
            PlatenControl::Force { target, gain, max_speed } => {
                let v = (gain * (target - self.normal_force())).clamp(-max_speed, max_speed);
                Some(self.normal * v)
            }
        }
    }

    /// Signed distance from the platen's surface to a point (m), positive on the sample's side.
    #[inline]
    pub fn distance(&self, p: Vector) -> f64 {
        (p - self.point).dot(self.normal)
    }
}

/// Kinematics of a grain–platen contact, with the platen as body i and the
/// grain as body j: n is the platen's normal, δ = R − distance.
#[inline]
pub fn platen_contact_kinematics(p: &Platen, c: Vector, r: f64, v: Vector, w: f64) -> ContactKinematics {
    let normal = p.normal;
    let tangent = normal.perp();
    let overlap = r - p.distance(c);
    let x = c - normal * (r - 0.5 * overlap);
    let vp = v + spin_velocity(w, x - c);
    ContactKinematics {
        normal,
        tangent,
        overlap,
        tangential_velocity: (vp - p.velocity).dot(tangent),
        contact_point: x,
        tangential_mobility: 0.0,
        contacts_per_body: 1,
    }
}

/// Force on the grain of a grain–platen contact and its torque: the grain
/// is body j, F_j = f_n n − f_t t at X.
#[inline]
pub fn platen_grain_load(k: &ContactKinematics, l: &ContactLoads, c: Vector) -> PairLoad {
    let f = k.normal * l.normal_force - k.tangent * l.tangential_force;
    PairLoad { force_i: -f, torque_i: 0.0, torque_j: (k.contact_point - c).cross(f) }
}

/// Contacts between grains and platens: a contact list (pairs of platen
/// index and grain slot, sorted), each with its memory carried over.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PlatenContacts {
    pub list: Contacts,
    #[serde(skip)]
    found: Vec<(u32, u32)>,
}

impl PlatenContacts {
    /// Finds the grains touching a platen among the `candidates` (platen,
    /// grain) pairs, sorted, and carries the memories over; returns the
    /// energy `released` by the contacts that ended (J).
    pub fn detect(
        &mut self,
        platens: &[Platen],
        candidates: &[(u32, u32)],
        position: &[Vector],
        radius: &[f64],
        released: impl Fn(&crate::contact::ContactMemory) -> f64,
    ) -> f64 {
        self.found.clear();
        for &(w, k) in candidates {
            if platens[w as usize].distance(position[k as usize]) < radius[k as usize] {
                self.found.push((w, k));
            }
        }
        self.list.update(&self.found, released)
    }
}
