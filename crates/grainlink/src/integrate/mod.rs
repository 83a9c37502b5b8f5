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
    crate::zip_for_each!(parallel, [g.velocity, g.angular_velocity], |(k, (v, w)): (usize, (&mut Vec2, &mut f64))| {
        *v += f[k] * (h * im[k]);
        *w += t[k] * h * ii[k];
    });
}

/// Half kick then drift of velocity Verlet, in one pass over the grains:
/// v += (dt/2) F/m, ω += (dt/2) T/I; x += dt v, θ += dt ω; and the cached
/// (cos θ, sin θ).
pub fn kick_drift(g: &mut Grains, dt: f64, parallel: bool) {
    let h = 0.5 * dt;
    let (f, im, t, ii) = (&g.force, &g.inv_mass, &g.torque, &g.inv_inertia);
    crate::zip_for_each!(
        parallel,
        [g.velocity, g.angular_velocity, g.position, g.angle, g.rotation],
        |(k, ((((v, w), x), a), r)): (usize, ((((&mut Vec2, &mut f64), &mut Vec2), &mut f64), &mut crate::math::Rotation))| {
            *v += f[k] * (h * im[k]);
            *w += t[k] * h * ii[k];
            *x += *v * dt;
            *a += *w * dt;
            *r = crate::math::Rotation::from_angle(*a);
        }
    );
}

/// Local non-viscous damping (Cundall 1987, as in PFC and YADE): each free
/// component of the force is reduced by α |F| in the direction of its
/// velocity, F ← F − α |F| sign(v). It vanishes at equilibrium, so it does
/// not change static stiffness. The damping loads are written to
/// `force_out` and `torque_out` (for the energy they remove).
pub fn local_damping(g: &mut Grains, alpha: f64, force_out: &mut [Vec2], torque_out: &mut [f64], parallel: bool) {
    let (im, ii, v, w) = (&g.inv_mass, &g.inv_inertia, &g.velocity, &g.angular_velocity);
    crate::zip_for_each!(parallel, [g.force, g.torque, force_out, torque_out], |(k, (((f, t), fo), to)): (usize, (((&mut Vec2, &mut f64), &mut Vec2), &mut f64))| {
        let mut d = Vec2::ZERO;
        if im[k] > 0.0 {
            d = Vec2::new(damping_force(alpha, f.x, v[k].x), damping_force(alpha, f.y, v[k].y));
            *f -= d;
        }
        let mut dt = 0.0;
        if ii[k] > 0.0 {
            dt = damping_force(alpha, *t, w[k]);
            *t -= dt;
        }
        *fo = d;
        *to = dt;
    });
}

/// Energy the damping removed over one velocity Verlet step (J): the work of
/// the damping loads as the kicks apply it, (dt/4) Σ (d_n + d_{n+1})·(v_n + v_{n+1})
/// (exact for the kinetic energy of the scheme: m Δv = (dt/2)(F_n + F_{n+1})).
/// Summed by fixed chunks, so the bits do not depend on the threads.
#[allow(clippy::too_many_arguments)]
pub fn damping_work(dt: f64, d_old: &[Vec2], t_old: &[f64], d_new: &[Vec2], t_new: &[f64], v_old: &[Vec2], w_old: &[f64], v_new: &[Vec2], w_new: &[f64], partial: &mut Vec<f64>, parallel: bool) -> f64 {
    let n = d_old.len();
    let chunks = n.div_ceil(crate::par::CHUNK);
    partial.resize(chunks, 0.0);
    let sum = |c: usize| {
        let (a, b) = (c * crate::par::CHUNK, ((c + 1) * crate::par::CHUNK).min(n));
        let mut e = 0.0;
        for k in a..b {
            e += (d_old[k] + d_new[k]).dot(v_old[k] + v_new[k]) + (t_old[k] + t_new[k]) * (w_old[k] + w_new[k]);
        }
        e
    };
    if parallel {
        use rayon::prelude::*;
        partial.par_iter_mut().enumerate().for_each(|(c, p)| *p = sum(c));
    } else {
        partial.iter_mut().enumerate().for_each(|(c, p)| *p = sum(c));
    }
    0.25 * dt * partial.iter().sum::<f64>()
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
