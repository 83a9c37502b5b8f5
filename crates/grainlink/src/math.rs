//! Everything that knows the number of dimensions lives here: the vector type,
//! the angular quantities and the inertia of a grain. A 3D engine would swap
//! this module (vector of 3, angular velocity as a vector, inertia tensor).
//!
//! f64 everywhere; no fast-math.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A 2D vector (m, m/s, N, … depending on what it holds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

/// The number of space dimensions of this build.
pub const DIM: usize = 2;

/// A vector of space (m, m/s, N, … depending on what it holds): the name every
/// other module uses, so that a 3D build swaps only this module (rapier's and
/// parry's alias).
pub type Vector = Vec2;

/// An angular quantity — angle, angular velocity, torque, moment — about the
/// out-of-plane axis (rad, rad/s, N·m): a scalar in 2D, a vector in 3D.
pub type AngVector = f64;

/// A grain's moment of inertia (kg·m²): a scalar in 2D (about the axis), a
/// tensor in 3D.
pub type AngularInertia = f64;

impl Vec2 {
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    /// Unit vector at angle `a` (rad) from the x axis.
    #[inline]
    pub fn from_angle(a: f64) -> Self {
        let (s, c) = a.sin_cos();
        Vec2 { x: c, y: s }
    }
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z component of the cross product self × o.
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// The vector turned by +90°.
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2 { x: -self.y, y: self.x }
    }
    #[inline]
    pub fn norm(self) -> f64 {
        (self.x * self.x + self.y * self.y).sqrt()
    }
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    /// Rotated by angle `a` (rad).
    #[inline]
    pub fn rotated(self, a: f64) -> Vec2 {
        let (s, c) = a.sin_cos();
        Vec2 { x: c * self.x - s * self.y, y: s * self.x + c * self.y }
    }
    /// Direction angle (rad) in (-π, π].
    #[inline]
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }
}

/// The largest turn per step (rad) that `Rotation::turned` makes by its series.
pub const SERIES_TURN: f64 = 1e-2;

/// An orientation as its cosine and sine, to turn body-frame vectors without
/// evaluating trigonometric functions per bond. A grain's is carried from
/// step to step by `turned` (no `sin`/`cos` per grain either): it stays
/// (cos θ, sin θ) of the grain's angle θ to rounding (~1e-16 a step, unit
/// length restored each step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rotation {
    pub cos: f64,
    pub sin: f64,
}

impl Rotation {
    #[inline]
    pub fn from_angle(a: AngVector) -> Self {
        let (sin, cos) = a.sin_cos();
        Rotation { cos, sin }
    }
    /// This rotation turned further by the angle `d` (rad): composed with
    /// (cos d, sin d), the two by their series for |d| ≤ `SERIES_TURN`
    /// (`turned_by_series`), by `sin_cos` beyond; then scaled back to unit
    /// length by one Newton step for 1/|r|.
    #[inline]
    pub fn turned(self, d: AngVector) -> Self {
        if d.abs() <= SERIES_TURN {
            self.turned_by_series(d)
        } else {
            let (s, c) = d.sin_cos();
            self.composed(s, c)
        }
    }
    /// `turned` for |d| ≤ `SERIES_TURN`: sin d and cos d by their series
    /// (the first term left out is below 2e-16 d). Straight-line code, for
    /// vector loops.
    #[inline(always)]
    pub fn turned_by_series(self, d: AngVector) -> Self {
        // Multiplications by the reciprocals (a division each would cost more than the rest).
        const S3: f64 = 1.0 / 6.0;
        const S5: f64 = 1.0 / 20.0;
        const C2: f64 = 0.5;
        const C4: f64 = 1.0 / 12.0;
        const C6: f64 = 1.0 / 30.0;
        let d2 = d * d;
        self.composed(d * (1.0 - d2 * S3 * (1.0 - d2 * S5)), 1.0 - d2 * C2 * (1.0 - d2 * C4 * (1.0 - d2 * C6)))
    }
    /// Composed with the turn (cos d, sin d) = (c, s), then one Newton step towards unit length.
    #[inline(always)]
    fn composed(self, s: f64, c: f64) -> Self {
        let (cos, sin) = (self.cos * c - self.sin * s, self.sin * c + self.cos * s);
        let k = 1.5 - 0.5 * (cos * cos + sin * sin);
        Rotation { cos: cos * k, sin: sin * k }
    }
    /// The body-frame vector `v` turned by this rotation.
    #[inline]
    pub fn apply(self, v: Vec2) -> Vec2 {
        Vec2 { x: self.cos * v.x - self.sin * v.y, y: self.sin * v.x + self.cos * v.y }
    }
}

/// Velocity of a material point at lever arm `r` from the centre of a body
/// turning at `omega` (rad/s): ω e_z × r.
#[inline]
pub fn spin_velocity(omega: AngVector, r: Vec2) -> Vec2 {
    r.perp() * omega
}

/// Mass of a disc standing for a cylinder of length `length` (MODEL.md §1):
/// m = ρ π R² L (kg).
#[inline]
pub fn disc_mass(density: f64, radius: f64, length: f64) -> f64 {
    density * std::f64::consts::PI * radius * radius * length
}

/// Moment of inertia of a full disc about its axis (MODEL.md §1): I = m R² / 2 (kg·m²).
#[inline]
pub fn disc_inertia(mass: f64, radius: f64) -> f64 {
    0.5 * mass * radius * radius
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2 { x: self.x + o.x, y: self.y + o.y }
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2 { x: self.x - o.x, y: self.y - o.y }
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2 { x: -self.x, y: -self.y }
    }
}
impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, s: f64) -> Vec2 {
        Vec2 { x: self.x * s, y: self.y * s }
    }
}
impl AddAssign for Vec2 {
    #[inline]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl SubAssign for Vec2 {
    #[inline]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn cross_of_perp_is_norm_squared() {
        let a = Vec2::new(0.3, -1.2);
        assert!((a.cross(a.perp()) - a.norm2()).abs() < 1e-15);
    }
    #[test]
    fn rotation_by_quarter_turn_is_perp() {
        let a = Vec2::new(0.3, -1.2);
        let r = a.rotated(std::f64::consts::FRAC_PI_2);
        assert!((r - a.perp()).norm() < 1e-15);
    }

    #[test]
    fn a_rotation_turned_step_by_step_stays_cos_and_sin_of_the_summed_angle() {
        // 10⁶ steps of 1e-4 to 9e-3 rad (both sides of the series' range)
        // and a few large ones, against (cos θ, sin θ) of the exact sum θ
        // (Kahan-compensated): within 1e-12 — the drift of the plain sum θ
        // the engine keeps beside it is larger (3e-11 here).
        let (mut r, mut theta, mut carry) = (Rotation::from_angle(0.3), 0.3f64, 0.0f64);
        for k in 0..1_000_000u64 {
            let d = if k % 100_000 == 7 {
                0.7
            } else {
                1e-4 + 9e-3 * ((k * 7919 % 1000) as f64 / 1000.0) * if k % 2 == 0 { 1.0 } else { -0.9 }
            };
            r = r.turned(d);
            let y = d - carry;
            let t = theta + y;
            carry = (t - theta) - y;
            theta = t;
        }
        let exact = Rotation::from_angle(theta);
        assert!((r.cos - exact.cos).abs() < 1e-12 && (r.sin - exact.sin).abs() < 1e-12, "{r:?} vs {exact:?}");
        assert!((r.cos * r.cos + r.sin * r.sin - 1.0).abs() < 1e-15);
        assert_eq!(Rotation::from_angle(0.0).turned(0.0), Rotation::from_angle(0.0));
    }
}
