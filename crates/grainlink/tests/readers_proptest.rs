//! The engine's readers never panic (issue #16): `Config::from_json`,
//! `Simulation::from_state` and the specs `Simulation::new` reads, on
//! arbitrary and on mutated valid inputs, give Ok or an error; and a
//! simulation they accept runs a few steps to Ok or an error, never a panic.
//! Cases are few (64 a property) to keep the suite fast; proptest reports a
//! failing input, shrunk.

mod common;
use common::*;
use grainlink::{BondSpec, Config, GrainSpec, PlatenSpec, Simulation, Vector};
use proptest::prelude::*;
use serde_json::Value;

/// Every leaf and array of `v`, as JSON pointers.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| pointers(x, format!("{at}/{k}"), out)),
        Value::Array(a) => {
            out.push(at.clone());
            a.iter().enumerate().for_each(|(k, x)| pointers(x, format!("{at}/{k}"), out))
        }
        _ => out.push(at),
    }
}

/// A replacement for a leaf: numbers of every size and sign, wrong types.
fn any_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<f64>().prop_map(|x| serde_json::json!(x)), // non-finite becomes null
        (-1e300f64..1e300).prop_map(|x| serde_json::json!(x)),
        (-3.0f64..3.0).prop_map(|x| serde_json::json!(x)),
        any::<i64>().prop_map(|x| serde_json::json!(x)),
        any::<u64>().prop_map(|x| serde_json::json!(x)),
        (0u64..40).prop_map(|x| serde_json::json!(x)),
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        "[a-z_]{0,12}".prop_map(Value::String),
        Just(serde_json::json!([])),
        Just(serde_json::json!({})),
    ]
}

/// `doc` with up to three edits: a leaf replaced, or an array's element removed or doubled.
fn mutate(doc: &Value, edits: &[(usize, u8, Value)]) -> Value {
    let mut d = doc.clone();
    for (pick, how, value) in edits {
        let mut ps = Vec::new();
        pointers(&d, String::new(), &mut ps);
        let p = &ps[pick % ps.len()];
        let Some(target) = d.pointer_mut(p) else { continue };
        match (how % 3, target) {
            (0, Value::Array(a)) if !a.is_empty() => {
                a.remove(pick % a.len());
            }
            (1, Value::Array(a)) if !a.is_empty() => {
                let x = a[pick % a.len()].clone();
                a.push(x);
            }
            (_, t) => *t = value.clone(),
        }
    }
    d
}

fn edits() -> impl Strategy<Value = Vec<(usize, u8, Value)>> {
    proptest::collection::vec((any::<usize>(), any::<u8>(), any_value()), 1..4)
}

/// A small bonded patch between platens, after 50 steps, saved.
fn saved_state() -> Value {
    let (g, b) = hex_patch(3, 3);
    let mut sim = Simulation::new(Config::default(), &g, &b, &platens_around(&g, 0.5), 1).unwrap();
    sim.run(50).unwrap();
    serde_json::from_str(&sim.save_state()).unwrap()
}

/// Runs an accepted simulation a few steps: Ok or an error, any of them.
fn runs(mut sim: Simulation) {
    let _ = sim.run(5);
    let _ = sim.energy();
    let _ = sim.save_state();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn config_from_arbitrary_text_never_panics(text in ".{0,200}") {
        let _ = Config::from_json(&text);
    }

    #[test]
    fn config_from_a_mutated_config_never_panics_nor_does_a_run_with_it(e in edits()) {
        let doc = serde_json::to_value(Config::default()).unwrap();
        let json = mutate(&doc, &e).to_string();
        if let Ok(c) = Config::from_json(&json) {
            let (g, b) = hex_patch(2, 3);
            if let Ok(sim) = Simulation::new(c, &g, &b, &platens_around(&g, 0.1), 1) {
                runs(sim);
            }
        }
    }

    #[test]
    fn a_mutated_state_never_panics_nor_does_a_run_from_it(e in edits()) {
        let json = mutate(&saved_state(), &e).to_string();
        if let Ok(sim) = Simulation::from_state(&json, 1) {
            runs(sim);
        }
    }

    #[test]
    fn a_truncated_state_never_panics(cut in 0usize..20_000) {
        let json = saved_state().to_string();
        let _ = Simulation::from_state(&json[..cut.min(json.len())], 1);
    }

    /// Specs of every kind of value (NaN, infinities, 1e300, repeated ids,
    /// bonds to missing grains, zero normals).
    #[test]
    fn arbitrary_specs_never_panic(
        grains in proptest::collection::vec((0u64..6, any::<f64>(), -0.05f64..0.05, prop_oneof![Just(R), any::<f64>(), 1e-12f64..1.0], 0usize..3, any::<f64>(), any::<bool>(), any::<bool>()), 1..8),
        bonds in proptest::collection::vec((0u64..4, 0u64..7, 0u64..7), 0..6),
        platens in proptest::collection::vec((any::<f64>(), -1.0f64..1.0, -1.0f64..1.0, prop_oneof![Just(0.1), any::<f64>()], 0usize..3), 0..3),
    ) {
        let g: Vec<GrainSpec> = grains
            .iter()
            .map(|&(id, x, y, r, material, v, ft, fr)| {
                let mut s = GrainSpec::new(id, Vector::new(if x.is_finite() { x % 1.0 } else { x }, y), r);
                (s.material, s.velocity, s.fixed_translation, s.fixed_rotation) = (material, Vector::new(v, 0.0), ft, fr);
                s
            })
            .collect();
        let b: Vec<BondSpec> = bonds.iter().map(|&(id, i, j)| BondSpec { id, grain_i: i, grain_j: j }).collect();
        let p: Vec<PlatenSpec> = platens
            .iter()
            .map(|&(y, nx, ny, v, material)| PlatenSpec { point: Vector::new(0.0, y), normal: Vector::new(nx, ny), velocity: Vector::new(0.0, v), material, control: Default::default() })
            .collect();
        let mut config = Config::default();
        config.materials.push(grainlink::config::Material { name: "b".into(), density: 8000.0 });
        if let Ok(sim) = Simulation::new(config, &g, &b, &p, 1) {
            runs(sim);
        }
    }
}
