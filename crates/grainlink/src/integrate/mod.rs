//! Velocity Verlet for translation and rotation (Allen & Tildesley 1986;
//! MODEL.md §6), and the local damping of grain motion.
//!
//! A driven degree of freedom (1/m = 0 or 1/I = 0) keeps its prescribed velocity.

use crate::math::Vec2;
use crate::state::Grains;

/// Half kick of velocity Verlet: v += (dt/2) F/m, ω += (dt/2) T/I.
pub fn half_kick(g: &mut Grains, dt: f64, parallel: bool) {
    let h = 0.5 * dt;
    let (f, im, t, ii) = (&g.force, &g.inv_mass, &g.torque, &g.inv_inertia);
    crate::zip_for_each!(parallel, [g.velocity], |(k, v): (usize, &mut Vec2)| *v += f[k] * (h * im[k]));
    crate::zip_for_each!(parallel, [g.angular_velocity], |(k, w): (usize, &mut f64)| *w += t[k] * h * ii[k]);
}

/// Drift of velocity Verlet: x += dt v, θ += dt ω.
pub fn drift(g: &mut Grains, dt: f64, parallel: bool) {
    let (v, w) = (&g.velocity, &g.angular_velocity);
    crate::zip_for_each!(parallel, [g.position], |(k, x): (usize, &mut Vec2)| *x += v[k] * dt);
    crate::zip_for_each!(parallel, [g.angle], |(k, a): (usize, &mut f64)| *a += w[k] * dt);
}

/// Local non-viscous damping (Cundall 1987, as in PFC and YADE): each free
/// component of the force is reduced by α |F| in the direction of its
/// velocity, F ← F − α |F| sign(v). It vanishes at equilibrium, so it does
/// not change static stiffness. Returns the energy it removed this step (J).
pub fn local_damping(g: &mut Grains, alpha: f64, dt: f64) -> f64 {
    if alpha == 0.0 {
        return 0.0;
    }
    let mut removed = 0.0;
    for k in 0..g.len() {
        if g.inv_mass[k] > 0.0 {
            let (f, v) = (g.force[k], g.velocity[k]);
            let d = Vec2::new(damping_force(alpha, f.x, v.x), damping_force(alpha, f.y, v.y));
            g.force[k] = f - d;
            removed += d.dot(v) * dt;
        }
        if g.inv_inertia[k] > 0.0 {
            let (t, w) = (g.torque[k], g.angular_velocity[k]);
            let d = damping_force(alpha, t, w);
            g.torque[k] = t - d;
            removed += d * w * dt;
        }
    }
    removed
}

/// The local damping force of one component: α |F| sign(v) (0 when v = 0).
#[inline]
pub fn damping_force(alpha: f64, force: f64, velocity: f64) -> f64 {
    if velocity == 0.0 {
        0.0
    } else {
        (alpha * force.abs()).copysign(velocity)
    }
}
