//! Bad input gives a clear error naming the field or grain, the value and
//! what was expected.

mod common;
use common::*;
use grainlink::{BondSpec, Config, Error, GrainSpec, Simulation, Vector};

fn message(r: grainlink::Result<Simulation>) -> String {
    match r {
        Ok(_) => panic!("bad input was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_radius_not_above_zero_is_refused_with_the_grain_id() {
    for r in [0.0, -0.004, f64::NAN] {
        let m = message(Simulation::new(Config::default(), &[GrainSpec::new(42, Vector::ZERO, r)], &[], &[], 1));
        assert!(m.contains("radius of grain id 42") && m.contains("> 0"), "{m}");
    }
}

#[test]
fn nan_coordinates_are_refused() {
    let m =
        message(Simulation::new(Config::default(), &[GrainSpec::new(3, Vector::new(f64::NAN, 0.0), R)], &[], &[], 1));
    assert!(m.contains("position of grain id 3") && m.contains("NaN") && m.contains("finite"), "{m}");
}

#[test]
fn an_unknown_law_is_refused_naming_the_tag() {
    let err = Config::from_json(r#"{"bond_law": {"type": "hertz_mindlin"}}"#).unwrap_err().to_string();
    assert!(err.contains("hertz_mindlin") && err.contains("linear_elastic_brittle"), "{err}");
    let err =
        Config::from_json(r#"{"criterion": {"type": "paraboloid", "tensile_strenght": 3}}"#).unwrap_err().to_string();
    assert!(err.contains("tensile_strenght") && err.contains("tensile_strength"), "{err}");
}

#[test]
fn a_time_step_above_the_limit_is_refused() {
    let config = Config { dt: Some(1e-4), ..Config::default() };
    let g = [GrainSpec::new(1, Vector::ZERO, R)];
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
    let g = [GrainSpec::new(1, Vector::ZERO, R), GrainSpec::new(2, Vector::new(R, 0.0), R)];
    let m = message(Simulation::new(Config::default(), &g, &[], &[], 1));
    assert!(m.contains("overlap of grains 1 and 2"), "{m}");
}

#[test]
fn a_bond_to_a_missing_grain_is_refused() {
    let g = [GrainSpec::new(1, Vector::ZERO, R)];
    let m = message(Simulation::new(Config::default(), &g, &[BondSpec { id: 5, grain_i: 1, grain_j: 9 }], &[], 1));
    assert!(m.contains("bond id 5") && m.contains('9'), "{m}");
}

#[test]
fn nan_appearing_mid_run_is_reported_with_the_grain() {
    let (g, b) = hex_patch(2, 2);
    let mut sim = Simulation::new(Config::default(), &g, &b, &[], 1).unwrap();
    sim.grains.velocity[2] = Vector::new(f64::NAN, 0.0);
    let e = sim.run(10).unwrap_err().to_string();
    assert!(e.contains("grain id") && e.contains("non-finite"), "{e}");
}

/// Density 1e300 made dt = 2.5e142 s and the cell grid ask for 5e16 bytes
/// (SIGABRT): densities are bounded (1e-6 to 1e12 kg/m³), refused naming the
/// material before anything is allocated, in the config and in the grains.
#[test]
fn a_density_out_of_bounds_is_refused_naming_the_material() {
    for d in [1e300, 1e13, 1e-7, f64::INFINITY] {
        let mut config = Config::default();
        config.materials.push(grainlink::config::Material { name: "lead".into(), density: d });
        let m = message(Simulation::new(config, &[GrainSpec::new(1, Vector::ZERO, R)], &[], &[], 1));
        assert!(m.contains("invalid materials[1].density") && m.contains("1e12"), "{m}");
    }
    let m = grainlink::state::Grains::from_specs(&[GrainSpec::new(1, Vector::ZERO, R)], &[1e300], 0.06)
        .unwrap_err()
        .to_string();
    assert!(m.contains("materials[0].density"), "{m}");
}

/// Radii and coordinates size the cell grid (extents over radii): bounded,
/// radii from 1e-9 to 1e6 m, coordinates within ±1e9 m.
#[test]
fn radii_and_coordinates_out_of_bounds_are_refused_naming_the_grain() {
    for r in [1e7, 1e-10] {
        let m = message(Simulation::new(Config::default(), &[GrainSpec::new(8, Vector::ZERO, r)], &[], &[], 1));
        assert!(m.contains("radius of grain id 8") && m.contains("1e6"), "{m}");
    }
    let g = [GrainSpec::new(1, Vector::ZERO, R), GrainSpec::new(2, Vector::new(0.0, 2e9), R)];
    let m = message(Simulation::new(Config::default(), &g, &[], &[], 1));
    assert!(m.contains("position of grain id 2") && m.contains("1e9"), "{m}");
    let m = message(Simulation::new(Config { length: 1e300, ..Config::default() }, &g[..1], &[], &[], 1));
    assert!(m.contains("invalid length"), "{m}");
}

/// A JSON error names the key in the scenario's dotted form (serde's own
/// message named only a line and column). JSON has no NaN: the Python layer
/// sends one as the bare word NaN.
#[test]
fn a_config_json_error_names_the_key_path() {
    let cases = [
        (r#"{"bond_law": {"type": "linear_elastic_brittle", "tensile_stiffness": NaN}}"#, "bond_law.tensile_stiffness"),
        (
            r#"{"bond_law": {"type": "linear_elastic_brittle", "tensile_stiffness": "stiff"}}"#,
            "bond_law.tensile_stiffness",
        ),
        (
            r#"{"bond_law": {"type": "linear_elastic_brittle", "tensile_stiffness": 1e7, "shear_stiffness": [1]}}"#,
            "bond_law.shear_stiffness",
        ),
        (r#"{"materials": [{"name": "a", "density": 2700}, {"density": Infinity}]}"#, "materials[1].density"),
        (r#"{"gravity": [0, -Infinity]}"#, "gravity[1]"),
        (r#"{"local_damping": NaN}"#, "local_damping"),
        (r#"{"dt_fraction": 1e999}"#, "dt_fraction"),
    ];
    for (json, key) in cases {
        let m = Config::from_json(json).unwrap_err().to_string();
        assert!(m.starts_with(&format!("invalid {key}:")), "{json}: {m}");
    }
    let m = Config::from_json(r#"{"max_energy_error": 1.5}"#).unwrap_err().to_string();
    assert!(m.contains("invalid max_energy_error"), "{m}");
}
