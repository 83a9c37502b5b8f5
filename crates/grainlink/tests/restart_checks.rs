//! A restart file is checked before anything is built from it (issue #16):
//! an edited, truncated or foreign state is refused with an error naming
//! the state file's key and what was expected, never a panic.

mod common;
use common::*;
use grainlink::{Config, Error, Simulation};
use serde_json::{json, Value};

/// A saved state of a 4 × 5 bonded patch between platens, compressed for
/// 300 steps (contacts with the platens in it), as a JSON value.
fn saved() -> Value {
    let (g, b) = hex_patch(4, 5);
    let mut sim = Simulation::new(Config::default(), &g, &b, &platens_around(&g, 0.5), 1).unwrap();
    sim.run(300).unwrap();
    assert!(!sim.platen_contacts.list.is_empty(), "the state must hold platen contacts");
    serde_json::from_str(&sim.save_state()).unwrap()
}

/// The key and expected text of the InvalidInput from_state gives for this state.
fn refusal(state: &Value) -> (String, String) {
    match Simulation::from_state(&state.to_string(), 1) {
        Err(Error::InvalidInput { field, expected, .. }) => (field, expected),
        Err(e) => panic!("expected InvalidInput, got {e}"),
        Ok(_) => panic!("an inconsistent state was accepted"),
    }
}

#[test]
fn an_unedited_state_is_accepted_and_carries_the_engine_version() {
    let s = saved();
    assert_eq!(s["engine_version"], json!(env!("CARGO_PKG_VERSION")));
    Simulation::from_state(&s.to_string(), 1).unwrap().run(10).unwrap();
}

/// One grain's position deleted (it used to index out of bounds).
#[test]
fn a_grain_array_one_short_is_refused_naming_it() {
    let mut s = saved();
    s["grains"]["position"].as_array_mut().unwrap().pop();
    let (key, expected) = refusal(&s);
    assert_eq!(key, "state.grains.position");
    assert!(expected.contains("20, one per grain"), "{expected}");
}

/// A whole grain (the last slot) deleted from every grain array: the bonds
/// and contacts still refer to it.
#[test]
fn a_grain_deleted_from_every_array_is_refused_by_the_bonds_naming_it() {
    let mut s = saved();
    for (_, v) in s["grains"].as_object_mut().unwrap().iter_mut() {
        if let Some(a) = v.as_array_mut() {
            if a.len() == 20 {
                a.pop();
            }
        }
    }
    let (key, expected) = refusal(&s);
    assert!(
        key.starts_with("state.bonds.i[")
            || key.starts_with("state.contacts")
            || key.starts_with("state.platen_contacts")
            || key == "state.input_slot",
        "{key}"
    );
    assert!(expected.contains("below") && expected.contains("19"), "{expected}");
}

/// dt = 1 s (the accepted limit here is ~1.5e-6 s): refused even though the
/// file's own critical_dt is edited to agree; the limit is recomputed.
#[test]
fn an_edited_time_step_is_refused_against_the_recomputed_limit() {
    let mut s = saved();
    s["dt"] = json!(1.0);
    s["critical_dt"] = json!(100.0);
    let (key, expected) = refusal(&s);
    assert_eq!(key, "state.dt");
    // The stable step of the paper's grains (docs/theory.md, time step: the
    // six-neighbour floor), 2/sqrt(6 (2 k + 2√2 k_t)/m), k = 200e6 N/m in
    // compression, k_t = 4.2e6 N/m; accepted up to 0.4 × it.
    let lambda = 6.0 * (2.0 * 200e6 + 2.0 * 2f64.sqrt() * 4.2e6) / paper_mass();
    let stable = 2.0 / lambda.sqrt();
    assert!(
        expected.contains("accepted limit") && expected.contains(&format!("{:e}", 0.4 * stable)[..5]),
        "{expected}"
    );
}

#[test]
fn repeated_ids_other_versions_bad_configs_and_broken_json_are_refused() {
    let mut s = saved();
    s["grains"]["id"][3] = s["grains"]["id"][4].clone();
    assert_eq!(refusal(&s).0, "state.grains.id");

    let mut s = saved();
    s["bonds"]["id"][0] = s["bonds"]["id"][1].clone();
    assert_eq!(refusal(&s).0, "state.bonds.id");

    let mut s = saved();
    s["engine_version"] = json!("0.0.1-other");
    let (key, expected) = refusal(&s);
    assert_eq!(key, "state.engine_version");
    assert!(expected.contains(env!("CARGO_PKG_VERSION")), "{expected}");
    s.as_object_mut().unwrap().remove("engine_version");
    assert_eq!(refusal(&s).0, "state.engine_version");

    let mut s = saved();
    s["config"]["local_damping"] = json!(2.0);
    assert_eq!(refusal(&s).0, "state.config.local_damping");

    let mut s = saved();
    s["grains"]["inv_mass"][2] = json!(1.0);
    assert_eq!(refusal(&s).0, "state.grains.inv_mass[2]");

    let mut s = saved();
    s["bonds"]["i"][0] = json!(1_000_000);
    assert!(refusal(&s).0.starts_with("state.bonds.i[0]"));

    let mut s = saved();
    s["platen_contacts"]["list"]["pairs"][0] = json!([7, 0]);
    assert_eq!(refusal(&s).0, "state.platen_contacts.list.pairs[0]");

    let mut s = saved();
    s["input_slot"] = json!([0, 0, 1]);
    assert_eq!(refusal(&s).0, "state.input_slot");

    let mut s = saved();
    s["grains"]["velocity"][5] = json!("fast");
    assert!(refusal(&s).0.starts_with("state.grains.velocity[5]"), "{:?}", refusal(&s));

    let text = saved().to_string();
    for cut in [0, 1, text.len() / 3, text.len() - 1] {
        assert!(matches!(Simulation::from_state(&text[..cut], 1), Err(Error::InvalidInput { .. })), "cut at {cut}");
    }
}
