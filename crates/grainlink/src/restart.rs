//! The restart file: the whole state of a simulation, written as JSON with
//! exact float round trip, so a restored run goes on bitwise.

use crate::bond::Bonds;
use crate::boundary::{Platen, PlatenContacts};
use crate::config::{Config, MAX_DT_FRACTION};
use crate::contact::Contacts;
use crate::energy::Ledger;
use crate::error::{Error, Result};
use crate::events::BondBroken;
use crate::math::Vector;
use crate::sim::Simulation;
use crate::state::Grains;

/// Everything a run needs to go on exactly where it stopped (the restart file).
#[derive(serde::Serialize, serde::Deserialize)]
struct SavedState {
    format: String,
    /// The engine version that wrote it (`CARGO_PKG_VERSION`): another
    /// version's state is refused (its arrays may not mean the same).
    #[serde(default)]
    engine_version: String,
    config: Config,
    grains: Grains,
    bonds: Bonds,
    contacts: Contacts,
    platens: Vec<Platen>,
    platen_contacts: PlatenContacts,
    events: Vec<BondBroken>,
    time: f64,
    step: u64,
    dt: f64,
    critical_dt: f64,
    ledger: Ledger,
    initial_energy: f64,
    /// The largest energy in play at the energy checks so far (J). (The serde
    /// default: an older state is read far enough to be refused by its version.)
    #[serde(default)]
    energy_scale: f64,
    loads_ready: bool,
    pending_damping: f64,
    input_slot: Vec<u32>,
}

const STATE_FORMAT: &str = "grainlink-state-2";
/// The version of this engine, written in and required of a state file.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

impl Simulation {
    /// The whole state as JSON (floats written to round-trip exactly): a run
    /// restored from it goes on bitwise as if it had not stopped.
    pub fn save_state(&self) -> String {
        let s = SavedState {
            format: STATE_FORMAT.into(),
            engine_version: ENGINE_VERSION.into(),
            config: self.config.clone(),
            grains: self.grains.clone(),
            bonds: self.bonds.clone(),
            contacts: self.contacts.clone(),
            platens: self.platens.clone(),
            platen_contacts: self.platen_contacts.clone(),
            events: self.events.clone(),
            time: self.time,
            step: self.step,
            dt: self.dt,
            critical_dt: self.critical_dt,
            ledger: self.ledger,
            initial_energy: self.initial_energy,
            energy_scale: self.energy_scale,
            loads_ready: self.loads_ready,
            pending_damping: self.work.pending_damping,
            input_slot: self.input_slot.clone(),
        };
        serde_json::to_string(&s).expect("state serialises")
    }

    /// Restores a simulation saved by `save_state`, checking everything it
    /// reads: a state edited by hand, truncated or of another engine version
    /// is refused (Error::InvalidInput naming the key, e.g.
    /// `state.grains.position`, and what was expected); the time step is
    /// checked against the stability limit recomputed from the state's
    /// grains and config (the file's `critical_dt` is not trusted).
    pub fn from_state(json: &str, threads: usize) -> Result<Self> {
        let de = &mut serde_json::Deserializer::from_str(json);
        let s: SavedState = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let key = if path.is_empty() || path == "." { "state".to_string() } else { format!("state.{path}") };
            Error::invalid(key, e.inner().to_string(), "a restart file written by grainlink's save_state")
        })?;
        if s.format != STATE_FORMAT {
            return Err(Error::invalid("state.format", s.format, STATE_FORMAT));
        }
        if s.engine_version != ENGINE_VERSION {
            let found = if s.engine_version.is_empty() {
                "none (a state of an older engine)".to_string()
            } else {
                s.engine_version.clone()
            };
            return Err(Error::invalid(
                "state.engine_version",
                found,
                format!(
                    "{ENGINE_VERSION}, the version of this engine: a state is restarted by the engine that wrote it"
                ),
            ));
        }
        s.config.validate().map_err(|e| in_state("config", e))?;
        check(&s)?;
        // Each bond's memory, read as the law's own type and checked by it.
        let mut s = s;
        s.config.bond_law.bind_memory(&mut s.bonds).map_err(|e| match e {
            Error::InvalidInput { field, value, expected } => bad(&field, value, expected),
            other => other,
        })?;
        // The limit recomputed from the state (its bonds and the contacts it
        // holds), not read from the file.
        let critical_dt = crate::sim::critical_time_step(
            &s.config,
            &s.grains,
            &s.bonds,
            &s.contacts.pairs,
            &s.platen_contacts.list.pairs,
            &mut Vec::new(),
        );
        let limit = MAX_DT_FRACTION * critical_dt;
        if !(s.dt > 0.0 && s.dt <= limit) {
            return Err(Error::invalid(
                "state.dt",
                format!("{:e} s", s.dt),
                format!("a time step > 0 within the accepted limit {limit:e} s ({MAX_DT_FRACTION} × the stable step {critical_dt:e} s of the state's grains, bonds, contacts and config)"),
            ));
        }
        let mut sim = Simulation::assemble(s.config, s.grains, s.bonds, s.platens, s.dt, critical_dt, threads)?;
        sim.contacts = s.contacts;
        sim.platen_contacts = s.platen_contacts;
        sim.events = s.events;
        sim.time = s.time;
        sim.step = s.step;
        sim.ledger = s.ledger;
        sim.initial_energy = s.initial_energy;
        sim.energy_scale = s.energy_scale;
        sim.loads_ready = s.loads_ready;
        sim.work.pending_damping = s.pending_damping;
        sim.input_slot = s.input_slot;
        Ok(sim)
    }
}

/// A config error read from a state file, its key prefixed by `state.`.
fn in_state(prefix: &str, e: Error) -> Error {
    match e {
        Error::InvalidInput { field, value, expected } => {
            Error::InvalidInput { field: format!("state.{prefix}.{field}"), value, expected }
        }
        other => other,
    }
}

fn bad(key: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> Error {
    Error::invalid(format!("state.{key}"), value, expected)
}

/// Every array `len` long (`what`: one per grain, bond, …).
fn lengths(prefix: &str, what: &str, n: usize, arrays: &[(&str, usize)]) -> Result<()> {
    for &(name, len) in arrays {
        if len != n {
            return Err(bad(
                &format!("{prefix}.{name}"),
                format!("{len} values"),
                format!("{n}, one per {what} (as {prefix}.id)"),
            ));
        }
    }
    Ok(())
}

/// The first index where `ok` fails, as an error naming the key.
fn each<T>(key: &str, v: &[T], expected: &str, ok: impl Fn(&T) -> bool, show: impl Fn(&T) -> String) -> Result<()> {
    match v.iter().position(|x| !ok(x)) {
        Some(k) => Err(bad(&format!("{key}[{k}]"), show(&v[k]), expected)),
        None => Ok(()),
    }
}

fn fin2(v: &Vector) -> bool {
    v.is_finite()
}

/// The consistency of a state read from a file (everything but the config
/// and dt, checked before and after).
fn check(s: &SavedState) -> Result<()> {
    use crate::config::{bounds, within};
    let g = &s.grains;
    let n = g.id.len();
    if n == 0 || n > u32::MAX as usize {
        return Err(bad("grains.id", format!("{n} grains"), format!("1 to {} grains", u32::MAX)));
    }
    lengths(
        "grains",
        "grain",
        n,
        &[
            ("position", g.position.len()),
            ("velocity", g.velocity.len()),
            ("angle", g.angle.len()),
            ("rotation", g.rotation.len()),
            ("angular_velocity", g.angular_velocity.len()),
            ("force", g.force.len()),
            ("torque", g.torque.len()),
            ("radius", g.radius.len()),
            ("reference_position", g.reference_position.len()),
            ("inv_mass", g.inv_mass.len()),
            ("rotates", g.rotates.len()),
            ("material", g.material.len()),
        ],
    )?;
    let mut ids: Vec<u64> = g.id.clone();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(bad("grains.id", w[0], "ids unique among grains"));
    }
    if g.density != s.config.densities() {
        return Err(bad(
            "grains.density",
            format!("{:?}", g.density),
            format!("the densities of config.materials, {:?}", s.config.densities()),
        ));
    }
    if g.length != s.config.length {
        return Err(bad("grains.length", g.length, format!("config.length, {}", s.config.length)));
    }
    let (r0, r1) = bounds::LENGTH;
    each(
        "grains.radius",
        &g.radius,
        &format!("a radius from {r0:e} to {r1:e} m"),
        |&r| within(r, bounds::LENGTH),
        |r| r.to_string(),
    )?;
    let c = bounds::COORDINATE;
    let inside = |p: &Vector| p.x.abs() <= c && p.y.abs() <= c;
    each("grains.position", &g.position, &format!("coordinates within ±{c:e} m"), inside, |p| format!("{p:?}"))?;
    each("grains.reference_position", &g.reference_position, &format!("coordinates within ±{c:e} m"), inside, |p| {
        format!("{p:?}")
    })?;
    each("grains.velocity", &g.velocity, "finite (m/s)", fin2, |p| format!("{p:?}"))?;
    each("grains.force", &g.force, "finite (N)", fin2, |p| format!("{p:?}"))?;
    each("grains.angle", &g.angle, "finite (rad)", |a| a.is_finite(), |a| a.to_string())?;
    each("grains.angular_velocity", &g.angular_velocity, "finite (rad/s)", |a| a.is_finite(), |a| a.to_string())?;
    each("grains.torque", &g.torque, "finite (N·m)", |a| a.is_finite(), |a| a.to_string())?;
    each(
        "grains.rotation",
        &g.rotation,
        "(cos θ, sin θ) of unit length",
        |r| (r.cos * r.cos + r.sin * r.sin - 1.0).abs() < 1e-6,
        |r| format!("{r:?}"),
    )?;
    let nm = s.config.materials.len();
    each(
        "grains.material",
        &g.material,
        &format!("an index below the number of materials ({nm})"),
        |&m| (m as usize) < nm,
        |m| m.to_string(),
    )?;
    for k in 0..n {
        let m = crate::math::disc_mass(g.density[g.material[k] as usize], g.radius[k], g.length);
        if !(g.inv_mass[k] == 0.0 || g.inv_mass[k] == 1.0 / m) {
            return Err(bad(
                &format!("grains.inv_mass[{k}]"),
                g.inv_mass[k],
                format!("0 (driven) or 1/m = {:e} /kg of the grain's radius and material", 1.0 / m),
            ));
        }
    }
    // Bonds: one value per bond, grain slots in range, sorted by (i < j), ids unique.
    let b = &s.bonds;
    let m = b.id.len();
    if m > u32::MAX as usize {
        return Err(bad("bonds.id", format!("{m} bonds"), format!("at most {}", u32::MAX)));
    }
    lengths(
        "bonds",
        "bond",
        m,
        &[
            ("i", b.i.len()),
            ("j", b.j.len()),
            ("reference_distance", b.reference_distance.len()),
            ("intact", b.intact.len()),
            ("fails", b.fails.len()),
        ],
    )?;
    for k in 0..m {
        if !((b.i[k] as usize) < n && (b.j[k] as usize) < n && b.i[k] < b.j[k]) {
            return Err(bad(
                &format!("bonds.i[{k}], bonds.j[{k}]"),
                format!("({}, {})", b.i[k], b.j[k]),
                format!("grain slots i < j below the number of grains ({n})"),
            ));
        }
        if k > 0 && (b.i[k - 1], b.j[k - 1]) >= (b.i[k], b.j[k]) {
            return Err(bad(
                &format!("bonds.i[{k}], bonds.j[{k}]"),
                format!("({}, {}) after ({}, {})", b.i[k], b.j[k], b.i[k - 1], b.j[k - 1]),
                "bonds sorted by (i, j), each pair once",
            ));
        }
    }
    let mut bond_ids = b.id.clone();
    bond_ids.sort_unstable();
    if let Some(w) = bond_ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(bad("bonds.id", w[0], "ids unique among bonds"));
    }
    each(
        "bonds.reference_distance",
        &b.reference_distance,
        "a finite distance > 0 (m)",
        |&d| d > 0.0 && d.is_finite(),
        |d| d.to_string(),
    )?;
    b.check_strength_factors("state.bonds.strength_factor", &b.strength_factor)?;
    b.check_strength_factors("state.bonds.stiffness_factor", &b.stiffness_factor)?;
    if !b.stiffness_factor.is_empty() && s.config.bond_law.damages() {
        return Err(bad("bonds.stiffness_factor", format!("{} values", m), format!("none with bond_law {}: stiffness factors need a law linear in its stiffnesses (linear_elastic_brittle)", s.config.bond_law.name())));
    }
    // Contacts: grain pairs and (platen, grain) pairs in range, sorted, one value each.
    let np = s.platens.len();
    for (key, list, first_below, what) in
        [("contacts", &s.contacts, n, "grain"), ("platen_contacts.list", &s.platen_contacts.list, np, "platen")]
    {
        let c = list.pairs.len();
        lengths(
            key,
            "contact",
            c,
            &[
                ("memory", list.memory.len()),
                ("kinematics", list.kinematics.len()),
                ("loads", list.loads.len()),
                ("pair_load", list.pair_load.len()),
            ],
        )?;
        let pairs_ok = |k: usize| {
            let (a, z) = list.pairs[k];
            (a as usize) < first_below
                && (z as usize) < n
                && (key != "contacts" || a < z)
                && (k == 0 || list.pairs[k - 1] < list.pairs[k])
        };
        if let Some(k) = (0..c).find(|&k| !pairs_ok(k)) {
            return Err(bad(
                &format!("{key}.pairs[{k}]"),
                format!("{:?}", list.pairs[k]),
                format!("sorted unique pairs of a {what} slot (below {first_below}) and a grain slot (below {n})"),
            ));
        }
        each(&format!("{key}.memory"), &list.memory, "finite", |x| x.is_finite(), |x| format!("{x:?}"))?;
    }
    // Platens: as a spec would be checked.
    for (k, p) in s.platens.iter().enumerate() {
        let spec = crate::boundary::PlatenSpec {
            point: p.point,
            normal: p.normal,
            velocity: p.velocity,
            material: p.material as usize,
            control: p.control,
        };
        crate::boundary::Platen::from_spec(&spec, k, nm).map_err(|e| in_state(&format!("platens[{k}]"), e))?;
        if !(p.displacement.is_finite() && p.force.is_finite()) {
            return Err(bad(
                &format!("platens[{k}]"),
                format!("displacement {:?}, force {:?}", p.displacement, p.force),
                "finite",
            ));
        }
    }
    // Scalars, the ledger, the order of the grains.
    for (key, v) in [
        ("time", s.time),
        ("initial_energy", s.initial_energy),
        ("pending_damping", s.pending_damping),
        ("energy_scale", s.energy_scale),
    ] {
        if !v.is_finite() || (key == "time" && v < 0.0) || (key == "energy_scale" && v < 0.0) {
            return Err(bad(key, v, "a finite value (time and energy_scale ≥ 0)"));
        }
    }
    let l = s.ledger;
    for (key, v) in [
        ("friction", l.friction),
        ("damping", l.damping),
        ("damage", l.damage),
        ("rupture", l.rupture),
        ("external_work", l.external_work),
        ("bond_work", l.bond_work),
    ] {
        if !v.is_finite() {
            return Err(bad(&format!("ledger.{key}"), v, "a finite energy (J)"));
        }
    }
    if !s.input_slot.is_empty() {
        let mut seen = vec![false; n];
        let ok = s.input_slot.len() == n
            && s.input_slot.iter().all(|&k| (k as usize) < n && !std::mem::replace(&mut seen[k as usize], true));
        if !ok {
            return Err(bad(
                "input_slot",
                format!("{} values", s.input_slot.len()),
                format!("empty, or each grain slot below {n} once"),
            ));
        }
    }
    for (k, e) in s.events.iter().enumerate() {
        if e.step > s.step {
            return Err(bad(&format!("events[{k}].step"), e.step, format!("at most the state's step, {}", s.step)));
        }
    }
    Ok(())
}
