//! Bad input gives a clear error naming the field or grain, the value and
//! what was expected.

mod common;
use common::*;
use grainlink::{BondSpec, Config, Error, GrainSpec, Simulation, Vec2};

fn message(r: grainlink::Result<Simulation>) -> String {
    match r {
        Ok(_) => panic!("bad input was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_radius_not_above_zero_is_refused_with_the_grain_id() {
    for r in [0.0, -0.004, f64::NAN] {
        let m = message(Simulation::new(Config::default(), &[GrainSpec::new(42, Vec2::ZERO, r)], &[], &[], 1));
        assert!(m.contains("radius of grain id 42") && m.contains("> 0"), "{m}");
    }
}

#[test]
fn nan_coordinates_are_refused() {
    let m = message(Simulation::new(Config::default(), &[GrainSpec::new(3, Vec2::new(f64::NAN, 0.0), R)], &[], &[], 1));
    assert!(m.contains("position of grain id 3") && m.contains("NaN") && m.contains("finite"), "{m}");
}

#[test]
fn an_unknown_law_is_refused_naming_the_tag() {
    let err = Config::from_json(r#"{"bond_law": {"type": "hertz_mindlin"}}"#).unwrap_err().to_string();
    assert!(err.contains("hertz_mindlin") && err.contains("linear_elastic_brittle"), "{err}");
    let err = Config::from_json(r#"{"criterion": {"type": "paraboloid", "tensile_strenght": 3}}"#).unwrap_err().to_string();
    assert!(err.contains("tensile_strenght") && err.contains("tensile_strength"), "{err}");
}

#[test]
fn a_time_step_above_the_limit_is_refused() {
    let config = Config { dt: Some(1e-4), ..Config::default() };
    let g = [GrainSpec::new(1, Vec2::ZERO, R)];
    match Simulation::new(config, &g, &[], &[], 1) {
        Err(Error::TimeStepTooLarge { dt, limit, .. }) => assert!(dt == 1e-4 && limit < 1e-5),
        other => panic!("expected TimeStepTooLarge, got {:?}", other.err()),
    }
    // The limit is MAX_DT_FRACTION = 0.4 of the stable step 2/sqrt(λ): a lone
    // grain has no pair, so λ is the bound of a grain with six neighbours
    // like itself (docs/theory.md, time step), its translation row
    // 6 (2k/m + 2√2 k_t/m), k = 200e6 N/m (compression), k_t = 4.2e6 N/m
    // (the bond's shear): 3.63e-6 s for the paper's grain.
    let (k, kt, m) = (200e6, 4.2e6, paper_mass());
    let stable = 2.0 / (6.0 * (2.0 * k / m + 2.0 * 2f64.sqrt() * kt / m)).sqrt();
    let ok = Config { dt: Some(0.4 * stable * (1.0 - 1e-12)), ..Config::default() };
    let sim = Simulation::new(ok, &g, &[], &[], 1).unwrap();
    assert!((sim.critical_dt - stable).abs() < 1e-12 * stable, "{} vs {stable}", sim.critical_dt);
    let above = Config { dt: Some(0.4 * stable * (1.0 + 1e-9)), ..Config::default() };
    let m = message(Simulation::new(above, &g, &[], &[], 1));
    assert!(m.contains("accepted limit") && m.contains("0.4 × the stable step") && m.contains("Gershgorin"), "{m}");
}

#[test]
fn an_overlap_that_makes_no_sense_is_refused() {
    let g = [GrainSpec::new(1, Vec2::ZERO, R), GrainSpec::new(2, Vec2::new(R, 0.0), R)];
    let m = message(Simulation::new(Config::default(), &g, &[], &[], 1));
    assert!(m.contains("overlap of grains 1 and 2"), "{m}");
}

#[test]
fn a_bond_to_a_missing_grain_is_refused() {
    let g = [GrainSpec::new(1, Vec2::ZERO, R)];
    let m = message(Simulation::new(Config::default(), &g, &[BondSpec { id: 5, grain_i: 1, grain_j: 9 }], &[], 1));
    assert!(m.contains("bond id 5") && m.contains('9'), "{m}");
}

#[test]
fn nan_appearing_mid_run_is_reported_with_the_grain() {
    let (g, b) = hex_patch(2, 2);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    sim.grains.velocity[2] = Vec2::new(f64::NAN, 0.0);
    let e = sim.run(10).unwrap_err().to_string();
    assert!(e.contains("grain id") && e.contains("non-finite"), "{e}");
}
