//! Everything that knows the number of dimensions lives here: the vector type,
//! the angular quantities and the inertia of a grain. A 3D engine would swap
//! this module (vector of 3, angular velocity as a vector, inertia tensor).
//!
//! f64 everywhere; no fast-math.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A 2D vector (m, m/s, N, … depending on what it holds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

/// An angle or an angular velocity about the out-of-plane axis (rad, rad/s).
pub type Angular = f64;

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

/// An orientation as its cosine and sine, to turn body-frame vectors without
/// evaluating trigonometric functions per bond.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rotation {
    pub cos: f64,
    pub sin: f64,
}

impl Rotation {
    #[inline]
    pub fn from_angle(a: Angular) -> Self {
        let (sin, cos) = a.sin_cos();
        Rotation { cos, sin }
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
pub fn spin_velocity(omega: Angular, r: Vec2) -> Vec2 {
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
}
