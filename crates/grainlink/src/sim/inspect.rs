//! The energy of the system, the checks of the state, and accessors.

use super::Simulation;
use crate::bond::Bonds;
use crate::config::{Config, MAX_DT_FRACTION};
use crate::energy::EnergyReport;
use crate::error::{Error, Result};
use crate::math::Vector;
use crate::state::Grains;

/// What is not finite in grain k's state, if anything: the quantity and its value.
fn non_finite(g: &Grains, k: usize) -> Option<(&'static str, String)> {
    if !g.position[k].is_finite() {
        Some(("position", format!("{:?}", g.position[k])))
    } else if !g.velocity[k].is_finite() {
        Some(("velocity", format!("{:?}", g.velocity[k])))
    } else if !g.angle[k].is_finite() || !g.angular_velocity[k].is_finite() {
        Some(("rotation", format!("{} rad, {} rad/s", g.angle[k], g.angular_velocity[k])))
    } else if !g.force[k].is_finite() || !g.torque[k].is_finite() {
        Some(("load", format!("{:?} N, {} N·m", g.force[k], g.torque[k])))
    } else {
        None
    }
}

impl Simulation {
    /// An error naming the non-finite grain of smallest id (and how many
    /// others there are), at this step and time; Ok when all are finite.
    fn find_non_finite(&self, step: u64, time: f64) -> Result<()> {
        let g = &self.grains;
        let mut first: Option<(u64, &'static str, String)> = None;
        let mut count = 0;
        for k in 0..g.len() {
            if let Some((field, value)) = non_finite(g, k) {
                count += 1;
                if first.as_ref().is_none_or(|f| g.id[k] < f.0) {
                    first = Some((g.id[k], field, value));
                }
            }
        }
        match first {
            Some((grain_id, field, value)) => {
                Err(Error::NonFinite { step, time, grain_id, field, value, others: count - 1 })
            }
            None => Ok(()),
        }
    }

    /// The state after a step is finite (positions, velocities, rotations, loads).
    pub(super) fn check_finite(&self) -> Result<()> {
        self.find_non_finite(self.step, self.time)
    }

    /// After the drift of the step being made (`self.step + 1`), when its
    /// largest squared step was NaN or not below the smallest radius²: the
    /// non-finite grain of smallest id, else the grain that moved its own
    /// radius or more (the largest such step over radius), else Ok.
    #[cold]
    pub(super) fn check_grain_steps(&self) -> Result<()> {
        let (step, time) = (self.step + 1, self.time + self.dt);
        self.find_non_finite(step, time)?;
        let g = &self.grains;
        let mut worst: Option<(f64, usize)> = None;
        for k in 0..g.len() {
            let d = (g.velocity[k] * self.dt).norm();
            let ratio = d / g.radius[k];
            if ratio >= 1.0 && worst.is_none_or(|(r, j)| ratio > r || (ratio == r && g.id[k] < g.id[j])) {
                worst = Some((ratio, k));
            }
        }
        match worst {
            Some((_, k)) => Err(Error::Diverged {
                step,
                time,
                subject: format!("grain id {}", g.id[k]),
                quantity: "step",
                value: format!(
                    "{:e} m (velocity ({:e}, {:e}) m/s, dt = {:e} s)",
                    (g.velocity[k] * self.dt).norm(),
                    g.velocity[k].x,
                    g.velocity[k].y,
                    self.dt
                ),
                expected: format!("less than its radius, {:e} m, in one step", g.radius[k]),
            }),
            None => Ok(()),
        }
    }

    /// After the platens moved in the step being made: each moved less
    /// than the smallest grain radius (a few platens: cheap every step).
    pub(super) fn check_platen_steps(&self) -> Result<()> {
        for (k, p) in self.platens.iter().enumerate() {
            let d = p.velocity * self.dt;
            if !(d.norm2() < self.work.step_limit2) {
                return Err(Error::Diverged {
                    step: self.step + 1,
                    time: self.time + self.dt,
                    subject: format!("platen {k}"),
                    quantity: "step",
                    value: format!(
                        "{:e} m (velocity ({:e}, {:e}) m/s, dt = {:e} s)",
                        d.norm(),
                        p.velocity.x,
                        p.velocity.y,
                        self.dt
                    ),
                    expected: format!(
                        "less than the smallest grain radius, {:e} m, in one step",
                        self.work.step_limit2.sqrt()
                    ),
                });
            }
        }
        Ok(())
    }

    /// The energy balance (Config::max_energy_error): |balance error| at
    /// most that fraction of the energy in play, the largest so far at these
    /// checks of kinetic + elastic + |gravity potential| + dissipated +
    /// |external work| + |bonds' non-potential work| + |initial energy| (J),
    /// and never less than the
    /// `energy_noise_floor` (a sample at rest holds ~1e-28 J of round-off,
    /// which is no energy in play). O(N + M), every FINITE_CHECK_EVERY
    /// steps; 0 switches it off.
    pub(super) fn check_energy(&mut self) -> Result<()> {
        let bound = self.config.max_energy_error;
        if bound == 0.0 {
            return Ok(());
        }
        let e = self.energy();
        let in_play = e.kinetic.abs()
            + e.elastic_bonds.abs()
            + e.elastic_contacts.abs()
            + e.gravity.abs()
            + e.friction.abs()
            + e.damping.abs()
            + e.bond_damage.abs()
            + e.rupture.abs()
            + e.external_work.abs()
            + e.bond_work.abs()
            + self.initial_energy.abs();
        let r_min = self.work.step_limit2.sqrt(); // the smallest radius, kept for the step check
        let floor = energy_noise_floor(self.grains.len(), self.config.contact_law.as_dyn().normal_stiffness(), r_min);
        self.energy_scale = self.energy_scale.max(in_play).max(floor);
        let err = e.balance_error;
        if !(err.abs() <= bound * self.energy_scale) {
            return Err(Error::Diverged {
                step: self.step,
                time: self.time,
                subject: "energy balance".into(),
                quantity: "error",
                value: format!(
                    "{err:e} J ({:e} of the energy in play, {:e} J; kinetic {:e} J, external work {:e} J)",
                    err.abs() / self.energy_scale,
                    self.energy_scale,
                    e.kinetic,
                    e.external_work
                ),
                expected: format!("at most max_energy_error = {bound:e} of the energy in play"),
            });
        }
        Ok(())
    }

    /// Refuses grains overlapping by more than half the smaller radius at the
    /// start (an overlap that makes no physical sense for stiff grains).
    pub(super) fn check_overlaps(&mut self) -> Result<()> {
        let g = &self.grains;
        let too_deep = |i: u32, j: u32| {
            let (i, j) = (i as usize, j as usize);
            g.radius[i] + g.radius[j] - (g.position[j] - g.position[i]).norm() > 0.5 * g.radius[i].min(g.radius[j])
        };
        crate::detect::CellList::default().find_pairs_where(
            &g.position,
            &g.radius,
            0.0,
            too_deep,
            &mut self.work.found,
        );
        for &(i, j) in &self.work.found {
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

    /// Sets the time step at the start: the stable step of the bonds and of
    /// the pairs and platens touching now; dt is the config's, or
    /// `dt_fraction` of the stable step; above `MAX_DT_FRACTION` of it, refused.
    pub(super) fn set_time_step(&mut self) -> Result<()> {
        let g = &self.grains;
        let (bonds, first_bond) = (&self.bonds, &self.work.first_bond);
        let unbonded = |i: u32, j: u32| {
            !(first_bond[i as usize] as usize..first_bond[i as usize + 1] as usize)
                .any(|b| bonds.j[b] == j && bonds.intact[b])
        };
        crate::detect::CellList::default().find_pairs_where(
            &g.position,
            &g.radius,
            0.0,
            unbonded,
            &mut self.work.found,
        );
        let mut platen_pairs = Vec::new();
        for (w, p) in self.platens.iter().enumerate() {
            platen_pairs.extend(
                (0..g.len()).filter(|&k| p.distance(g.position[k]) < g.radius[k]).map(|k| (w as u32, k as u32)),
            );
        }
        self.critical_dt =
            critical_time_step(&self.config, g, bonds, &self.work.found, &platen_pairs, &mut self.work.stability_rows);
        self.work.found.clear();
        self.dt = self.config.dt.unwrap_or(self.config.dt_fraction * self.critical_dt);
        let limit = MAX_DT_FRACTION * self.critical_dt;
        if !(self.dt <= limit) {
            return Err(Error::TimeStepTooLarge {
                dt: self.dt,
                limit,
                critical: self.critical_dt,
                fraction: MAX_DT_FRACTION,
                step: None,
            });
        }
        Ok(())
    }

    /// The Gershgorin rows of the intact bonds alone, per grain (at the start
    /// and at each rebuild of the neighbour lists, which a rupture, a spatial
    /// sort or a restart brings).
    pub(super) fn bond_rows_of_intact_bonds(&mut self) {
        gershgorin_bound(&self.config, &self.grains, &self.bonds, &[], &[], &mut self.work.stability_rows);
        self.work.contact_rows.clear();
        self.work.contact_rows.resize(self.grains.len(), [0.0; 2]);
    }

    /// Each step, once the contacts are known: whether a grain's Gershgorin
    /// row, its bonds' and its contacts' (`gershgorin_rows_of_pair`), passes
    /// λ_accepted = (2 MAX_DT_FRACTION / dt)², the bound at which dt would be
    /// MAX_DT_FRACTION × 2/sqrt(λ). If it does, the run stops after this step
    /// with `Error::TimeStepTooLarge` (`step` set, the stable step of this
    /// step's bonds and contacts): it never goes on at a step the start would
    /// have refused. O(contacts); the six-neighbour floor does not change
    /// during a run, and was checked at the start.
    pub(super) fn check_contact_stiffness(&mut self) {
        let lambda_accepted = (2.0 * MAX_DT_FRACTION / self.dt).powi(2);
        let contact = PairStiffness::of_contact(self.config.contact_law.as_dyn());
        let (g, rows, extra) = (&self.grains, &self.work.stability_rows, &mut self.work.contact_rows);
        let (pairs, platen_pairs) = (&self.contacts.pairs, &self.platen_contacts.list.pairs);
        for &(i, j) in pairs {
            let (i, j) = (i as usize, j as usize);
            let (a, b) = (Inertia::of(g, i), Inertia::of(g, j));
            let (ri, rj) = (gershgorin_rows_of_pair(contact, a, Some(b)), gershgorin_rows_of_pair(contact, b, Some(a)));
            extra[i] = [extra[i][0] + ri[0], extra[i][1] + ri[1]];
            extra[j] = [extra[j][0] + rj[0], extra[j][1] + rj[1]];
        }
        for &(_, k) in platen_pairs {
            let r = gershgorin_rows_of_pair(contact, Inertia::of(g, k as usize), None);
            extra[k as usize] = [extra[k as usize][0] + r[0], extra[k as usize][1] + r[1]];
        }
        let row = |k: usize| (rows[k][0] + extra[k][0]).max(rows[k][1] + extra[k][1]);
        let touched = pairs.iter().flat_map(|&(i, j)| [i, j]).chain(platen_pairs.iter().map(|&(_, k)| k));
        let lambda = touched.clone().fold(0.0f64, |m, k| m.max(row(k as usize)));
        if lambda > lambda_accepted && self.work.time_step_breach.is_none() {
            // The stable step of this step's bonds and contacts (with the floor).
            let lambda = rows.iter().enumerate().fold(lambda, |m, (k, _)| m.max(row(k))).max(six_neighbour_bound(
                &self.config,
                g,
                &self.bonds,
            ));
            self.critical_dt = stable_time_step(lambda);
            let limit = MAX_DT_FRACTION * self.critical_dt;
            self.work.time_step_breach = Some(Error::TimeStepTooLarge {
                dt: self.dt,
                limit,
                critical: self.critical_dt,
                fraction: MAX_DT_FRACTION,
                step: Some(self.step + 1),
            });
        }
        for k in touched {
            extra[k as usize] = [0.0; 2];
        }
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
                elastic_bonds += bl.elastic_energy(&k, &self.bonds, b) * self.bonds.stiffness_factor_of(b);
            }
        }
        let mut elastic_contacts = 0.0;
        for c in 0..self.contacts.len() {
            elastic_contacts += cl.elastic_energy(self.contacts.kinematics[c].overlap, &self.contacts.memory[c]);
        }
        let pc = &self.platen_contacts.list;
        for c in 0..pc.len() {
            elastic_contacts += cl.elastic_energy(pc.kinematics[c].overlap, &pc.memory[c]);
        }
        let gvec = self.config.gravity_vector();
        let mut gravity = 0.0;
        for k in 0..self.grains.len() {
            gravity -= self.grains.mass(k) * gvec.dot(self.grains.position[k]);
        }
        let kinetic = self.grains.kinetic_energy();
        let l = self.ledger;
        let held: f64 = self.events.iter().map(|e| e.energy).sum();
        let total =
            kinetic + elastic_bonds + elastic_contacts + gravity + l.friction + l.damping + l.damage + l.rupture;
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
            bond_work: l.bond_work,
            balance_error: total - (self.initial_energy + l.external_work + l.bond_work),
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
        self.work.neighbours.rebuilds
    }

    /// Sets the velocity (m/s) and angular velocity (rad/s) of the grain of
    /// this id: a driven grain's prescribed motion, or a kick of a free one,
    /// whose change of kinetic energy is booked as external work (the
    /// energy balance, and its divergence check, count it as done from outside).
    pub fn set_grain_velocity(&mut self, id: u64, v: Vector, angular: f64) -> Result<()> {
        let k = self.grains.slot_of(id).ok_or_else(|| Error::invalid("grain id", id, "the id of an existing grain"))?;
        if !(v.is_finite() && angular.is_finite()) {
            return Err(Error::invalid(
                format!("velocity of grain id {id}"),
                format!("({}, {}, {angular})", v.x, v.y),
                "finite values",
            ));
        }
        let g = &mut self.grains;
        let mut work = 0.0;
        if g.inv_mass[k] > 0.0 {
            work += 0.5 * g.mass(k) * (v.norm2() - g.velocity[k].norm2());
        }
        if g.rotates[k] {
            work += 0.5 * g.inertia(k) * (angular * angular - g.angular_velocity[k] * g.angular_velocity[k]);
        }
        self.ledger.external_work += work;
        g.velocity[k] = v;
        g.angular_velocity[k] = angular;
        Ok(())
    }

    /// Changes a platen's prescribed velocity (m/s).
    pub fn set_platen_velocity(&mut self, platen: usize, v: Vector) -> Result<()> {
        let n = self.platens.len();
        let p = self
            .platens
            .get_mut(platen)
            .ok_or_else(|| Error::invalid("platen", platen, format!("an index below {n}")))?;
        if !v.is_finite() {
            return Err(Error::invalid("platen velocity", format!("{v:?}"), "finite components (m/s)"));
        }
        p.velocity = v;
        Ok(())
    }

    /// Changes the target compressive force (N) of a force-controlled
    /// platen's servo (a biaxial test keeps a lateral stress as the sample's
    /// height changes); an error for a velocity-controlled platen.
    pub fn set_platen_target(&mut self, platen: usize, force: f64) -> Result<()> {
        let n = self.platens.len();
        let p = self
            .platens
            .get_mut(platen)
            .ok_or_else(|| Error::invalid("platen", platen, format!("an index below {n}")))?;
        if !force.is_finite() {
            return Err(Error::invalid("platen target", force, "a finite force (N)"));
        }
        match &mut p.control {
            crate::boundary::PlatenControl::Force { target, .. } => *target = force,
            crate::boundary::PlatenControl::ContactServo { target, .. } => *target = force,
            crate::boundary::PlatenControl::Velocity => {
                return Err(Error::invalid(format!("platen {platen} control"), "velocity", "a force-controlled platen"))
            }
        }
        Ok(())
    }
}

/// The stiffnesses of one pair interaction that enter the stability bound:
/// the largest translational one max(k_n, k_t) (the norm of the pair's
/// 2×2 translational block k_n n nᵀ + k_t t tᵀ), the tangential k_t and the
/// rotational k_γ (N/m, N/m, N·m/rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairStiffness {
    pub translational: f64,
    pub tangential: f64,
    pub rotational: f64,
}

impl PairStiffness {
    /// An intact bond of the law (its stiffest normal branch, compression for the paper's).
    pub fn of_bond(law: &crate::bond::BondLawKind) -> Self {
        PairStiffness {
            translational: law.max_stiffness(),
            tangential: law.tangential_stiffness(),
            rotational: law.rotational_stiffness(),
        }
    }
    /// A contact of the law (grain–grain or grain–platen): no moment.
    pub fn of_contact(law: &dyn crate::contact::ContactLaw) -> Self {
        let (n, t) = (law.normal_stiffness(), law.tangential_stiffness());
        PairStiffness { translational: n.max(t), tangential: t, rotational: 0.0 }
    }
    /// Every stiffness × `c` (a bond of stiffness factor c).
    pub fn scaled(self, c: f64) -> Self {
        PairStiffness {
            translational: self.translational * c,
            tangential: self.tangential * c,
            rotational: self.rotational * c,
        }
    }
    /// The stiffer of the two in each entry.
    pub fn max(self, o: Self) -> Self {
        PairStiffness {
            translational: self.translational.max(o.translational),
            tangential: self.tangential.max(o.tangential),
            rotational: self.rotational.max(o.rotational),
        }
    }
}

/// One grain's side of a pair in the stability bound: mass m (kg), moment of
/// inertia I (kg·m²) and the lever arm R from its centre to the pair's point (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub inertia: f64,
    pub radius: f64,
}

impl Inertia {
    /// Grain `k` as stored; driven degrees of freedom are counted with their
    /// mass, as if free (see `gershgorin_bound`).
    pub fn of(g: &Grains, k: usize) -> Self {
        Inertia { mass: g.mass(k), inertia: g.inertia(k), radius: g.radius[k] }
    }
}

/// What one pair interaction adds to grain i's two Gershgorin rows
/// [translation, rotation] of M^{-1/2} K M^{-1/2} (1/s²), `j` its partner
/// grain (`None`: a rigid platen, which has no degree of freedom).
///
/// The pair's stiffness, linearised about its unloaded state (MODEL.md §2–3:
/// d_n = (u_j − u_i)·n, d_t = (u_j − u_i)·t − R_i θ_i − R_j θ_j, γ = θ_i − θ_j,
/// U = ½k_n d_n² + ½k_t d_t² + ½k_γ γ²) has the blocks
///   K_{u_i u_i} = −K_{u_i u_j} = k_n n nᵀ + k_t t tᵀ   (norm max(k_n, k_t)),
///   K_{u_i θ_i} = k_t R_i t,  K_{u_i θ_j} = k_t R_j t,  K_{θ_i u_j} = −k_t R_i tᵀ,
///   K_{θ_i θ_i} = k_t R_i² + k_γ,  K_{θ_i θ_j} = k_t R_i R_j − k_γ.
/// A block row's sum of block norms, each scaled by 1/sqrt(m_p m_q), is
///   translation: k/m_i + k/√(m_i m_j) + k_t R_i/√(m_i I_i) + k_t R_j/√(m_i I_j),
///   rotation:    (k_t R_i² + k_γ)/I_i + |k_t R_i R_j − k_γ|/√(I_i I_j)
///                + k_t R_i/√(I_i m_i) + k_t R_i/√(I_i m_j),
/// with k = max(k_n, k_t). Norms of 2×2 blocks and their sums do not depend
/// on the directions n, t: the bound is the same for a sample turned any way.
/// The geometric stiffness of a loaded pair, f/|C_iC_j| (1500 N / 8 mm =
/// 1.9e5 N/m at the paper's traction threshold, 0.1% of k_n), is left out.
#[inline]
pub fn gershgorin_rows_of_pair(s: PairStiffness, i: Inertia, j: Option<Inertia>) -> [f64; 2] {
    let (k, kt, kg) = (s.translational, s.tangential, s.rotational);
    let own = [
        k / i.mass + kt * i.radius / (i.mass * i.inertia).sqrt(),
        (kt * i.radius * i.radius + kg) / i.inertia + kt * i.radius / (i.inertia * i.mass).sqrt(),
    ];
    match j {
        None => own,
        Some(j) => [
            own[0] + k / (i.mass * j.mass).sqrt() + kt * j.radius / (i.mass * j.inertia).sqrt(),
            own[1]
                + (kt * i.radius * j.radius - kg).abs() / (i.inertia * j.inertia).sqrt()
                + kt * i.radius / (i.inertia * j.mass).sqrt(),
        ],
    }
}

/// A bound λ_bound ≥ λ_max of M^{-1/2} K M^{-1/2} (1/s²), K the stiffness of
/// every intact bond (at its stiffest normal branch) and every pair in
/// `pairs` and `platen_pairs` (as contacts of the contact law), M the grains'
/// masses and moments of inertia: the largest Gershgorin row sum, by blocks
/// of each grain's translation (2 rows) and rotation (1 row) (Feingold &
/// Varga 1962: an eigenvalue λ of a symmetric matrix with blocks A_pq
/// satisfies λ ≤ λ_max(A_pp) + Σ_{q≠p} ‖A_pq‖ for some block p; each
/// ‖A_pq‖ and λ_max(A_pp) ≤ Σ over interactions of their blocks' norms,
/// `gershgorin_rows_of_pair`). Driven degrees of freedom are counted as
/// free: the matrix of the free ones is a principal submatrix, whose
/// λ_max is no larger (Cauchy interlacing), so the bound holds whichever
/// grains are driven, and does not change when that changes between runs.
/// `rows` is scratch, one [translation, rotation] per grain (no allocation
/// once sized).
pub fn gershgorin_bound(
    c: &Config,
    g: &Grains,
    bonds: &Bonds,
    pairs: &[(u32, u32)],
    platen_pairs: &[(u32, u32)],
    rows: &mut Vec<[f64; 2]>,
) -> f64 {
    rows.clear();
    rows.resize(g.len(), [0.0; 2]);
    let mut add = |s: PairStiffness, i: usize, j: usize| {
        let (a, b) = (Inertia::of(g, i), Inertia::of(g, j));
        let (ri, rj) = (gershgorin_rows_of_pair(s, a, Some(b)), gershgorin_rows_of_pair(s, b, Some(a)));
        for r in 0..2 {
            rows[i][r] += ri[r];
            rows[j][r] += rj[r];
        }
    };
    let bond = PairStiffness::of_bond(&c.bond_law);
    for b in 0..bonds.len() {
        if bonds.intact[b] {
            let s = if bonds.stiffness_factor.is_empty() { bond } else { bond.scaled(bonds.stiffness_factor[b]) };
            add(s, bonds.i[b] as usize, bonds.j[b] as usize);
        }
    }
    let contact = PairStiffness::of_contact(c.contact_law.as_dyn());
    for &(i, j) in pairs {
        add(contact, i as usize, j as usize);
    }
    for &(_, k) in platen_pairs {
        let r = gershgorin_rows_of_pair(contact, Inertia::of(g, k as usize), None);
        rows[k as usize][0] += r[0];
        rows[k as usize][1] += r[1];
    }
    rows.iter().fold(0.0, |m, r| m.max(r[0]).max(r[1]))
}

/// How many pair interactions of grains alike a grain can have at once: the
/// kissing number of equal discs in the plane.
pub const NEIGHBOURS_OF_EQUAL_DISCS: f64 = 6.0;

/// The Gershgorin bound (1/s²) of the lightest grain with six neighbours like
/// itself, each held by the stiffer of the bond and the contact laws in
/// every entry: `NEIGHBOURS_OF_EQUAL_DISCS` × `gershgorin_rows_of_pair`.
/// No packing of equal discs exceeds it whatever contacts come and go, so
/// the limit is not lowered by contacts made during the run in such samples.
/// With stiffness factors, the bond law's stiffnesses × the largest factor.
pub fn six_neighbour_bound(c: &Config, g: &Grains, bonds: &Bonds) -> f64 {
    let lightest = (0..g.len()).min_by(|&a, &b| g.mass(a).total_cmp(&g.mass(b)));
    let Some(k) = lightest else { return 0.0 };
    let stiffest = bonds.stiffness_factor.iter().fold(0.0f64, |m, &f| m.max(f));
    let bond = if bonds.stiffness_factor.is_empty() {
        PairStiffness::of_bond(&c.bond_law)
    } else {
        PairStiffness::of_bond(&c.bond_law).scaled(stiffest)
    };
    let s = bond.max(PairStiffness::of_contact(c.contact_law.as_dyn()));
    let me = Inertia::of(g, k);
    let r = gershgorin_rows_of_pair(s, me, Some(me));
    NEIGHBOURS_OF_EQUAL_DISCS * r[0].max(r[1])
}

/// The stable time step of velocity Verlet for a linear system of largest
/// eigenvalue at most `lambda` (1/s²): dt_stable = 2/sqrt(λ) (the leapfrog
/// is stable for ω dt < 2 on every mode, ω² ≤ λ) (s; ∞ when λ = 0).
#[inline]
pub fn stable_time_step(lambda: f64) -> f64 {
    2.0 / lambda.sqrt()
}

/// The stable time step (s) of the sample now (docs/theory.md § time step):
/// 2/sqrt(λ_bound) with λ_bound the larger of the network's Gershgorin bound
/// (`gershgorin_bound`: intact bonds, and the contacts `pairs` (grain slots)
/// and `platen_pairs` (platen, grain slot)) and the bound of a lightest grain with six neighbours
/// (`six_neighbour_bound`). The force–velocity friction adds no limit: it
/// is taken at the sliding velocity after the step (backward Euler,
/// `regularised_coulomb_friction`).
#[allow(clippy::too_many_arguments)]
pub fn critical_time_step(
    c: &Config,
    g: &Grains,
    bonds: &Bonds,
    pairs: &[(u32, u32)],
    platen_pairs: &[(u32, u32)],
    rows: &mut Vec<[f64; 2]>,
) -> f64 {
    let lambda = gershgorin_bound(c, g, bonds, pairs, platen_pairs, rows).max(six_neighbour_bound(c, g, bonds));
    stable_time_step(lambda)
}

impl Simulation {
    /// The storage slot of each grain, in the order the grains were given
    /// (`None` while it is the identity, before any spatial sort).
    pub fn input_slots(&self) -> Option<&[u32]> {
        (!self.input_slot.is_empty()).then_some(&self.input_slot[..])
    }

    /// The storage slot of each bond in the order of bond ids (an order
    /// spatial sorting does not change). Sorted (O(M log M)) on the first
    /// call after a spatial sort, kept until the next.
    pub fn bond_slots_by_id(&self) -> &[u32] {
        self.work.bond_slots_by_id.get_or_init(|| {
            let mut s: Vec<u32> = (0..self.bonds.len() as u32).collect();
            s.sort_unstable_by_key(|&k| self.bonds.id[k as usize]);
            s
        })
    }
}

impl Simulation {
    /// Sets each bond's strength factor k (`Bonds::strength_factor`), given in
    /// the order of bond ids (finite, > 0; an empty slice makes the bonds
    /// uniform again). A bond with factor k breaks where the criterion with
    /// every strength × k does (`rupture::StrengthScaled`).
    pub fn set_bond_strength_factors(&mut self, factors_by_id: &[f64]) -> Result<()> {
        self.bonds.check_strength_factors("bonds.strength_factor", factors_by_id)?;
        let mut k = vec![0.0; factors_by_id.len()];
        if !k.is_empty() {
            for (n, &slot) in self.bond_slots_by_id().iter().enumerate() {
                k[slot as usize] = factors_by_id[n];
            }
        }
        self.bonds.strength_factor = k;
        Ok(())
    }

    /// Sets each bond's stiffness factor c (`Bonds::stiffness_factor`), in
    /// the order of bond ids (finite, > 0; empty: uniform), before the first
    /// step: the bond's loads and energy are c × the law's, and the time
    /// step is set again from the stiffer bonds (the config's dt is checked
    /// against it). Refused for a law with damage, whose loads are not
    /// linear in its stiffnesses (its fracture energy fixes the softening).
    pub fn set_bond_stiffness_factors(&mut self, factors_by_id: &[f64]) -> Result<()> {
        self.bonds.check_strength_factors("bonds.stiffness_factor", factors_by_id)?;
        if !factors_by_id.is_empty() && self.config.bond_law.damages() {
            return Err(Error::invalid(
                "bonds.stiffness_factor",
                format!("{} values with bond_law {}", factors_by_id.len(), self.config.bond_law.name()),
                "none: stiffness factors need a law whose loads are linear in its stiffnesses (linear_elastic_brittle)",
            ));
        }
        if self.step > 0 {
            return Err(Error::invalid(
                "bonds.stiffness_factor",
                format!("set at step {}", self.step),
                "set before the first step (they set the time step)",
            ));
        }
        let mut c = vec![0.0; factors_by_id.len()];
        if !c.is_empty() {
            for (n, &slot) in self.bond_slots_by_id().iter().enumerate() {
                c[slot as usize] = factors_by_id[n];
            }
        }
        let before = std::mem::replace(&mut self.bonds.stiffness_factor, c);
        if let Err(e) = self.set_time_step() {
            self.bonds.stiffness_factor = before;
            self.set_time_step()?;
            return Err(e);
        }
        self.bond_rows_of_intact_bonds();
        Ok(())
    }
}

/// `values` (one per slot) in the order `slots` gives (as is when `None`).
pub fn in_order<T: Copy>(values: &[T], slots: Option<&[u32]>) -> Vec<T> {
    match slots {
        Some(s) => s.iter().map(|&k| values[k as usize]).collect(),
        None => values.to_vec(),
    }
}

/// The energy below which a balance is round-off, not physics (J): every
/// grain displaced by a millionth of the smallest radius against the contact
/// law's normal stiffness, N · ½ k_n (1e-6 r_min)². The paper's sample:
/// 5e-8 J, against joules in play when it is loaded.
pub fn energy_noise_floor(grains: usize, normal_stiffness: f64, r_min: f64) -> f64 {
    let d = 1e-6 * r_min;
    grains as f64 * 0.5 * normal_stiffness * d * d
}
