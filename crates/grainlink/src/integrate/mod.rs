//! Velocity Verlet for translation and rotation (Allen & Tildesley 1986;
//! MODEL.md §6), and the local damping of grain motion.
//!
//! A driven degree of freedom (1/m = 0 or 1/I = 0) keeps its prescribed velocity.

use crate::math::{Rotation, Vector, SERIES_TURN};
use crate::par::{reduce, Partial};
use crate::simd::{self, InstructionSet};
use crate::state::{inverse_inertia, Grains, Masses};

/// Half kick then drift of velocity Verlet (MODEL.md §6), in one pass over
/// the grains: v += (dt/2) F/m, ω += (dt/2) T/I; x += dt v, θ += dt ω; the
/// cached (cos θ, sin θ); then the loads are reset to the weight m g for the
/// next evaluation. Returns the largest squared step |Δx|² of a grain (m²,
/// for the Verlet lists' bound on displacements; NaN when a grain's step or
/// turn is not finite, for the divergence check). Partials by fixed
/// chunks; chunk c is skipped when `due` is given and `due[c]` is false (its
/// grains had this kick and drift at the end of the last bond pass). Each
/// chunk's loop runs in vector lanes (`isa`).
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    g: &mut Grains,
    dt: f64,
    gravity: Vector,
    due: &[bool],
    partial: &mut Vec<Partial>,
    parallel: bool,
    isa: InstructionSet,
) -> f64 {
    let masses = Masses {
        inv_mass: &g.inv_mass,
        rotates: &g.rotates,
        radius: &g.radius,
        material: &g.material,
        density: &g.density,
        length: g.length,
    };
    crate::for_chunks!(
        parallel,
        partial,
        [g.velocity, g.angular_velocity, g.position, g.angle, g.rotation, g.force, g.torque],
        |o: usize,
         ((((((v, w), x), a), r), f), t): (
            (((((&mut [Vector], &mut [f64]), &mut [Vector]), &mut [f64]), &mut [Rotation]), &mut [Vector]),
            &mut [f64]
        )| {
            if due.get(o / crate::par::CHUNK) == Some(&false) {
                return Partial::default();
            }
            Partial {
                max_step2: kick_drift_chunk(&masses, o, v, w, x, a, r, f, t, dt, gravity, isa),
                ..Partial::default()
            }
        }
    );
    reduce(partial).max_step2
}

/// `kick_drift` for the grains of slots o..o+n (`v`, `w`, `x`, `a`, `r`,
/// `f`, `t` their slices): the loop in vector lanes, then the turns
/// beyond `SERIES_TURN` (rare: ω dt > 0.01 rad) finished by
/// `Rotation::turned`. Returns the largest squared step |Δx|² (m²).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn kick_drift_chunk(
    masses: &Masses<'_>,
    o: usize,
    v: &mut [Vector],
    w: &mut [f64],
    x: &mut [Vector],
    a: &mut [f64],
    r: &mut [Rotation],
    f: &mut [Vector],
    t: &mut [f64],
    dt: f64,
    gravity: Vector,
    isa: InstructionSet,
) -> f64 {
    let g = masses.range(o, v.len());
    let (max_bits, large) = simd::run(
        isa,
        #[inline(always)]
        || kick_drift_lanes(v, w, x, a, r, f, t, &g, dt, gravity),
    );
    if large {
        for l in 0..w.len() {
            let turn = w[l] * dt;
            if !(turn.abs() <= SERIES_TURN) {
                r[l] = r[l].turned(turn);
            }
        }
    }
    f64::from_bits(max_bits)
}

/// `kick_drift` for one run of grains, straight-line code for vector
/// lanes (every slice a parameter, so the compiler knows they do not
/// overlap). Returns the bits of the largest squared step |Δx|² (≥ 0,
/// so its bits order as it does) and whether a turn exceeded `SERIES_TURN`
/// (those grains keep their rotation, for `Rotation::turned` to finish).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kick_drift_lanes(
    v: &mut [Vector],
    w: &mut [f64],
    x: &mut [Vector],
    a: &mut [f64],
    r: &mut [Rotation],
    f: &mut [Vector],
    t: &mut [f64],
    g: &Masses<'_>,
    dt: f64,
    gravity: Vector,
) -> (u64, bool) {
    let (n, h) = (v.len(), 0.5 * dt);
    let (w, x, a, r, f, t) = (&mut w[..n], &mut x[..n], &mut a[..n], &mut r[..n], &mut f[..n], &mut t[..n]);
    let g = g.range(0, n); // slices of length n: no bounds checks in the loop
    let (im, rotates, radius) = (g.inv_mass, g.rotates, g.radius);
    let (mut max_bits, mut large) = (0u64, false);
    for l in 0..n {
        let m = g.mass(l);
        v[l] += f[l] * (h * im[l]);
        w[l] += t[l] * h * inverse_inertia(rotates[l], m, radius[l]);
        let step = v[l] * dt;
        x[l] += step;
        let turn = w[l] * dt;
        a[l] += turn;
        let by_series = turn.abs() <= SERIES_TURN;
        let turned = r[l].turned_by_series(turn);
        r[l] = if by_series { turned } else { r[l] };
        large |= !by_series;
        f[l] = gravity * m;
        t[l] = 0.0;
        // NaN when the turn is not finite (0·turn: +0 or −0 otherwise, which
        // leaves the squared step's bits as they are): the divergence check.
        max_bits = max_bits.max((step.norm2() + 0.0 * turn).to_bits());
    }
    (max_bits, large)
}

/// The end of a load evaluation for the grains of slots o..o+n (`f`, `t`,
/// `v`, `w` their loads and velocities): local damping of the loads (when
/// α > 0) and, within a step (`kick`), the second half kick of velocity
/// Verlet (MODEL.md §6). Returns the damping's work over this half kick and
/// over the next step's first, the same loads (J), each summed in grain
/// order. Runs in vector lanes (`isa`); `work` is scratch of ≥ n items.
#[allow(clippy::too_many_arguments)]
pub fn damp_and_kick(
    g: &Masses<'_>,
    o: usize,
    f: &mut [Vector],
    t: &mut [f64],
    v: &mut [Vector],
    w: &mut [f64],
    alpha: f64,
    dt: f64,
    kick: bool,
    isa: InstructionSet,
    work: &mut [[f64; 2]],
) -> (f64, f64) {
    let n = f.len();
    let work = &mut work[..n];
    let g = g.range(o, n);
    if alpha > 0.0 {
        simd::run(
            isa,
            #[inline(always)]
            || damp_kick_lanes(f, t, v, w, work, &g, alpha, dt, kick),
        );
        let (mut now, mut next) = (0.0, 0.0);
        for [a, b] in work.iter() {
            if kick {
                now += a;
            }
            next += b;
        }
        (now, next)
    } else {
        if kick {
            simd::run(
                isa,
                #[inline(always)]
                || kick_lanes(f, t, v, w, &g, dt),
            );
        }
        (0.0, 0.0)
    }
}

/// `damp_and_kick` with damping, straight-line code for vector lanes:
/// `work` gets each grain's damping work over this half kick (0 when not
/// `kick`) and over the next.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn damp_kick_lanes(
    f: &mut [Vector],
    t: &mut [f64],
    v: &mut [Vector],
    w: &mut [f64],
    work: &mut [[f64; 2]],
    g: &Masses<'_>,
    alpha: f64,
    dt: f64,
    kick: bool,
) {
    let (n, h) = (f.len(), 0.5 * dt);
    let g = g.range(0, n); // slices of length n: no bounds checks in the loop
    let (t, v, w, work, im) = (&mut t[..n], &mut v[..n], &mut w[..n], &mut work[..n], g.inv_mass);
    for l in 0..n {
        let (vk, wk, ii) = (v[l], w[l], g.inverse_inertia(l));
        let (d, dw) = local_damping(alpha, f[l], t[l], vk, wk, im[l], ii);
        let (fk, tk) = (f[l] - d, t[l] - dw);
        let (v1, w1) = if kick { (vk + fk * (h * im[l]), wk + tk * h * ii) } else { (vk, wk) };
        let this_kick = if kick { half_kick_damping_work(dt, d, dw, vk, wk, v1, w1) } else { 0.0 };
        work[l] = [this_kick, half_kick_damping_work(dt, d, dw, v1, w1, v1 + fk * (h * im[l]), w1 + tk * h * ii)];
        (f[l], t[l], v[l], w[l]) = (fk, tk, v1, w1);
    }
}

/// The second half kick without damping, for vector lanes.
#[inline(always)]
fn kick_lanes(f: &[Vector], t: &[f64], v: &mut [Vector], w: &mut [f64], g: &Masses<'_>, dt: f64) {
    let (n, h) = (f.len(), 0.5 * dt);
    let g = g.range(0, n); // slices of length n: no bounds checks in the loop
    let (t, v, w, im) = (&t[..n], &mut v[..n], &mut w[..n], g.inv_mass);
    for l in 0..n {
        v[l] += f[l] * (h * im[l]);
        w[l] += t[l] * h * g.inverse_inertia(l);
    }
}

/// The local damping loads of a grain (Cundall 1987, as in PFC and YADE):
/// each free component of the load is reduced by α |F| in the direction of
/// its velocity, F ← F − α |F| sign(v). It vanishes at equilibrium, so it
/// does not change static stiffness. Returns the damping force and torque
/// (0 for a driven degree of freedom, 1/m = 0 or 1/I = 0).
#[inline]
pub fn local_damping(
    alpha: f64,
    force: Vector,
    torque: f64,
    velocity: Vector,
    angular_velocity: f64,
    inv_mass: f64,
    inv_inertia: f64,
) -> (Vector, f64) {
    let d = if inv_mass > 0.0 {
        Vector::new(damping_force(alpha, force.x, velocity.x), damping_force(alpha, force.y, velocity.y))
    } else {
        Vector::ZERO
    };
    let dt = if inv_inertia > 0.0 { damping_force(alpha, torque, angular_velocity) } else { 0.0 };
    (d, dt)
}

/// Work of damping loads (d, d_θ) over one half kick from (v, ω) to (v', ω')
/// (J), as velocity Verlet applies them: (dt/4) (d·(v + v') + d_θ (ω + ω')),
/// exact for the scheme's kinetic energy, m Δv = (dt/2) F.
#[inline]
pub fn half_kick_damping_work(dt: f64, d: Vector, dt_theta: f64, v: Vector, w: f64, v1: Vector, w1: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::GrainSpec;

    /// 3 000 grains (three chunks, a partial one), every 7th turning by more
    /// than `SERIES_TURN` in the step, under loads and with driven rotations
    /// here and there: on every instruction set, each grain's rotation is
    /// exactly its old one `turned` by ω dt (the series or sin_cos), and all
    /// bits agree.
    #[test]
    fn kick_drift_turns_each_grain_as_rotation_turned_does_on_every_instruction_set() {
        let specs: Vec<GrainSpec> = (0..3000)
            .map(|k| {
                let mut s = GrainSpec::new(k, Vector::new(0.01 * k as f64, 0.0), 0.003 + 1e-6 * (k % 13) as f64);
                s.angular_velocity = if k % 7 == 0 { 4e4 * (1.0 + (k % 5) as f64) } else { -30.0 * (k % 11) as f64 };
                s.velocity = Vector::new(0.1 * (k % 3) as f64, -0.2);
                s.fixed_rotation = k % 17 == 0;
                s
            })
            .collect();
        let dt = 1e-6;
        let run = |isa: InstructionSet| {
            let mut g = Grains::from_specs(&specs, &[1500.0], 0.02).unwrap();
            for k in 0..g.len() {
                g.set_angle(k, 0.1 * k as f64);
                g.force[k] = Vector::new(1e-3 * k as f64, 2.0);
                g.torque[k] = 1e-4 * (k % 9) as f64 - 4e-4;
            }
            let before = g.clone();
            let mut partial = Vec::new();
            let max = kick_drift(&mut g, dt, Vector::new(0.0, -9.81), &[], &mut partial, false, isa);
            (before, g, max)
        };
        let (before, reference, max) = run(InstructionSet::Baseline);
        let large = (0..reference.len()).filter(|&k| (reference.angular_velocity[k] * dt).abs() > SERIES_TURN).count();
        assert!(large > 300, "{large} grains turn beyond the series");
        for k in 0..reference.len() {
            assert_eq!(
                reference.rotation[k],
                before.rotation[k].turned(reference.angular_velocity[k] * dt),
                "grain {k}"
            );
        }
        // The largest step: |v dt|² with v after the kick (the step each centre made).
        let largest = (0..reference.len()).map(|k| (reference.velocity[k] * dt).norm2()).fold(0.0, f64::max);
        assert_eq!(max, largest);
        assert!(max > 0.0);
        for isa in [InstructionSet::Avx2, InstructionSet::Avx512].into_iter().filter(|s| s.available()) {
            let (_, other, other_max) = run(isa);
            assert_eq!(other_max.to_bits(), max.to_bits(), "{isa:?}");
            for k in 0..reference.len() {
                let bits = |g: &Grains| {
                    [
                        g.position[k].x,
                        g.position[k].y,
                        g.velocity[k].x,
                        g.velocity[k].y,
                        g.angle[k],
                        g.angular_velocity[k],
                        g.rotation[k].cos,
                        g.rotation[k].sin,
                        g.force[k].y,
                    ]
                    .map(f64::to_bits)
                };
                assert_eq!(bits(&reference), bits(&other), "{isa:?}, grain {k}");
            }
        }
    }
}
