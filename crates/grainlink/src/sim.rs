//! The simulation: state, laws and the time step (MODEL.md §6).

use crate::bond::{bond_pair_load, BondLaw, BondLawKind, BondSpec, Bonds};
use crate::boundary::{platen_contact_kinematics, platen_grain_load, Platen, PlatenContacts, PlatenSpec};
use crate::config::{Config, MAX_DT_FRACTION};
use crate::contact::{contact_pair_load, grain_contact_kinematics, ContactLaw, ContactLawKind, Contacts};
use crate::detect::CellList;
use crate::energy::{EnergyReport, Ledger};
use crate::error::{Error, Result};
use crate::events::BondBroken;
use crate::integrate::{damping_work, half_kick, kick_drift, local_damping};
use crate::math::Vec2;
use crate::rupture::{CriterionKind, RuptureCriterion};
use crate::state::{GrainSpec, Grains};
/// How often (in steps) `run` checks that the state is finite.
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
    /// 2·sqrt(m_min/k_max) and the viscous limit, whichever is smaller (s).
    pub critical_dt: f64,
    pub(crate) ledger: Ledger,
    pub(crate) initial_energy: f64,
    /// Bonds of each grain (CSR): bonds_of[bond_start[k]..bond_start[k+1]] = (other slot, bond index).
    bond_start: Vec<u32>,
    bonds_of: Vec<(u32, u32)>,
    friction: Vec<f64>,
    n_materials: usize,
    cells: CellList,
    found: Vec<(u32, u32)>,
    neighbours: Neighbours,
    /// Slots of the grains with a driven degree of freedom.
    driven: Vec<u32>,
    pub(crate) loads_ready: bool,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    pub(crate) damping: DampingBuffers,
}

/// The Verlet list: pairs within R_i + R_j + skin, not held by an intact
/// bond, and the positions when it was built.
#[derive(Clone, Debug, Default)]
struct Neighbours {
    candidates: Vec<(u32, u32)>,
    reference: Vec<Vec2>,
    skin: f64,
    valid: bool,
    rebuilds: u64,
}

impl Neighbours {
    /// Whether some grain has moved by more than half the skin since the build.
    fn stale(&self, position: &[Vec2]) -> bool {
        let limit = 0.25 * self.skin * self.skin;
        !self.valid || position.iter().zip(&self.reference).any(|(p, r)| (*p - *r).norm2() > limit)
    }
}

/// The damping loads of the last two load evaluations and the velocities at
/// the start of the step, for the energy damping removes (empty when off).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct DampingBuffers {
    force: Vec<Vec2>,
    torque: Vec<f64>,
    new_force: Vec<Vec2>,
    new_torque: Vec<f64>,
    #[serde(skip)]
    velocity: Vec<Vec2>,
    #[serde(skip)]
    angular_velocity: Vec<f64>,
    #[serde(skip)]
    partial: Vec<f64>,
}

impl Simulation {
    /// Builds a simulation: grains, bonds made from the grains' current
    /// positions (the reference state), platens, and the config. `threads`
    /// = 0 uses rayon's default. Every input is checked.
    pub fn new(config: Config, grains: &[GrainSpec], bonds: &[BondSpec], platens: &[PlatenSpec], threads: usize) -> Result<Self> {
        config.validate()?;
        if grains.is_empty() {
            return Err(Error::invalid("grains", "none", "at least one grain"));
        }
        let densities: Vec<f64> = config.materials.iter().map(|m| m.density).collect();
        let g = Grains::from_specs(grains, &densities, config.length)?;
        let b = Bonds::from_specs(bonds, &g)?;
        let p = platens
            .iter()
            .enumerate()
            .map(|(k, s)| Platen::from_spec(s, k, densities.len()))
            .collect::<Result<Vec<_>>>()?;
        let critical_dt = critical_time_step(&config, &g);
        let limit = MAX_DT_FRACTION * critical_dt;
        let dt = config.dt.unwrap_or(config.dt_fraction * critical_dt);
        if dt > limit {
            return Err(Error::TimeStepTooLarge { dt, limit, critical: critical_dt, fraction: MAX_DT_FRACTION });
        }
        let mut sim = Simulation::assemble(config, g, b, p, dt, critical_dt, threads)?;
        sim.check_overlaps()?;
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
            Some(p) if self.parallel() => p.install(|| self.dispatch_bond(n)),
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
    fn dispatch_contact<B: BondLaw>(&mut self, b: &B, n: u64) -> Result<()> {
        match self.config.contact_law {
            ContactLawKind::ViscousCoulomb(c) => self.dispatch_criterion(b, &c, n),
            ContactLawKind::CundallStrack(c) => self.dispatch_criterion(b, &c, n),
        }
    }
    fn dispatch_criterion<B: BondLaw, C: ContactLaw>(&mut self, b: &B, c: &C, n: u64) -> Result<()> {
        match self.config.criterion {
            CriterionKind::Paraboloid(k) => self.run_with(b, c, &k, n),
            CriterionKind::LinearSum(k) => self.run_with(b, c, &k, n),
            CriterionKind::SeparateThresholds(k) => self.run_with(b, c, &k, n),
            CriterionKind::MohrCoulomb(k) => self.run_with(b, c, &k, n),
        }
    }

    /// Whether the loops go parallel: more than one thread and enough grains
    /// to share out (below that, rayon's hand-off costs more than it gives).
    fn parallel(&self) -> bool {
        self.threads != 1 && self.grains.len() >= crate::par::CHUNK
    }

    fn run_with<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K, n: u64) -> Result<()> {
        // Driven degrees of freedom may have been set between runs.
        let g = &self.grains;
        self.driven.clear();
        self.driven.extend((0..g.len() as u32).filter(|&k| g.inv_mass[k as usize] == 0.0 || g.inv_inertia[k as usize] == 0.0));
        if !self.loads_ready {
            self.compute_loads(b, c, k);
            self.loads_ready = true;
        }
        for s in 0..n {
            self.step_with(b, c, k);
            if (s + 1) % FINITE_CHECK_EVERY == 0 {
                self.check_finite()?;
            }
        }
        self.check_finite()
    }

    /// One step of velocity Verlet (MODEL.md §6), in the library's order.
    fn step_with<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K) {
        let dt = self.dt;
        self.remember_velocities(); // for the work of the damping over the step
        self.ledger.external_work += 0.5 * self.driver_power() * dt; // work of drivers, first half
        let par = self.parallel();
        kick_drift(&mut self.grains, dt, par); // half kick, drift
        self.move_platens(dt);
        self.compute_loads(b, c, k); // detect, clear, bond, contact, platen loads, damping
        self.ledger.external_work += 0.5 * self.driver_power() * dt; // second half
        half_kick(&mut self.grains, dt, par);
        self.account_damping(dt, par);
        self.time += dt;
        self.step += 1;
        self.rupture_pass(b, c, k); // breaks bonds with ζ ≥ 0, emits events
    }

    fn remember_velocities(&mut self) {
        if self.config.local_damping > 0.0 {
            self.damping.velocity.clone_from(&self.grains.velocity);
            self.damping.angular_velocity.clone_from(&self.grains.angular_velocity);
        }
    }

    /// Adds the work of the damping loads over the step to the ledger.
    fn account_damping(&mut self, dt: f64, par: bool) {
        if self.config.local_damping > 0.0 {
            let d = &mut self.damping;
            let g = &self.grains;
            self.ledger.damping += damping_work(dt, &d.force, &d.torque, &d.new_force, &d.new_torque, &d.velocity, &d.angular_velocity, &g.velocity, &g.angular_velocity, &mut d.partial, par);
            std::mem::swap(&mut d.force, &mut d.new_force);
            std::mem::swap(&mut d.torque, &mut d.new_torque);
        }
    }

    /// Forces and torques at the current positions.
    fn compute_loads<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K) {
        self.detect_contacts(c);
        self.clear_platen_loads();
        self.bond_loads(b, k); // with gravity: the grains' loads start here
        self.contact_loads(c);
        self.platen_loads(c);
        if self.config.local_damping > 0.0 {
            let par = self.parallel();
            let (n, d) = (self.grains.len(), &mut self.damping);
            if d.force.len() != n {
                (d.force, d.torque, d.new_force, d.new_torque) = (vec![Vec2::ZERO; n], vec![0.0; n], vec![Vec2::ZERO; n], vec![0.0; n]);
            }
            if !self.loads_ready {
                // The first evaluation: its damping loads are those of step 0.
                local_damping(&mut self.grains, self.config.local_damping, &mut d.force, &mut d.torque, par);
            } else {
                local_damping(&mut self.grains, self.config.local_damping, &mut d.new_force, &mut d.new_torque, par);
            }
        }
    }

    /// Power of platens and driven grains on the system (W): −Σ F·v over driven
    /// degrees of freedom, F the force the system exerts on them.
    fn driver_power(&self) -> f64 {
        let mut p = 0.0;
        for w in &self.platens {
            p -= w.force.dot(w.velocity);
        }
        let g = &self.grains;
        for &k in &self.driven {
            let k = k as usize;
            if g.inv_mass[k] == 0.0 {
                p -= g.force[k].dot(g.velocity[k]);
            }
            if g.inv_inertia[k] == 0.0 {
                p -= g.torque[k] * g.angular_velocity[k];
            }
        }
        p
    }

    fn move_platens(&mut self, dt: f64) {
        for p in &mut self.platens {
            if let Some(v) = p.servo_velocity() {
                p.velocity = v;
            }
            p.point += p.velocity * dt;
            p.displacement += p.velocity * dt;
        }
    }

    /// Cell-list search, then the pairs held by an intact bond are left out.
    /// The tangential spring a contact still held when it opened is counted
    /// as dissipated by friction (in continuous time it would have slipped
    /// away as f_n → 0).
    fn detect_contacts<C: ContactLaw>(&mut self, law: &C) {
        let g = &self.grains;
        let nb = &mut self.neighbours;
        if nb.stale(&g.position) {
            let r_min = g.radius.iter().cloned().fold(f64::INFINITY, f64::min);
            nb.skin = self.config.skin_fraction * r_min;
            self.cells.find_pairs(&g.position, &g.radius, nb.skin, &mut nb.candidates);
            let (start, of, intact) = (&self.bond_start, &self.bonds_of, &self.bonds.intact);
            nb.candidates.retain(|&(i, j)| {
                !of[start[i as usize] as usize..start[i as usize + 1] as usize]
                    .iter()
                    .any(|&(other, bond)| other == j && intact[bond as usize])
            });
            nb.reference.clone_from(&g.position);
            nb.valid = true;
            nb.rebuilds += 1;
        }
        self.found.clear();
        for &(i, j) in &nb.candidates {
            let (a, b) = (i as usize, j as usize);
            let reach = g.radius[a] + g.radius[b];
            if (g.position[b] - g.position[a]).norm2() < reach * reach {
                self.found.push((i, j));
            }
        }
        let released = |m: f64| law.elastic_energy(0.0, m);
        self.ledger.friction += self.contacts.update(&self.found, released);
        self.ledger.friction += self.platen_contacts.detect(&self.platens, &self.grains.position, &self.grains.radius, released);
    }

    fn clear_platen_loads(&mut self) {
        for p in &mut self.platens {
            p.force = Vec2::ZERO;
        }
    }

    /// Bond loads (Eqs. 1, 4), computed in parallel, one slot per bond; then
    /// each grain, in parallel, sets its load to its weight plus the sum of its
    /// bonds' loads in its own fixed (CSR) order: the same bits on any number
    /// of threads. Bonds whose law fails are flagged for the rupture pass.
    fn bond_loads<B: BondLaw, K: RuptureCriterion>(&mut self, law: &B, criterion: &K) {
        let par = self.parallel();
        let g = &self.grains;
        let bonds = &mut self.bonds;
        let (bi, bj, ai, aj, d0, intact) = (&bonds.i, &bonds.j, &bonds.axis_i, &bonds.axis_j, &bonds.reference_distance, &bonds.intact);
        crate::zip_for_each!(
            par,
            [bonds.loads, bonds.pair_load, bonds.memory, bonds.dissipated, bonds.fails],
            |(b, ((((loads, pl), mem), diss), fails))| {
                if !intact[b] {
                    return;
                }
                let (i, j) = (bi[b] as usize, bj[b] as usize);
                let (a, c) = (crate::bond::BondEnd::on(g, i, ai[b]), crate::bond::BondEnd::on(g, j, aj[b]));
                let kin = crate::bond::bond_kinematics(&a, &c, d0[b]);
                let (l, d) = law.loads(&kin, mem, criterion);
                *loads = l;
                if B::DAMAGES {
                    *diss = d;
                }
                *pl = bond_pair_load(&kin, loads, g.position[i], g.position[j]);
                *fails = law.fails(mem, criterion.zeta(&criterion.terms(loads)));
            }
        );
        let gvec = Vec2::new(self.config.gravity[0], self.config.gravity[1]);
        let (start, of) = (&self.bond_start, &self.bonds_of);
        let (pl, intact, bi) = (&bonds.pair_load, &bonds.intact, &bonds.i);
        let g = &mut self.grains;
        let mass = &g.mass;
        crate::zip_for_each!(par, [g.force, g.torque], |(k, (f, t)): (usize, (&mut Vec2, &mut f64))| {
            let (mut fk, mut tk) = (gvec * mass[k], 0.0);
            for &(_, b) in &of[start[k] as usize..start[k + 1] as usize] {
                let b = b as usize;
                if intact[b] {
                    let p = &pl[b];
                    if bi[b] as usize == k {
                        fk += p.force_i;
                        tk += p.torque_i;
                    } else {
                        fk -= p.force_i;
                        tk += p.torque_j;
                    }
                }
            }
            *f = fk;
            *t = tk;
        });
        if B::DAMAGES {
            for b in 0..bonds.len() {
                if bonds.intact[b] {
                    self.ledger.damage += bonds.dissipated[b];
                }
            }
        }
    }

    /// Grain–grain contact loads (MODEL.md §5), parallel then summed in pair order.
    fn contact_loads<C: ContactLaw>(&mut self, law: &C) {
        let par = self.parallel();
        let g = &self.grains;
        let (fr, nm, dt) = (&self.friction, self.n_materials, self.dt);
        let ct = &mut self.contacts;
        let pairs = &ct.pairs;
        crate::zip_for_each!(par, [ct.kinematics, ct.loads, ct.pair_load, ct.memory], |(c, (((kin, loads), pl), mem))| {
            let (i, j) = (pairs[c].0 as usize, pairs[c].1 as usize);
            *kin = grain_contact_kinematics(
                g.position[i],
                g.radius[i],
                g.velocity[i],
                g.angular_velocity[i],
                g.position[j],
                g.radius[j],
                g.velocity[j],
                g.angular_velocity[j],
            );
            let mu = fr[g.material[i] as usize * nm + g.material[j] as usize];
            *loads = law.loads(kin, mu, mem, dt);
            *pl = contact_pair_load(kin, loads, g.position[i], g.position[j]);
        });
        let g = &mut self.grains;
        for c in 0..ct.len() {
            let (i, j) = ct.pairs[c];
            scatter(g, i as usize, j as usize, &ct.pair_load[c]);
            self.ledger.friction += ct.loads[c].dissipated;
        }
    }

    /// Grain–platen contact loads, by the same contact law.
    fn platen_loads<C: ContactLaw>(&mut self, law: &C) {
        let (fr, nm, dt) = (&self.friction, self.n_materials, self.dt);
        let pc = &mut self.platen_contacts.list;
        let g = &mut self.grains;
        for c in 0..pc.pairs.len() {
            let (w, k) = (pc.pairs[c].0 as usize, pc.pairs[c].1 as usize);
            let p = &mut self.platens[w];
            let kin = platen_contact_kinematics(p, g.position[k], g.radius[k], g.velocity[k], g.angular_velocity[k]);
            let mu = fr[p.material as usize * nm + g.material[k] as usize];
            let loads = law.loads(&kin, mu, &mut pc.memory[c], dt);
            let pl = platen_grain_load(&kin, &loads, g.position[k]);
            g.force[k] -= pl.force_i;
            g.torque[k] += pl.torque_j;
            p.force += pl.force_i;
            self.ledger.friction += loads.dissipated;
            pc.kinematics[c] = kin;
            pc.loads[c] = loads;
            pc.pair_load[c] = pl;
        }
    }

    /// The rupture pass (MODEL.md §4, §6): every intact bond whose criterion
    /// gives ζ ≥ 0 breaks for good; events in bond id order.
    fn rupture_pass<B: BondLaw, C: ContactLaw, K: RuptureCriterion>(&mut self, b: &B, c: &C, k: &K) {
        let first = self.events.len();
        let g = &self.grains;
        for n in 0..self.bonds.len() {
            if !self.bonds.intact[n] || !self.bonds.fails[n] {
                continue;
            }
            let loads = self.bonds.loads[n];
            let terms = k.terms(&loads);
            let z = k.zeta(&terms);
            let (i, j) = (self.bonds.i[n] as usize, self.bonds.j[n] as usize);
            let kin = &self.bonds.kinematics_of(n, g);
            let energy = b.elastic_energy(kin, &self.bonds.memory[n]);
            let overlap = g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm();
            self.ledger.rupture += energy - c.elastic_energy(overlap, 0.0);
            self.bonds.intact[n] = false;
            self.bonds.loads[n] = Default::default();
            self.neighbours.valid = false; // the pair may now touch as a contact
            self.events.push(BondBroken {
                time: self.time,
                step: self.step,
                bond_id: self.bonds.id[n],
                grain_i: g.id[i],
                grain_j: g.id[j],
                position: kin.contact_point,
                normal_force: loads.normal_force,
                tangential_force: loads.tangential_force,
                moment: loads.moment,
                terms,
                zeta: z,
                energy,
            });
        }
        self.events[first..].sort_by_key(|e| e.bond_id);
    }

    fn check_finite(&self) -> Result<()> {
        let g = &self.grains;
        for k in 0..g.len() {
            let bad: Option<(&'static str, String)> = if !g.position[k].is_finite() {
                Some(("position", format!("{:?}", g.position[k])))
            } else if !g.velocity[k].is_finite() {
                Some(("velocity", format!("{:?}", g.velocity[k])))
            } else if !g.angle[k].is_finite() || !g.angular_velocity[k].is_finite() {
                Some(("rotation", format!("{} rad, {} rad/s", g.angle[k], g.angular_velocity[k])))
            } else {
                None
            };
            if let Some((field, value)) = bad {
                return Err(Error::NonFinite { step: self.step, time: self.time, grain_id: g.id[k], field, value });
            }
        }
        Ok(())
    }

    /// Refuses grains overlapping by more than half the smaller radius at the
    /// start (an overlap that makes no physical sense for stiff grains).
    fn check_overlaps(&mut self) -> Result<()> {
        let g = &self.grains;
        self.cells.find_pairs(&g.position, &g.radius, 0.0, &mut self.found);
        for &(i, j) in &self.found {
            let (i, j) = (i as usize, j as usize);
            let overlap = g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm();
            let limit = 0.5 * g.radius[i].min(g.radius[j]);
            if overlap > limit {
                return Err(Error::invalid(
                    format!("overlap of grains {} and {}", g.id[i], g.id[j]),
                    format!("{overlap:e} m"),
                    format!("at most half the smaller radius, {limit:e} m"),
                ));
            }
        }
        Ok(())
    }

    /// Every energy of the system now (J), and the balance error.
    pub fn energy(&self) -> EnergyReport {
        let bl = &self.config.bond_law;
        let cl = self.config.contact_law;
        let cl = cl.as_dyn();
        let mut elastic_bonds = 0.0;
        for b in 0..self.bonds.len() {
            if self.bonds.intact[b] {
                let k = self.bonds.kinematics_of(b, &self.grains);
                elastic_bonds += bl.elastic_energy(&k, &self.bonds.memory[b]);
            }
        }
        let mut elastic_contacts = 0.0;
        for c in 0..self.contacts.len() {
            elastic_contacts += cl.elastic_energy(self.contacts.kinematics[c].overlap, self.contacts.memory[c]);
        }
        let pc = &self.platen_contacts.list;
        for c in 0..pc.len() {
            elastic_contacts += cl.elastic_energy(pc.kinematics[c].overlap, pc.memory[c]);
        }
        let gvec = Vec2::new(self.config.gravity[0], self.config.gravity[1]);
        let mut gravity = 0.0;
        for k in 0..self.grains.len() {
            gravity -= self.grains.mass[k] * gvec.dot(self.grains.position[k]);
        }
        let kinetic = self.grains.kinetic_energy();
        let l = self.ledger;
        let held: f64 = self.events.iter().map(|e| e.energy).sum();
        let total = kinetic + elastic_bonds + elastic_contacts + gravity + l.friction + l.damping + l.damage + l.rupture;
        EnergyReport {
            kinetic,
            elastic_bonds,
            elastic_contacts,
            gravity,
            friction: l.friction,
            damping: l.damping,
            bond_damage: l.damage,
            held_by_broken_bonds: held,
            rupture: l.rupture,
            external_work: l.external_work,
            balance_error: total - (self.initial_energy + l.external_work),
        }
    }

    /// Kinetic over elastic energy: small when loading is quasi-static.
    pub fn kinetic_to_elastic(&self) -> f64 {
        let e = self.energy();
        let el = e.elastic_bonds + e.elastic_contacts;
        if el > 0.0 {
            e.kinetic / el
        } else if e.kinetic > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }

    /// How many times the neighbour list was rebuilt (a measure of the skin's use).
    pub fn neighbour_rebuilds(&self) -> u64 {
        self.neighbours.rebuilds
    }

    /// Changes a platen's prescribed velocity (m/s).
    pub fn set_platen_velocity(&mut self, platen: usize, v: Vec2) -> Result<()> {
        let n = self.platens.len();
        let p = self.platens.get_mut(platen).ok_or_else(|| Error::invalid("platen", platen, format!("an index below {n}")))?;
        if !v.is_finite() {
            return Err(Error::invalid("platen velocity", format!("{v:?}"), "finite components (m/s)"));
        }
        p.velocity = v;
        Ok(())
    }
}

impl Simulation {
    /// A simulation of these parts at time 0, with its derived tables.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn assemble(config: Config, grains: Grains, bonds: Bonds, platens: Vec<Platen>, dt: f64, critical_dt: f64, threads: usize) -> Result<Self> {
        let pool = if threads > 1 {
            Some(rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| Error::invalid("threads", threads, e.to_string()))?)
        } else {
            None
        };
        let (bond_start, bonds_of) = bond_adjacency(&bonds, grains.len());
        Ok(Simulation {
            friction: config.friction_matrix(),
            n_materials: config.materials.len(),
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
            bond_start,
            bonds_of,
            cells: CellList::default(),
            found: Vec::new(),
            neighbours: Neighbours::default(),
            driven: Vec::new(),
            loads_ready: false,
            pool,
            threads,
            damping: DampingBuffers::default(),
        })
    }
}

/// Sums one pair's loads on its grains.
#[inline]
fn scatter(g: &mut Grains, i: usize, j: usize, pl: &crate::bond::PairLoad) {
    g.force[i] += pl.force_i;
    g.force[j] -= pl.force_i;
    g.torque[i] += pl.torque_i;
    g.torque[j] += pl.torque_j;
}

/// For each grain, its bonds (other grain's slot, bond index), as CSR arrays.
fn bond_adjacency(b: &Bonds, n: usize) -> (Vec<u32>, Vec<(u32, u32)>) {
    let mut count = vec![0u32; n + 1];
    for k in 0..b.len() {
        count[b.i[k] as usize + 1] += 1;
        count[b.j[k] as usize + 1] += 1;
    }
    for k in 0..n {
        count[k + 1] += count[k];
    }
    let mut cursor = count.clone();
    let mut of = vec![(0u32, 0u32); 2 * b.len()];
    for k in 0..b.len() {
        let (i, j) = (b.i[k] as usize, b.j[k] as usize);
        of[cursor[i] as usize] = (j as u32, k as u32);
        cursor[i] += 1;
        of[cursor[j] as usize] = (i as u32, k as u32);
        cursor[j] += 1;
    }
    (count, of)
}

/// The critical time step (MODEL.md §6): dt_crit = 2·sqrt(m_min / k_max) for
/// the stiffest translational spring, with the rotational modes
/// (ω² = Ψ_γ/I_min + 2 k_max/m_min) and the explicit viscous limit
/// 2 m_min / (3 c_t) of the friction viscosity taken into account.
pub fn critical_time_step(c: &Config, g: &Grains) -> f64 {
    let m_min = g.mass.iter().cloned().fold(f64::INFINITY, f64::min);
    let i_min = g.inertia.iter().cloned().fold(f64::INFINITY, f64::min);
    let cl = c.contact_law.as_dyn();
    let k_max = c.bond_law.max_stiffness().max(cl.normal_stiffness()).max(cl.tangential_stiffness());
    let k_t = c.bond_law.tangential_stiffness().max(cl.tangential_stiffness());
    let w2 = (k_max / m_min).max(c.bond_law.rotational_stiffness() / i_min + 2.0 * k_t / m_min);
    let elastic = 2.0 / w2.sqrt();
    let visc = cl.tangential_viscosity();
    if visc > 0.0 {
        elastic.min(2.0 * m_min / (3.0 * visc))
    } else {
        elastic
    }
}
