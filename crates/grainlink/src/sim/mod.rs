//! The simulation: state, laws and the time step (MODEL.md §6).
//!
//! `step_with` is the whole step; the passes it calls are in `passes.rs`
//! (the half kick and drift, contacts, platens), `bond_pass.rs` (bond loads,
//! damping, the second half kick, the next drift ahead) and
//! `rupture_pass.rs`; the Verlet lists in `neighbours.rs`, the spatial sort
//! in `sort.rs`, the energy and the checks in `inspect.rs`; the scratch and
//! derived tables in `workspace.rs`.

mod bond_block;
mod bond_chunks;
mod bond_pass;
mod hints;
mod inspect;
mod neighbours;
mod passes;
mod rupture_pass;
mod sort;
mod workspace;

pub(crate) use sort::permute;

use crate::bond::{BondLawKind, BondLawSpeedPaths, BondSpec, Bonds};
use crate::boundary::{Platen, PlatenContacts, PlatenSpec};
use crate::config::Config;
use crate::contact::{ContactLaw, ContactLawKind, Contacts};
use crate::energy::Ledger;
use crate::error::{Error, Result};
use crate::events::BondBroken;
use crate::rupture::{CriterionKind, RuptureCriterion};
use crate::state::{GrainSpec, Grains};
use workspace::Workspace;

pub use crate::simd::InstructionSet;
pub use inspect::{
    critical_time_step, gershgorin_bound, gershgorin_rows_of_pair, in_order, six_neighbour_bound, stable_time_step,
    Inertia, PairStiffness,
};

/// Grains from which the loops go parallel (4 chunks: below, rayon's
/// hand-off at each pass costs more than the second thread gives).
const PARALLEL_FROM: usize = 4 * crate::par::CHUNK;

/// How often (in steps) `run` checks that the state is finite and the
/// energy balance (each step's drift checks steps and finiteness already).
const FINITE_CHECK_EVERY: u64 = 256;

pub struct Simulation {
    pub config: Config,
    pub grains: Grains,
    pub bonds: Bonds,
    pub contacts: Contacts,
    pub platens: Vec<Platen>,
    pub platen_contacts: PlatenContacts,
    /// Every rupture so far, in order.
    pub events: Vec<BondBroken>,
    pub time: f64,
    pub step: u64,
    pub dt: f64,
    /// The stable step 2/sqrt(λ_bound) (s; `critical_time_step`), at the
    /// start (and where a run stopped because contacts lowered it).
    pub critical_dt: f64,
    pub(crate) ledger: Ledger,
    pub(crate) initial_energy: f64,
    /// The largest energy in play so far (J; see `check_energy`).
    pub(crate) energy_scale: f64,
    /// Whether the grains' forces and torques hold the loads of their
    /// current positions (false: the next run evaluates them first).
    pub(crate) loads_ready: bool,
    /// Slot of each grain in the order they were given (empty until the
    /// first spatial sort: then the identity no longer holds).
    pub(crate) input_slot: Vec<u32>,
    /// The tables derived from the state, the scratch of the passes and the
    /// values one pass leaves for the next (`workspace.rs`).
    pub(crate) work: Workspace,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    /// The vector instructions of the bond loop (the widest available).
    isa: InstructionSet,
}

impl Simulation {
    /// Builds a simulation: grains, bonds made from the grains' current
    /// positions (the reference state), platens, and the config. `threads`
    /// = 0 uses rayon's default. Every input is checked.
    pub fn new(
        config: Config,
        grains: &[GrainSpec],
        bonds: &[BondSpec],
        platens: &[PlatenSpec],
        threads: usize,
    ) -> Result<Self> {
        config.validate()?;
        if grains.is_empty() {
            return Err(Error::invalid("grains", "none", "at least one grain"));
        }
        let g = Grains::from_specs(grains, &config.densities(), config.length)?;
        let b = Bonds::from_specs(bonds, &g)?;
        Simulation::from_parts(config, g, b, platens, threads)
    }

    /// As `new`, from grains and bonds already built (for large generated
    /// samples, which need no list of specs beside the arrays). The grains
    /// must have been built with the config's densities and length.
    pub fn from_parts(config: Config, g: Grains, mut b: Bonds, platens: &[PlatenSpec], threads: usize) -> Result<Self> {
        config.validate()?;
        if g.is_empty() {
            return Err(Error::invalid("grains", "none", "at least one grain"));
        }
        if g.density != config.densities() || g.length != config.length {
            return Err(Error::invalid(
                "grains",
                "built with other densities or length",
                "the config's materials and length",
            ));
        }
        config.bond_law.bind_memory(&mut b)?; // each bond's memory, of the law's own type
        let n_materials = config.materials.len();
        let p = platens
            .iter()
            .enumerate()
            .map(|(k, s)| Platen::from_spec(s, k, n_materials))
            .collect::<Result<Vec<_>>>()?;
        let mut sim = Simulation::assemble(config, g, b, p, f64::NAN, f64::NAN, threads)?;
        sim.set_time_step()?;
        sim.check_overlaps()?;
        if sim.sorts() {
            sim.spatial_sort();
        }
        sim.run(0)?;
        let e = sim.energy();
        sim.initial_energy = e.kinetic + e.elastic_bonds + e.elastic_contacts + e.gravity;
        Ok(sim)
    }

    /// Advances `n` steps. The laws are matched once here; the loop inside
    /// is compiled for each combination. Checks the state stays finite.
    pub fn run(&mut self, n: u64) -> Result<()> {
        let pool = self.pool.take();
        let r = match &pool {
            Some(p) if self.parallel() => p.install(|| crate::par::with_team(|| self.dispatch_bond(n))),
            _ => self.dispatch_bond(n),
        };
        self.pool = pool;
        r
    }

    fn dispatch_bond(&mut self, n: u64) -> Result<()> {
        match self.config.bond_law {
            BondLawKind::LinearElasticBrittle(b) => self.dispatch_contact(&b, n),
            BondLawKind::LinearSoftening(b) => self.dispatch_contact(&b, n),
        }
    }
    fn dispatch_contact<B: BondLawSpeedPaths + Copy>(&mut self, b: &B, n: u64) -> Result<()> {
        match self.config.contact_law {
            ContactLawKind::ViscousCoulomb(c) => self.dispatch_criterion(b, &c, n),
            ContactLawKind::CundallStrack(c) => self.dispatch_criterion(b, &c, n),
        }
    }
    fn dispatch_criterion<B: BondLawSpeedPaths + Copy, C: ContactLaw>(&mut self, b: &B, c: &C, n: u64) -> Result<()> {
        match self.config.criterion {
            CriterionKind::Paraboloid(k) => self.run_with(b, c, &k, n),
            CriterionKind::LinearSum(k) => self.run_with(b, c, &k, n),
            CriterionKind::SeparateThresholds(k) => self.run_with(b, c, &k, n),
            CriterionKind::MohrCoulomb(k) => self.run_with(b, c, &k, n),
        }
    }

    /// The vector instructions the bond loop runs with.
    pub fn instruction_set(&self) -> InstructionSet {
        self.isa
    }

    /// Runs the bond loop with these vector instructions (the results are
    /// the same bits on each; for tests and benchmarks). Refused when the
    /// processor does not have them.
    pub fn set_instruction_set(&mut self, isa: InstructionSet) -> Result<()> {
        if !isa.available() {
            return Err(Error::invalid("instruction_set", format!("{isa:?}"), "an instruction set this processor has"));
        }
        self.isa = isa;
        Ok(())
    }

    /// Whether the loops go parallel: more than one thread and enough grains
    /// to share out (below that, rayon's hand-off costs more than it gives).
    fn parallel(&self) -> bool {
        self.threads > 1 && self.grains.len() >= PARALLEL_FROM
    }

    /// Whether grains are sorted in space from time to time.
    fn sorts(&self) -> bool {
        self.config.sort_interval > 0 && self.grains.len() >= crate::par::CHUNK
    }

    fn run_with<B: BondLawSpeedPaths + Copy, C: ContactLaw, K: RuptureCriterion + Copy>(
        &mut self,
        b: &B,
        c: &C,
        k: &K,
        n: u64,
    ) -> Result<()> {
        self.find_driven(); // driven degrees of freedom may have been set between runs
        if !self.loads_ready {
            self.initial_loads(b, c, k);
            self.loads_ready = true;
        }
        for s in 0..n {
            // The next step's kick and drift may start in this step's bond
            // pass, unless the state must be whole after it: the last step,
            // before a spatial sort or a check, or with driven grains (their
            // loads, which the drift resets, give the drivers' power).
            let sort_after = self.sorts() && (self.step + 1).is_multiple_of(self.config.sort_interval);
            // Every FINITE_CHECK_EVERY steps of the run as a whole (runs of
            // a step at a time are checked too).
            let check_after = (self.step + 1).is_multiple_of(FINITE_CHECK_EVERY);
            let drift_ahead = s + 1 < n && !sort_after && !check_after && self.work.driven.is_empty();
            self.step_with(b, c, k, drift_ahead)?;
            if let Some(e) = self.work.time_step_breach.take() {
                return Err(e); // the contacts made lowered the stable step below dt / MAX_DT_FRACTION
            }
            if sort_after {
                self.spatial_sort();
            }
            if check_after {
                self.check_finite()?;
                self.check_energy()?;
            }
        }
        self.check_finite()
    }

    /// One step of velocity Verlet (MODEL.md §6), in the library's order;
    /// `drift_ahead`: the bond pass may begin the next step (`bond_pass`).
    /// Stops (an error naming step, grain and quantity) when a platen or a
    /// grain moves a radius or more in the step, or goes non-finite.
    fn step_with<B: BondLawSpeedPaths + Copy, C: ContactLaw, K: RuptureCriterion + Copy>(
        &mut self,
        b: &B,
        c: &C,
        k: &K,
        drift_ahead: bool,
    ) -> Result<()> {
        let dt = self.dt;
        // First half: v += dt/2 F/m, x += dt v (the drivers move first).
        self.ledger.external_work += 0.5 * self.driver_power() * dt; // drivers' work over the first half
        self.ledger.damping += std::mem::take(&mut self.work.pending_damping); // damping's, known with the loads
        self.move_platens(dt);
        self.check_platen_steps()?;
        let step2 = self.kick_drift(); // skips the chunks the last bond pass drifted ahead; loads := weight
        if !(step2 < self.work.step_limit2) {
            self.check_grain_steps()?; // NaN, or a step of a radius or more: which grain
        }
        // The loads at the new positions, on the weight.
        self.detect_contacts(c, step2);
        self.contact_loads(c);
        self.platen_loads(c);
        // Second half, fused per chunk of grains in the bond pass: bond
        // loads, damping, v += dt/2 F/m; then, `drift_ahead`, the next step's
        // first half of the chunk.
        self.bond_pass(b, k, true, drift_ahead);
        self.ledger.external_work += 0.5 * self.driver_power() * dt; // drivers' work over the second half
        self.time += dt;
        self.step += 1;
        if std::mem::take(&mut self.work.any_fails) {
            self.rupture_pass(b, c, k); // breaks the flagged bonds, emits their events
        }
        Ok(())
    }

    /// Forces and torques at the current positions, before a run's first
    /// step (grains may have been moved by other means since the last
    /// loads): the weight, contacts (detected), platens, bonds and the
    /// damping, without a kick.
    fn initial_loads<B: BondLawSpeedPaths + Copy, C: ContactLaw, K: RuptureCriterion + Copy>(
        &mut self,
        b: &B,
        c: &C,
        k: &K,
    ) {
        self.reset_loads();
        self.detect_contacts(c, f64::INFINITY);
        self.contact_loads(c);
        self.platen_loads(c);
        self.bond_pass(b, k, false, false);
    }

    fn find_driven(&mut self) {
        let g = &self.grains;
        self.work.driven.clear();
        self.work
            .driven
            .extend((0..g.len() as u32).filter(|&k| g.inv_mass[k as usize] == 0.0 || !g.rotates[k as usize]));
    }

    /// Power of platens and driven grains on the system (W): −Σ F·v over driven
    /// degrees of freedom, F the force the system exerts on them.
    fn driver_power(&self) -> f64 {
        let mut p = 0.0;
        for w in &self.platens {
            p -= w.force.dot(w.velocity);
        }
        let g = &self.grains;
        for &k in &self.work.driven {
            let k = k as usize;
            if g.inv_mass[k] == 0.0 {
                p -= g.force[k].dot(g.velocity[k]);
            }
            if !g.rotates[k] {
                p -= g.torque[k] * g.angular_velocity[k];
            }
        }
        p
    }

    fn move_platens(&mut self, dt: f64) {
        for p in &mut self.platens {
            if let Some(v) = p.servo_velocity(dt) {
                p.velocity = v;
            }
            p.point += p.velocity * dt;
            p.displacement += p.velocity * dt;
        }
    }

    /// A simulation of these parts at time 0, with its derived tables.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn assemble(
        config: Config,
        grains: Grains,
        bonds: Bonds,
        platens: Vec<Platen>,
        dt: f64,
        critical_dt: f64,
        threads: usize,
    ) -> Result<Self> {
        // threads = 0: rayon's default (RAYON_NUM_THREADS, else one per core).
        let pool = if threads != 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| Error::invalid("threads", threads, e.to_string()))?,
            )
        } else {
            None
        };
        let threads = pool.as_ref().map_or(1, |p| p.current_num_threads());
        let r_min = grains.radius.iter().copied().fold(f64::INFINITY, f64::min);
        let mut first_bond = Vec::new();
        neighbours::first_bond_of(&bonds, grains.len(), &mut first_bond);
        let (friction, n_materials) = (config.friction_matrix(), config.materials.len());
        Ok(Simulation {
            config,
            grains,
            bonds,
            contacts: Contacts::default(),
            platens,
            platen_contacts: PlatenContacts::default(),
            events: Vec::new(),
            time: 0.0,
            step: 0,
            dt,
            critical_dt,
            ledger: Ledger::default(),
            initial_energy: 0.0,
            energy_scale: 0.0,
            loads_ready: false,
            input_slot: Vec::new(),
            work: Workspace::new(first_bond, friction, n_materials, r_min * r_min),
            pool,
            threads,
            isa: InstructionSet::detect(),
        })
    }
}
