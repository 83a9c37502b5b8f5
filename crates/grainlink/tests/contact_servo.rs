//! The contact servo (`PlatenControl::ContactServo`) against what its law
//! gives in closed form: on a grain that does not move, the force's gap to
//! the target shrinks by (1 − fraction) a step, never overshooting; on a
//! grain driven away at u it holds the target, where the proportional servo
//! lags by u/g; on a free grain the gap of each step is the grain's
//! acceleration times k_n dt², the one thing the servo cannot foresee. A
//! restarted run goes on bitwise; bad settings are refused by name.

mod common;
use common::*;
use grainlink::{Config, PlatenControl, PlatenSpec, Simulation, Vector};

/// A grain of radius R at (0, R) on a fixed platen y = 0 (platen 0) under a
/// platen of normal −y whose surface is `overlap` (m) into it (platen 1,
/// under `control`); the grain driven at `velocity` if given, else free.
fn grain_under(control: PlatenControl, overlap: f64, velocity: Option<Vector>) -> Simulation {
    let mut g = grainlink::GrainSpec::new(1, Vector::new(0.0, R), R);
    if let Some(v) = velocity {
        g.fixed_translation = true;
        g.velocity = v;
    }
    let platen = |y: f64, ny: f64, control| PlatenSpec {
        point: Vector::new(0.0, y),
        normal: Vector::new(0.0, ny),
        velocity: Vector::ZERO,
        material: 0,
        control,
    };
    let plat = [platen(0.0, 1.0, PlatenControl::Velocity), platen(2.0 * R - overlap, -1.0, control)];
    Simulation::new(Config { local_damping: 0.0, ..Config::default() }, &[g], &[], &plat, 1).unwrap()
}

fn normal_stiffness(sim: &Simulation) -> f64 {
    sim.config.contact_law.as_dyn().normal_stiffness()
}

#[test]
fn on_a_fixed_grain_the_gap_shrinks_geometrically_without_overshoot() {
    // Target T = k δ_T; the platen starts 2 δ_T away, comes at max_speed
    // (0.35 δ_T a step) until it touches, then its correction is capped at
    // max_speed while fraction (T − F)/(k dt) exceeds it, then T − F ←
    // (1 − fraction)(T − F) a step exactly (the grain does not move, so
    // F = k δ and δ grows by the correction × dt).
    for fraction in [1.0, 0.5, 0.2] {
        let probe = grain_under(PlatenControl::Velocity, 0.0, Some(Vector::ZERO));
        let (k, dt) = (normal_stiffness(&probe), probe.dt);
        let delta_t = 1e-3 * R;
        let target = k * delta_t;
        let max_speed = 0.35 * delta_t / dt;
        let control = PlatenControl::ContactServo { target, fraction, max_speed };
        let mut sim = grain_under(control, -2.0 * delta_t, Some(Vector::ZERO));
        let mut forces = Vec::new();
        for _ in 0..200 {
            sim.run(1).unwrap();
            forces.push(sim.platens[1].normal_force());
        }
        assert!(
            forces.iter().all(|&f| f <= target * (1.0 + 1e-12)),
            "overshoot: {:e}",
            forces.iter().cloned().fold(0.0, f64::max)
        );
        // The approach: no force for the 5 steps of 0.35 δ_T; the sixth touches.
        assert!(forces[..5].iter().all(|&f| f == 0.0) && forces[5] > 0.0, "{:?}", &forces[..9]);
        let mut geometric = 0;
        for n in 1..forces.len() {
            let (before, after) = (target - forces[n - 1], target - forces[n]);
            let capped = forces[n - 1] == 0.0 || fraction * before / (k * dt) > max_speed;
            if capped {
                // A step at max_speed (or less when the contact begins within it).
                assert!(forces[n] - forces[n - 1] <= k * max_speed * dt * (1.0 + 1e-9));
            } else if before > 1e-9 * target {
                assert!((after - (1.0 - fraction) * before).abs() <= 1e-9 * target, "step {n}: {before:e} → {after:e}");
                geometric += 1;
            }
        }
        assert!(geometric >= 1, "fraction {fraction}: the geometric phase was reached: {:?}", &forces[..12]);
        assert!((forces[199] - target).abs() <= 1e-9 * target);
    }
}

#[test]
fn on_a_grain_driven_away_it_holds_the_target_where_the_proportional_servo_lags() {
    // The grain moves away from the servo at u; the proportional servo's
    // steady state moves at u too, so its force lags by u/g; the contact
    // servo moves at u + its correction, so its gap decays to nothing.
    let probe = grain_under(PlatenControl::Velocity, 0.0, Some(Vector::ZERO));
    let (k, dt) = (normal_stiffness(&probe), probe.dt);
    let delta_t = 1e-3 * R;
    let target = k * delta_t;
    let u = 0.05 * delta_t / dt; // a twentieth of the target overlap a step
    let steps = 4000; // the grain travels 200 δ_T (0.2 R)
    let away = Some(Vector::new(0.0, -u));
    let mut servo =
        grain_under(PlatenControl::ContactServo { target, fraction: 0.5, max_speed: 10.0 * u }, delta_t, away);
    servo.run(steps).unwrap();
    let f = servo.platens[1].normal_force();
    assert!((f - target).abs() <= 1e-9 * target, "contact servo: {f:e} N for {target:e} N");
    let gain = 0.2 / (k * dt); // a stable proportional gain: 0.2 of the gap a step
    let mut proportional = grain_under(PlatenControl::Force { target, gain, max_speed: 10.0 * u }, delta_t, away);
    proportional.run(steps).unwrap();
    let lag = target - proportional.platens[1].normal_force();
    assert!((lag - u / gain).abs() <= 1e-6 * (u / gain), "proportional lag {lag:e} N, expected u/g = {:e} N", u / gain);
}

#[test]
fn on_a_free_grain_the_gap_is_the_grains_acceleration_times_k_dt2() {
    // The grain, free, between the fixed platen and the servo (fraction 1),
    // without damping: it oscillates on the lower contact under the
    // servo's nearly constant force. The overlap of the upper contact
    // changes by (s − v_{n+1/2}·n) dt, the servo moving at s = v_{n−1/2}·n
    // + (T − F_n)/(k dt) (the grain's velocity read at the last loads), and
    // v_{n+1/2} − v_{n−1/2} = a_n dt: so T − F_{n+1} = k dt² a_n·n exactly
    // (n = −y, the servo's normal). Hence the bound on any overshoot:
    // k dt² max|a_n·n| = (k dt²/m) max|F_n,grain·n|.
    let probe = grain_under(PlatenControl::Velocity, 0.0, None);
    let (k, dt) = (normal_stiffness(&probe), probe.dt);
    let target = k * 1e-3 * R;
    let control = PlatenControl::ContactServo { target, fraction: 1.0, max_speed: 10.0 * target / (k * dt) };
    let mut sim = grain_under(control, 0.5e-3 * R, None);
    let m = sim.grains.mass(0);
    let n = Vector::new(0.0, -1.0);
    sim.run(1).unwrap(); // the first step reads the velocity v_0, not v_{−1/2}
    let (mut checked, mut worst, mut largest_push) = (0, 0.0f64, 0.0f64);
    for _ in 0..2000 {
        let a_n = sim.grains.force[0].dot(n) / m;
        sim.run(1).unwrap();
        let gap = target - sim.platens[1].normal_force();
        let expected = k * dt * dt * a_n;
        assert!((gap - expected).abs() <= 1e-9 * target, "gap {gap:e} N, expected k dt² a = {expected:e} N");
        worst = worst.max(-gap);
        largest_push = largest_push.max(a_n.abs());
        checked += 1;
    }
    assert!(checked == 2000 && largest_push > 0.0 && worst > 0.0, "the grain pushed the servo past its target");
    assert!(worst <= k * dt * dt * largest_push * (1.0 + 1e-9), "overshoot {worst:e} N");
    // The bound in the test's terms: under the servo's force ≈ T the grain,
    // from rest, oscillates on the lower contact between 0 and 2T, so
    // |a| ≤ T/m (to the servo's own few per cent) and the overshoot is at
    // most (k dt²/m) T: 0.04 T at the engine's time step for this grain. In
    // a sample the grains touching a wall share its force and accelerate
    // much less.
    assert!(worst <= 1.1 * k * dt * dt / m * target, "overshoot {worst:e} N");
}

#[test]
fn a_run_with_a_contact_servo_restarts_bitwise() {
    let (g, b) = hex_patch(4, 4);
    let mut plat = platens_around(&g, 0.0);
    plat[1].control = PlatenControl::ContactServo { target: 2000.0, fraction: 0.5, max_speed: 0.05 };
    let config = Config { local_damping: 0.3, ..Config::default() };
    let make = || Simulation::new(config.clone(), &g, &b, &plat, 1).unwrap();
    let mut straight = make();
    straight.run(5000).unwrap();
    let mut first = make();
    first.run(2345).unwrap();
    let saved = first.save_state();
    let mut second = Simulation::from_state(&saved, 1).unwrap();
    second.run(5000 - 2345).unwrap();
    assert!(straight.platens[1].normal_force() > 0.0);
    let bits = |s: &Simulation| -> Vec<u64> {
        s.grains
            .position
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
            .chain(s.platens.iter().flat_map(|p| [p.force.y.to_bits(), p.point.y.to_bits()]))
            .collect()
    };
    assert_eq!(bits(&straight), bits(&second));
    assert_eq!(straight.platens, second.platens);
}

#[test]
fn bad_contact_servo_settings_are_refused_by_name() {
    let (g, b) = hex_patch(2, 2);
    for (control, key) in [
        (PlatenControl::ContactServo { target: 1.0, fraction: 0.0, max_speed: 1.0 }, "fraction"),
        (PlatenControl::ContactServo { target: 1.0, fraction: 1.5, max_speed: 1.0 }, "fraction"),
        (PlatenControl::ContactServo { target: f64::NAN, fraction: 1.0, max_speed: 1.0 }, "target"),
        (PlatenControl::ContactServo { target: 1.0, fraction: 1.0, max_speed: 0.0 }, "max_speed"),
    ] {
        let mut plat = platens_around(&g, 0.0);
        plat[1].control = control;
        let e = Simulation::new(Config::default(), &g, &b, &plat, 1).err().unwrap().to_string();
        assert!(e.contains(&format!("platen 1 contact_servo control {key}")), "{e}");
    }
}
