//! Grain state: an array per field, indexed by storage slot, with a stable id
//! per grain (`id[slot]`) that outputs and bonds refer to.

use crate::error::{Error, Result};
use crate::math::{disc_inertia, disc_mass, AngVector, Rotation, Vector};

/// 1/I of a disc of mass `mass` (kg) and radius `radius` (m) whose rotation
/// is free, 0 when it is driven (1/(kg·m²)).
#[inline(always)]
pub fn inverse_inertia(rotates: bool, mass: f64, radius: f64) -> f64 {
    if rotates {
        1.0 / disc_inertia(mass, radius)
    } else {
        0.0
    }
}

/// What a grain's mass and inertia are computed from (slices of `Grains`;
/// `Grains::masses`, or built field by field beside mutable borrows of the
/// other arrays).
pub struct Masses<'a> {
    pub inv_mass: &'a [f64],
    pub rotates: &'a [bool],
    pub radius: &'a [f64],
    pub material: &'a [u16],
    pub density: &'a [f64],
    pub length: f64,
}

impl Masses<'_> {
    /// The grains of slots o..o+n.
    #[inline(always)]
    pub fn range(&self, o: usize, n: usize) -> Masses<'_> {
        assert!(!self.density.is_empty(), "grains without materials");
        let r = o..o + n;
        Masses {
            inv_mass: &self.inv_mass[r.clone()],
            rotates: &self.rotates[r.clone()],
            radius: &self.radius[r.clone()],
            material: &self.material[r],
            density: self.density,
            length: self.length,
        }
    }
    /// m of grain k (kg).
    #[inline(always)]
    pub fn mass(&self, k: usize) -> f64 {
        // Material indices are checked when the grains are built; the `min`
        // (not a bounds check that could panic) keeps the loop straight.
        let material = (self.material[k] as usize).min(self.density.len() - 1);
        disc_mass(self.density[material], self.radius[k], self.length)
    }
    /// 1/I of grain k, 0 when its rotation is driven (1/(kg·m²)).
    #[inline(always)]
    pub fn inverse_inertia(&self, k: usize) -> f64 {
        inverse_inertia(self.rotates[k], self.mass(k), self.radius[k])
    }
}

/// What the user gives to create one grain.
#[derive(Clone, Debug)]
pub struct GrainSpec {
    /// Stable id, unique (any u64).
    pub id: u64,
    /// Centre (m).
    pub position: Vector,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Index into the material table.
    pub material: usize,
    /// Initial velocity (m/s).
    pub velocity: Vector,
    /// Initial angular velocity (rad/s).
    pub angular_velocity: AngVector,
    /// Translation driven (velocity prescribed, not integrated from forces).
    pub fixed_translation: bool,
    /// Rotation driven (angular velocity prescribed).
    pub fixed_rotation: bool,
}

impl GrainSpec {
    pub fn new(id: u64, position: Vector, radius: f64) -> Self {
        GrainSpec {
            id,
            position,
            radius,
            material: 0,
            velocity: Vector::ZERO,
            angular_velocity: 0.0,
            fixed_translation: false,
            fixed_rotation: false,
        }
    }
}

/// All grains, one array per field (structure of arrays).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Grains {
    pub id: Vec<u64>,
    /// Centre (m).
    pub position: Vec<Vector>,
    /// Velocity (m/s).
    pub velocity: Vec<Vector>,
    /// Rotation since the reference state (rad).
    pub angle: Vec<AngVector>,
    /// cos θ and sin θ of `angle`, refreshed after each drift.
    pub rotation: Vec<Rotation>,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vec<AngVector>,
    /// Force summed this step (N).
    pub force: Vec<Vector>,
    /// Torque summed this step (N·m).
    pub torque: Vec<AngVector>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Centre in the reference state, when the bonds were made (m): the bond
    /// axes of Eq. (1) are read from it.
    pub reference_position: Vec<Vector>,
    /// 1/m, 0 for a grain whose translation is driven (1/kg).
    pub inv_mass: Vec<f64>,
    /// Whether the rotation is free (integrated from torques); false when
    /// driven. 1/I is computed from the radius when needed.
    pub rotates: Vec<bool>,
    /// Material index.
    pub material: Vec<u16>,
    /// Density of each material (kg/m³): masses are computed, not stored.
    pub density: Vec<f64>,
    /// Out-of-plane length L (m).
    pub length: f64,
}

impl Grains {
    /// Builds the arrays, checking every value; mass and inertia from the
    /// material density and the out-of-plane length (MODEL.md §1).
    pub fn from_specs(specs: &[GrainSpec], densities: &[f64], length: f64) -> Result<Self> {
        use crate::config::{bounds, shown, within};
        if !(length > 0.0 && length.is_finite()) {
            return Err(Error::invalid("length", length, "a finite out-of-plane length > 0 (m)"));
        }
        let n = specs.len();
        if n > u32::MAX as usize {
            return Err(Error::invalid(
                "grains",
                format!("{n} grains"),
                format!("at most {} (slots are 32-bit)", u32::MAX),
            ));
        }
        if let Some(k) = densities.iter().position(|&d| !within(d, bounds::DENSITY)) {
            let (d0, d1) = bounds::DENSITY;
            return Err(Error::invalid(
                format!("materials[{k}].density"),
                shown(densities[k]),
                format!("a finite density from {d0:e} to {d1:e} (kg/m³)"),
            ));
        }
        let mut g = Grains { density: densities.to_vec(), length, ..Grains::default() };
        g.reserve_exact(n);
        let mut seen = std::collections::HashSet::with_capacity(n);
        for s in specs {
            let who = || format!("grain id {}", s.id); // only for an error: one format per grain costs 0.1 s a million
            if !seen.insert(s.id) {
                return Err(Error::invalid("grain id", s.id, "ids unique among grains"));
            }
            if !within(s.radius, bounds::LENGTH) {
                let (r0, r1) = bounds::LENGTH;
                return Err(Error::invalid(
                    format!("radius of {}", who()),
                    shown(s.radius),
                    format!("a finite radius > 0 (m), from {r0:e} to {r1:e}"),
                ));
            }
            if !s.position.is_finite() {
                return Err(Error::invalid(
                    format!("position of {}", who()),
                    format!("({}, {})", s.position.x, s.position.y),
                    "finite coordinates (m)",
                ));
            }
            if !(s.position.x.abs() <= bounds::COORDINATE && s.position.y.abs() <= bounds::COORDINATE) {
                return Err(Error::invalid(
                    format!("position of {}", who()),
                    format!("({}, {})", shown(s.position.x), shown(s.position.y)),
                    format!("coordinates within ±{:e} m", bounds::COORDINATE),
                ));
            }
            if !s.velocity.is_finite() || !s.angular_velocity.is_finite() {
                return Err(Error::invalid(
                    format!("velocity of {}", who()),
                    format!("{:?}", s.velocity),
                    "finite values",
                ));
            }
            if s.material >= densities.len() {
                return Err(Error::invalid(
                    format!("material of {}", who()),
                    s.material,
                    format!("an index below the number of materials ({})", densities.len()),
                ));
            }
            let m = disc_mass(densities[s.material], s.radius, length);
            g.reference_position.push(s.position);
            g.id.push(s.id);
            g.position.push(s.position);
            g.velocity.push(s.velocity);
            g.angle.push(0.0);
            g.rotation.push(Rotation::from_angle(0.0));
            g.angular_velocity.push(s.angular_velocity);
            g.force.push(Vector::ZERO);
            g.torque.push(0.0);
            g.radius.push(s.radius);
            g.inv_mass.push(if s.fixed_translation { 0.0 } else { 1.0 / m });
            g.rotates.push(!s.fixed_rotation);
            g.material.push(s.material as u16);
        }
        Ok(g)
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Room for `n` more grains in every array, and no more.
    fn reserve_exact(&mut self, n: usize) {
        self.id.reserve_exact(n);
        self.position.reserve_exact(n);
        self.velocity.reserve_exact(n);
        self.angle.reserve_exact(n);
        self.rotation.reserve_exact(n);
        self.angular_velocity.reserve_exact(n);
        self.force.reserve_exact(n);
        self.torque.reserve_exact(n);
        self.radius.reserve_exact(n);
        self.reference_position.reserve_exact(n);
        self.inv_mass.reserve_exact(n);
        self.rotates.reserve_exact(n);
        self.material.reserve_exact(n);
    }

    /// Sets grain `k`'s angle θ (rad) and, with it, its rotation (cos θ,
    /// sin θ): the two must agree (the step carries both).
    pub fn set_angle(&mut self, k: usize, theta: AngVector) {
        self.angle[k] = theta;
        self.rotation[k] = Rotation::from_angle(theta);
    }

    /// What masses and inertias are computed from.
    pub fn masses(&self) -> Masses<'_> {
        Masses {
            inv_mass: &self.inv_mass,
            rotates: &self.rotates,
            radius: &self.radius,
            material: &self.material,
            density: &self.density,
            length: self.length,
        }
    }

    /// Mass of grain `k` (kg), from its material and radius (MODEL.md §1).
    #[inline]
    pub fn mass(&self, k: usize) -> f64 {
        self.masses().mass(k)
    }

    /// Moment of inertia of grain `k` about its centre (kg·m²).
    #[inline]
    pub fn inertia(&self, k: usize) -> f64 {
        disc_inertia(self.mass(k), self.radius[k])
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Kinetic energy, translation and rotation, of the grains that move
    /// freely (J). Driven degrees of freedom carry no kinetic energy of the
    /// system: their motion is imposed from outside.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for k in 0..self.len() {
            if self.inv_mass[k] > 0.0 {
                e += 0.5 * self.mass(k) * self.velocity[k].norm2();
            }
            if self.rotates[k] {
                e += 0.5 * self.inertia(k) * self.angular_velocity[k] * self.angular_velocity[k];
            }
        }
        e
    }

    /// Total linear momentum (kg·m/s) of all grains.
    pub fn momentum(&self) -> Vector {
        let mut p = Vector::ZERO;
        for k in 0..self.len() {
            p += self.velocity[k] * self.mass(k);
        }
        p
    }

    /// Total angular momentum about the origin (kg·m²/s): Σ m x × v + I ω.
    pub fn angular_momentum(&self) -> f64 {
        let mut l = 0.0;
        for k in 0..self.len() {
            l += self.mass(k) * self.position[k].cross(self.velocity[k]) + self.inertia(k) * self.angular_velocity[k];
        }
        l
    }

    /// The slot of the grain with this id, if any (O(N); for set-up, not the loop).
    pub fn slot_of(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }
}
