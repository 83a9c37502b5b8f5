//! Thin PyO3 glue over the grainlink engine: type conversion and numpy
//! arrays, nothing else. The physics lives in `crates/grainlink`.

use grainlink::sim::in_order;
use grainlink::{BondSpec, Config, Error, GrainSpec, PlatenSpec, Simulation, Vector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Large arrays on transparent huge pages (see `grainlink::huge_pages`).
#[global_allocator]
static ALLOCATOR: grainlink::huge_pages::HugePages = grainlink::huge_pages::HugePages;

create_exception!(
    _core,
    InputError,
    PyValueError,
    "Bad input: the message names the field or grain, the value and what was expected."
);
create_exception!(_core, SimulationError, PyRuntimeError, "The run became unphysical (a non-finite state, a grain or platen moving a radius in one step, an energy balance error beyond max_energy_error); the message names the step, the time, the grain or platen and the quantity.");

fn to_py(e: Error) -> PyErr {
    match e {
        Error::NonFinite { .. } | Error::Diverged { .. } | Error::TimeStepTooLarge { step: Some(_), .. } => {
            SimulationError::new_err(e.to_string())
        }
        Error::InvalidInput { .. } | Error::TimeStepTooLarge { step: None, .. } => InputError::new_err(e.to_string()),
    }
}

/// Runs `f`, turning a panic (a bug: no input should reach one) into a
/// SimulationError naming it, instead of a PanicException and a traceback.
fn guarded<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(SimulationError::new_err(format!(
            "internal error in {what} (a bug in grainlink, please report it with the input): {msg}"
        )))
    })
}

/// Counts a user types (grains of a generated sample), refused beyond
/// before anything is allocated: the engine's bound.
const MAX_GRAINS: usize = grainlink::config::bounds::GRAINS;
/// Threads of one engine.
const MAX_THREADS: usize = 1024;

fn check_threads(threads: usize) -> PyResult<()> {
    if threads > MAX_THREADS {
        return Err(InputError::new_err(format!(
            "invalid threads: got {threads}, expected 0 (one per core) to {MAX_THREADS}"
        )));
    }
    Ok(())
}

fn vec2s(a: &PyReadonlyArray2<f64>, name: &str, n: usize) -> PyResult<Vec<Vector>> {
    let v = a.as_array();
    if v.shape() != [n, 2] {
        return Err(InputError::new_err(format!("invalid {name}: got shape {:?}, expected ({n}, 2)", v.shape())));
    }
    Ok(v.rows().into_iter().map(|r| Vector::new(r[0], r[1])).collect())
}

fn vec2_array<'py>(py: Python<'py>, v: impl ExactSizeIterator<Item = Vector>) -> Bound<'py, PyArray2<f64>> {
    let n = v.len();
    let flat: Vec<f64> = v.flat_map(|p| [p.x, p.y]).collect();
    Array2::from_shape_vec((n, 2), flat).expect("shape").into_pyarray(py)
}

fn check_len(name: &str, got: usize, n: usize) -> PyResult<()> {
    if got != n {
        return Err(InputError::new_err(format!("invalid {name}: got {got} values, expected {n} (one per grain)")));
    }
    Ok(())
}

/// The engine: grains, bonds, platens and the laws, advanced in steps.
#[pyclass(module = "grainlink._core")]
struct Engine {
    sim: Simulation,
}

impl Engine {
    /// Per-grain values in the order the grains were given.
    fn grain_values<T: Copy>(&self, v: &[T]) -> Vec<T> {
        in_order(v, self.sim.input_slots())
    }
    /// Per-bond values in the order of bond ids (stable whatever the engine's storage order).
    fn bond_values<T: Copy>(&self, v: &[T]) -> Vec<T> {
        in_order(v, Some(self.sim.bond_slots_by_id()))
    }
}

#[pymethods]
impl Engine {
    /// Builds the engine. Arrays are per grain (N) or per platen (P); bonds
    /// is an (M, 3) array of (bond id, grain id i, grain id j).
    #[new]
    #[pyo3(signature = (config_json, ids, positions, radii, materials, velocities, angular_velocities, fixed_translation, fixed_rotation, bonds, platen_points, platen_normals, platen_velocities, platen_materials, threads=1, platen_controls_json="[]"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        config_json: &str,
        ids: PyReadonlyArray1<u64>,
        positions: PyReadonlyArray2<f64>,
        radii: PyReadonlyArray1<f64>,
        materials: PyReadonlyArray1<i64>,
        velocities: PyReadonlyArray2<f64>,
        angular_velocities: PyReadonlyArray1<f64>,
        fixed_translation: PyReadonlyArray1<bool>,
        fixed_rotation: PyReadonlyArray1<bool>,
        bonds: PyReadonlyArray2<u64>,
        platen_points: PyReadonlyArray2<f64>,
        platen_normals: PyReadonlyArray2<f64>,
        platen_velocities: PyReadonlyArray2<f64>,
        platen_materials: PyReadonlyArray1<i64>,
        threads: usize,
        platen_controls_json: &str,
    ) -> PyResult<Self> {
        check_threads(threads)?;
        guarded("Engine()", || {
            let config = Config::from_json(config_json).map_err(to_py)?;
            let ids = ids.as_array();
            let n = ids.len();
            let pos = vec2s(&positions, "positions", n)?;
            let vel = vec2s(&velocities, "velocities", n)?;
            let (radii, materials, w, ft, fr) = (
                radii.as_array(),
                materials.as_array(),
                angular_velocities.as_array(),
                fixed_translation.as_array(),
                fixed_rotation.as_array(),
            );
            for (name, len) in [
                ("radii", radii.len()),
                ("materials", materials.len()),
                ("angular_velocities", w.len()),
                ("fixed_translation", ft.len()),
                ("fixed_rotation", fr.len()),
            ] {
                check_len(name, len, n)?;
            }
            let mut grains = Vec::with_capacity(n);
            for k in 0..n {
                if materials[k] < 0 {
                    return Err(InputError::new_err(format!(
                        "invalid material of grain id {}: got {}, expected an index ≥ 0",
                        ids[k], materials[k]
                    )));
                }
                grains.push(GrainSpec {
                    id: ids[k],
                    position: pos[k],
                    radius: radii[k],
                    material: materials[k] as usize,
                    velocity: vel[k],
                    angular_velocity: w[k],
                    fixed_translation: ft[k],
                    fixed_rotation: fr[k],
                });
            }
            let b = bonds.as_array();
            if b.ncols() != 3 && b.nrows() > 0 {
                return Err(InputError::new_err(format!(
                    "invalid bonds: got shape {:?}, expected (M, 3): bond id, grain id i, grain id j",
                    b.shape()
                )));
            }
            let bonds: Vec<BondSpec> =
                b.rows().into_iter().map(|r| BondSpec { id: r[0], grain_i: r[1], grain_j: r[2] }).collect();
            let np = platen_materials.as_array().len();
            let (pp, pn, pv) = (
                vec2s(&platen_points, "platen_points", np)?,
                vec2s(&platen_normals, "platen_normals", np)?,
                vec2s(&platen_velocities, "platen_velocities", np)?,
            );
            let pm = platen_materials.as_array();
            let controls: Vec<grainlink::PlatenControl> = serde_json::from_str(platen_controls_json)
                .map_err(|e| InputError::new_err(format!("invalid platen control: {e}")))?;
            if !controls.is_empty() && controls.len() != np {
                return Err(InputError::new_err(format!(
                    "invalid platen controls: got {}, expected one per platen ({np})",
                    controls.len()
                )));
            }
            let mut platens = Vec::with_capacity(np);
            for k in 0..np {
                if pm[k] < 0 {
                    return Err(InputError::new_err(format!(
                        "invalid material of platen {k}: got {}, expected an index ≥ 0",
                        pm[k]
                    )));
                }
                platens.push(PlatenSpec {
                    point: pp[k],
                    normal: pn[k],
                    velocity: pv[k],
                    material: pm[k] as usize,
                    control: controls.get(k).copied().unwrap_or_default(),
                });
            }
            let sim = Simulation::new(config, &grains, &bonds, &platens, threads).map_err(to_py)?;
            Ok(Engine { sim })
        })
    }

    /// Restores an engine from a state written by `save_state`.
    #[staticmethod]
    #[pyo3(signature = (state_json, threads=1))]
    fn from_state(state_json: &str, threads: usize) -> PyResult<Self> {
        check_threads(threads)?;
        guarded("Engine.from_state", || Ok(Engine { sim: Simulation::from_state(state_json, threads).map_err(to_py)? }))
    }

    /// The whole state as JSON, for restarts (bitwise).
    fn save_state(&self) -> String {
        self.sim.save_state()
    }

    /// Advances `steps` steps, without holding the interpreter.
    fn run(&mut self, py: Python<'_>, steps: u64) -> PyResult<()> {
        let sim = &mut self.sim;
        guarded("Engine.run", || py.detach(|| sim.run(steps)).map_err(to_py))
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.sim.time
    }
    /// Steps done.
    #[getter]
    fn step(&self) -> u64 {
        self.sim.step
    }
    /// Time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.sim.dt
    }
    /// Critical time step of the stiffest spring (s).
    #[getter]
    fn critical_dt(&self) -> f64 {
        self.sim.critical_dt
    }
    /// The resolved config, as JSON.
    #[getter]
    fn config_json(&self) -> String {
        serde_json::to_string(&self.sim.config).expect("config serialises")
    }

    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.grain_values(&self.sim.grains.id))
    }
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.grain_values(&self.sim.grains.position).into_iter())
    }
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.grain_values(&self.sim.grains.velocity).into_iter())
    }
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.grain_values(&self.sim.grains.force).into_iter())
    }
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.grain_values(&self.sim.grains.angle))
    }
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.grain_values(&self.sim.grains.angular_velocity))
    }
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.grain_values(&self.sim.grains.torque))
    }
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.grain_values(&self.sim.grains.radius))
    }
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(
            py,
            self.grain_values(&(0..self.sim.grains.len()).map(|k| self.sim.grains.mass(k)).collect::<Vec<_>>()),
        )
    }

    fn bond_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.bond_values(&self.sim.bonds.id))
    }
    /// (M, 2) grain ids of each bond.
    fn bond_grains<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u64>> {
        let (b, g) = (&self.sim.bonds, &self.sim.grains);
        let pairs: Vec<[u64; 2]> = (0..b.len()).map(|k| [g.id[b.i[k] as usize], g.id[b.j[k] as usize]]).collect();
        let flat: Vec<u64> = self.bond_values(&pairs).into_iter().flatten().collect();
        Array2::from_shape_vec((b.len(), 2), flat).expect("shape").into_pyarray(py)
    }
    fn bond_intact<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.bond_values(&self.sim.bonds.intact))
    }
    /// (M, 3): f_n (N), f_t (N), M_γ (N·m) at the last step.
    fn bond_loads<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let l = self.bond_values(&self.sim.bond_loads());
        let flat: Vec<f64> = l.iter().flat_map(|x| [x.normal_force, x.tangential_force, x.moment]).collect();
        Array2::from_shape_vec((l.len(), 3), flat).expect("shape").into_pyarray(py)
    }
    /// (M, 3): d_n (m), d_t (m), γ (rad) now.
    fn bond_kinematics<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let b = &self.sim.bonds;
        let rows: Vec<[f64; 3]> = (0..b.len())
            .map(|k| {
                let x = b.kinematics_of(k, &self.sim.grains);
                [x.normal_displacement, x.tangential_displacement, x.rotation]
            })
            .collect();
        let flat: Vec<f64> = self.bond_values(&rows).into_iter().flatten().collect();
        Array2::from_shape_vec((b.len(), 3), flat).expect("shape").into_pyarray(py)
    }
    /// (C, 2) grain ids of the grain–grain contacts now.
    fn contact_grains<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u64>> {
        let (c, g) = (&self.sim.contacts, &self.sim.grains);
        let flat: Vec<u64> = c.pairs.iter().flat_map(|&(i, j)| [g.id[i as usize], g.id[j as usize]]).collect();
        Array2::from_shape_vec((c.len(), 2), flat).expect("shape").into_pyarray(py)
    }
    /// (C, 2): repulsion f_n ≥ 0 (N) and friction f_t (N) of each contact.
    fn contact_loads<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.sim.contacts;
        let flat: Vec<f64> = c.loads.iter().flat_map(|l| [l.normal_force, l.tangential_force]).collect();
        Array2::from_shape_vec((c.len(), 2), flat).expect("shape").into_pyarray(py)
    }
    /// (P, 2) force the grains exert on each platen (N).
    fn platen_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.sim.platens.iter().map(|p| p.force))
    }
    /// (P, 2) travel of each platen since the start (m).
    fn platen_displacements<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.sim.platens.iter().map(|p| p.displacement))
    }
    /// (P, 2) current point of each platen (m).
    fn platen_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.sim.platens.iter().map(|p| p.point))
    }
    /// Compressive force on each platen (N), > 0 when the sample is squeezed.
    fn platen_normal_forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.sim.platens.iter().map(|p| p.normal_force()).collect();
        PyArray1::from_vec(py, v)
    }
    fn set_platen_velocity(&mut self, platen: usize, vx: f64, vy: f64) -> PyResult<()> {
        self.sim.set_platen_velocity(platen, Vector::new(vx, vy)).map_err(to_py)
    }
    /// Changes the target compressive force (N) of a force-controlled platen.
    fn set_platen_target(&mut self, platen: usize, force: f64) -> PyResult<()> {
        self.sim.set_platen_target(platen, force).map_err(to_py)
    }
    /// Sets a grain's velocity (m/s) and angular velocity (rad/s); for a
    /// driven grain this is its prescribed motion.
    fn set_grain_velocity(&mut self, id: u64, vx: f64, vy: f64, angular: f64) -> PyResult<()> {
        self.sim.set_grain_velocity(id, Vector::new(vx, vy), angular).map_err(to_py)
    }
    /// (M,) ζ of each bond's last loads under the config's criterion, its
    /// strengths × the bond's strength factor (NaN once broken).
    fn bond_zeta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let c = self.sim.config.criterion;
        let c = c.as_dyn();
        let (b, loads) = (&self.sim.bonds, self.sim.bond_loads());
        use grainlink::rupture::RuptureCriterion;
        let zeta = |k: usize| {
            let c = grainlink::rupture::StrengthScaled::new(c, b.strength_factor_of(k));
            c.zeta(&c.terms(&loads[k]))
        };
        let v: Vec<f64> = (0..b.len()).map(|k| if b.intact[k] { zeta(k) } else { f64::NAN }).collect();
        PyArray1::from_vec(py, self.bond_values(&v))
    }
    /// (M,) strength factor of each bond (dimensionless; 1 for uniform bonds).
    fn bond_strength_factors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = &self.sim.bonds;
        let v: Vec<f64> = (0..b.len()).map(|k| b.strength_factor_of(k)).collect();
        PyArray1::from_vec(py, self.bond_values(&v))
    }
    /// Sets each bond's strength factor k (M values in bond id order, finite,
    /// > 0; an empty array makes the bonds uniform): the bond breaks where the
    /// criterion with every strength × k does.
    fn set_bond_strength_factors(&mut self, factors: PyReadonlyArray1<f64>) -> PyResult<()> {
        let f = factors.as_slice().map_err(|e| InputError::new_err(format!("invalid bond strength factors: {e}")))?;
        self.sim.set_bond_strength_factors(f).map_err(to_py)
    }
    /// (M,) stiffness factor of each bond (dimensionless; 1 for uniform bonds).
    fn bond_stiffness_factors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = &self.sim.bonds;
        let v: Vec<f64> = (0..b.len()).map(|k| b.stiffness_factor_of(k)).collect();
        PyArray1::from_vec(py, self.bond_values(&v))
    }
    /// Sets each bond's stiffness factor c (M values in bond id order, finite,
    /// > 0; empty: uniform), before the first step: the bond's loads and
    /// energy are c × the law's (linear_elastic_brittle only); the time step
    /// is set again.
    fn set_bond_stiffness_factors(&mut self, factors: PyReadonlyArray1<f64>) -> PyResult<()> {
        let f = factors.as_slice().map_err(|e| InputError::new_err(format!("invalid bond stiffness factors: {e}")))?;
        self.sim.set_bond_stiffness_factors(f).map_err(to_py)
    }
    /// (M,) damage D of each bond (0 for the brittle law).
    fn bond_damage<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.bond_values(&self.sim.bond_damage()))
    }
    /// (P, 2) velocity of each platen (m/s).
    fn platen_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vec2_array(py, self.sim.platens.iter().map(|p| p.velocity))
    }

    /// Rupture events from index `start` on, as JSON (a list of objects).
    #[pyo3(signature = (start=0))]
    fn events_json(&self, start: usize) -> String {
        let e = &self.sim.events;
        serde_json::to_string(&e[start.min(e.len())..]).expect("events serialise")
    }
    fn event_count(&self) -> usize {
        self.sim.events.len()
    }
    fn broken_count(&self) -> usize {
        self.sim.bonds.len() - self.sim.bonds.intact_count()
    }
    /// Every energy (J) and the balance error, as JSON.
    fn energy_json(&self) -> String {
        serde_json::to_string(&self.sim.energy()).expect("energy serialises")
    }
    fn kinetic_to_elastic(&self) -> f64 {
        self.sim.kinetic_to_elastic()
    }
}

/// Every pair (i, j), i < j (row indices), of discs closer than `margin`
/// (m): |C_iC_j| < R_i + R_j + margin. O(N) cell-list search.
#[pyfunction]
fn find_pairs<'py>(
    py: Python<'py>,
    positions: PyReadonlyArray2<f64>,
    radii: PyReadonlyArray1<f64>,
    margin: f64,
) -> PyResult<Bound<'py, PyArray2<u32>>> {
    let r = radii.as_array().to_vec();
    let p = vec2s(&positions, "positions", r.len())?;
    // Any values (NaN, infinities, 1e300): the grid stays O(N) cells (detect.rs); the
    // callers check radii and positions with the grain's id (Simulation::new).
    let mut out = Vec::new();
    grainlink::detect::CellList::default().find_pairs(&p, &r, margin, &mut out);
    let flat: Vec<u32> = out.iter().flat_map(|&(i, j)| [i, j]).collect();
    Ok(Array2::from_shape_vec((out.len(), 2), flat).expect("shape").into_pyarray(py))
}

/// The rupture criterion `criterion_json` (a tagged dict) evaluated on an
/// (K, 3) array of loads (f_n N, f_t N, M N·m): returns (K, 5) columns
/// term 1, term 2, term 3, ζ, load factor s.
#[pyfunction]
fn evaluate_criterion<'py>(
    py: Python<'py>,
    criterion_json: &str,
    loads: PyReadonlyArray2<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c: grainlink::CriterionKind =
        serde_json::from_str(criterion_json).map_err(|e| InputError::new_err(format!("invalid criterion: {e}")))?;
    c.validate().map_err(to_py)?;
    let c = c.as_dyn();
    let l = loads.as_array();
    if l.ncols() != 3 {
        return Err(InputError::new_err(format!("invalid loads: got shape {:?}, expected (K, 3)", l.shape())));
    }
    let mut flat = Vec::with_capacity(l.nrows() * 5);
    for r in l.rows() {
        let b = grainlink::bond::BondLoads { normal_force: r[0], tangential_force: r[1], moment: r[2] };
        let t = c.terms(&b);
        flat.extend_from_slice(&[t[0], t[1], t[2], c.zeta(&t), c.load_factor(&b)]);
    }
    Ok(Array2::from_shape_vec((l.nrows(), 5), flat).expect("shape").into_pyarray(py))
}

/// Runs the lattice throughput benchmark (see `grainlink bench`); returns its
/// report as JSON. `instruction_set`: "auto" (the widest), "baseline", "avx2" or "avx512";
/// `bond_law`: a bond law's `type`, with its default parameters.
#[pyfunction]
#[pyo3(signature = (discs, steps, threads, instruction_set = "auto", bond_law = "linear_elastic_brittle"))]
fn bench_lattice(
    py: Python<'_>,
    discs: usize,
    steps: u64,
    threads: usize,
    instruction_set: &str,
    bond_law: &str,
) -> PyResult<String> {
    let isa = match instruction_set {
        "auto" => None,
        name => Some(name.parse::<grainlink::sim::InstructionSet>().map_err(|_| {
            InputError::new_err(format!(
                "invalid --instruction-set: got {name:?}, expected auto, baseline, avx2 or avx512"
            ))
        })?),
    };
    let law = grainlink::bond::BondLawKind::by_name(bond_law).map_err(to_py)?;
    check_threads(threads)?;
    if discs > MAX_GRAINS {
        return Err(InputError::new_err(format!("invalid discs: got {discs}, expected at most {MAX_GRAINS}")));
    }
    let r = guarded("bench_lattice", || {
        py.detach(|| grainlink::bench::lattice_benchmark(discs, steps, threads, isa, law)).map_err(to_py)
    })?;
    Ok(serde_json::to_string(&r).expect("report serialises"))
}

/// A random polydisperse packing by sequential deposition (grainlink::deposit):
/// returns ((N, 2) centres m, (N,) radii m).
#[pyfunction]
#[allow(clippy::type_complexity)] // the Python tuple (centres, radii), spelt out for PyO3
fn deposit<'py>(
    py: Python<'py>,
    n: usize,
    r_min: f64,
    r_max: f64,
    width: f64,
    seed: u64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>)> {
    if !(r_min > 0.0 && r_max >= r_min && r_max.is_finite()) {
        return Err(InputError::new_err(format!(
            "invalid radii: got r_min = {r_min}, r_max = {r_max}, expected 0 < r_min ≤ r_max (m)"
        )));
    }
    if !(width > 2.0 * r_max && width.is_finite()) {
        return Err(InputError::new_err(format!(
            "invalid width: got {width}, expected more than 2 r_max = {} (m)",
            2.0 * r_max
        )));
    }
    // The pile keeps a column of cells 2 r_max wide across the width, and room for n discs.
    if n > MAX_GRAINS {
        return Err(InputError::new_err(format!("invalid n: got {n}, expected at most {MAX_GRAINS} discs")));
    }
    if width / (2.0 * r_max) > MAX_GRAINS as f64 {
        return Err(InputError::new_err(format!(
            "invalid width: got {width}, expected at most {MAX_GRAINS} × 2 r_max = {:e} (m)",
            MAX_GRAINS as f64 * 2.0 * r_max
        )));
    }
    let (p, r) = guarded("deposit", || Ok(py.detach(|| grainlink::deposit::deposit(n, r_min, r_max, width, seed))))?;
    Ok((vec2_array(py, p.into_iter()), PyArray1::from_vec(py, r)))
}

/// Compacts discs of radii `radii` (m, drawn by the caller) in a region —
/// a polygon of (K, 2) `vertices` (m), or with no vertices the disc
/// `disc` = (x, y, radius) (m) — by radius expansion to the isotropic stress
/// `confining_stress` (Pa), placed at random from `seed`
/// (grainlink::genesis). Returns ((N, 2) centres m, (N,) radii m, (N,)
/// index of each grain in `radii`, a JSON report: scale, mean_stress_Pa,
/// wall_stress_Pa, stress_Pa [xx, yy, xy], kinetic_ratio, steps).
#[pyfunction]
#[pyo3(signature = (radii, vertices, disc, confining_stress, seed, tolerance = 0.02, overlap_ratio = 1e-4, kinetic_ratio = 1e-2, max_steps = 1_000_000))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn compact<'py>(
    py: Python<'py>,
    radii: PyReadonlyArray1<f64>,
    vertices: PyReadonlyArray2<f64>,
    disc: (f64, f64, f64),
    confining_stress: f64,
    seed: u64,
    tolerance: f64,
    overlap_ratio: f64,
    kinetic_ratio: f64,
    max_steps: u64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<u32>>, String)> {
    use grainlink::genesis::{CompactionSettings, Region};
    let radii = radii.as_array().to_vec();
    if radii.len() > MAX_GRAINS {
        return Err(InputError::new_err(format!(
            "invalid radii: got {} discs, expected at most {MAX_GRAINS}",
            radii.len()
        )));
    }
    if let Some(r) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return Err(InputError::new_err(format!("invalid radii: got {r}, expected finite radii > 0 (m)")));
    }
    let k = vertices.as_array().nrows();
    let region = if k == 0 {
        if !(disc.2 > 0.0 && disc.2.is_finite() && disc.0.is_finite() && disc.1.is_finite()) {
            return Err(InputError::new_err(format!("invalid disc: got {disc:?}, expected (x, y, radius > 0) (m)")));
        }
        Region::Disc { centre: Vector::new(disc.0, disc.1), radius: disc.2 }
    } else {
        let v = vec2s(&vertices, "vertices", k)?;
        if k < 3 || v.iter().any(|p| !p.is_finite()) {
            return Err(InputError::new_err(format!(
                "invalid vertices: got {k}, expected at least 3 finite vertices (m)"
            )));
        }
        Region::polygon(v)
    };
    for (name, x) in [
        ("confining_stress", confining_stress),
        ("tolerance", tolerance),
        ("overlap_ratio", overlap_ratio),
        ("kinetic_ratio", kinetic_ratio),
    ] {
        if !(x > 0.0 && x.is_finite()) {
            return Err(InputError::new_err(format!("invalid {name}: got {x}, expected a finite value > 0")));
        }
    }
    let settings = CompactionSettings {
        confining_stress,
        tolerance,
        overlap_ratio,
        kinetic_ratio,
        max_steps,
        seed,
        ..Default::default()
    };
    let c =
        guarded("compact", || py.detach(|| grainlink::genesis::compact(&radii, &region, &settings)).map_err(to_py))?;
    let report = serde_json::json!({
        "scale": c.scale, "mean_stress_Pa": c.mean_stress, "wall_stress_Pa": c.wall_stress,
        "stress_Pa": c.stress, "kinetic_ratio": c.kinetic_ratio, "steps": c.steps, "stage_steps": c.stage_steps,
    });
    Ok((
        vec2_array(py, c.position.into_iter()),
        PyArray1::from_vec(py, c.radius),
        PyArray1::from_vec(py, c.source),
        report.to_string(),
    ))
}

/// The JSON schema of the engine config (every parameter, its doc and default).
#[pyfunction]
fn config_schema() -> String {
    grainlink::config::config_schema()
}

/// The JSON schemas of the engine's reports (`BondBroken`, `EnergyReport`), by name.
#[pyfunction]
fn output_schema() -> String {
    grainlink::config::output_schema()
}

/// A bond law's stiffness along each pure path, as JSON `{tensile,
/// compressive, shear, rotational}` (N/m, N·m/rad).
#[pyfunction]
fn bond_law_stiffness(law_json: &str) -> PyResult<String> {
    let law: grainlink::BondLawKind =
        serde_json::from_str(law_json).map_err(|e| InputError::new_err(format!("invalid bond_law: {e}")))?;
    law.validate().map_err(to_py)?;
    Ok(serde_json::to_string(&law.elastic_stiffness()).expect("stiffness serialises"))
}

/// The default config, as JSON.
#[pyfunction]
fn default_config() -> String {
    serde_json::to_string(&Config::default()).expect("config serialises")
}

/// Validates a config given as JSON and returns it resolved with defaults.
#[pyfunction]
fn resolve_config(config_json: &str) -> PyResult<String> {
    let c = Config::from_json(config_json).map_err(to_py)?;
    Ok(serde_json::to_string(&c).expect("config serialises"))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Engine>()?;
    m.add_function(wrap_pyfunction!(config_schema, m)?)?;
    m.add_function(wrap_pyfunction!(output_schema, m)?)?;
    m.add_function(wrap_pyfunction!(bond_law_stiffness, m)?)?;
    m.add_function(wrap_pyfunction!(find_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_criterion, m)?)?;
    m.add_function(wrap_pyfunction!(bench_lattice, m)?)?;
    m.add_function(wrap_pyfunction!(deposit, m)?)?;
    m.add_function(wrap_pyfunction!(compact, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_config, m)?)?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_GRAINS", MAX_GRAINS)?;
    Ok(())
}
