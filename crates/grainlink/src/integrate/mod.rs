//! Velocity Verlet for translation and rotation (Allen & Tildesley 1986;
//! MODEL.md §6), and the local damping of grain motion.
//!
//! A driven degree of freedom (1/m = 0 or 1/I = 0) keeps its prescribed velocity.

use crate::math::{disc_mass, Rotation, Vec2};
use crate::par::{reduce, Partial};
use crate::state::{inverse_inertia, Grains};

/// Half kick then drift of velocity Verlet (MODEL.md §6), in one pass over
/// the grains: v += (dt/2) F/m, ω += (dt/2) T/I; x += dt v, θ += dt ω; the
/// cached (cos θ, sin θ); then the loads are reset to the weight m g for the
/// next evaluation. `moved` sums each grain's displacement (in f32, for the
/// Verlet lists); returns the largest squared sum (m²). Partials by fixed chunks.
pub fn kick_drift(g: &mut Grains, dt: f64, gravity: Vec2, moved: &mut [[f32; 2]], partial: &mut Vec<Partial>, parallel: bool) -> f64 {
    let h = 0.5 * dt;
    let (im, rotates, radius, material, density, length) = (&g.inv_mass, &g.rotates, &g.radius, &g.material, &g.density, g.length);
    crate::for_chunks!(
        parallel,
        partial,
        [g.velocity, g.angular_velocity, g.position, g.angle, g.rotation, g.force, g.torque, moved],
        |o: usize, (((((((v, w), x), a), r), f), t), s): (((((((&mut [Vec2], &mut [f64]), &mut [Vec2]), &mut [f64]), &mut [Rotation]), &mut [Vec2]), &mut [f64]), &mut [[f32; 2]])| {
            let mut max = 0.0f64;
            for l in 0..v.len() {
                let k = o + l;
                let m = disc_mass(density[material[k] as usize], radius[k], length);
                v[l] += f[l] * (h * im[k]);
                w[l] += t[l] * h * inverse_inertia(rotates[k], m, radius[k]);
                x[l] += v[l] * dt;
                let turn = w[l] * dt;
                a[l] += turn;
                r[l] = r[l].turned(turn);
                f[l] = gravity * m;
                t[l] = 0.0;
                let step = v[l] * dt;
                s[l] = [s[l][0] + step.x as f32, s[l][1] + step.y as f32];
                max = max.max(s[l][0] as f64 * s[l][0] as f64 + s[l][1] as f64 * s[l][1] as f64);
            }
            Partial { max, ..Partial::default() }
        }
    );
    reduce(partial).max
}

/// The local damping loads of a grain (Cundall 1987, as in PFC and YADE):
/// each free component of the load is reduced by α |F| in the direction of
/// its velocity, F ← F − α |F| sign(v). It vanishes at equilibrium, so it
/// does not change static stiffness. Returns the damping force and torque
/// (0 for a driven degree of freedom, 1/m = 0 or 1/I = 0).
#[inline]
pub fn local_damping(alpha: f64, force: Vec2, torque: f64, velocity: Vec2, angular_velocity: f64, inv_mass: f64, inv_inertia: f64) -> (Vec2, f64) {
    let d = if inv_mass > 0.0 { Vec2::new(damping_force(alpha, force.x, velocity.x), damping_force(alpha, force.y, velocity.y)) } else { Vec2::ZERO };
    let dt = if inv_inertia > 0.0 { damping_force(alpha, torque, angular_velocity) } else { 0.0 };
    (d, dt)
}

/// Work of damping loads (d, d_θ) over one half kick from (v, ω) to (v', ω')
/// (J), as velocity Verlet applies them: (dt/4) (d·(v + v') + d_θ (ω + ω')),
/// exact for the scheme's kinetic energy, m Δv = (dt/2) F.
#[inline]
pub fn half_kick_damping_work(dt: f64, d: Vec2, dt_theta: f64, v: Vec2, w: f64, v1: Vec2, w1: f64) -> f64 {
    0.25 * dt * (d.dot(v + v1) + dt_theta * (w + w1))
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
