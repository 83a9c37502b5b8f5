//! Isotropic compaction by radius expansion in a fixed region (the "ISO"
//! step of PFC's material genesis, Potyondy & Cundall 2004, §3.1): discs
//! placed at random, small, are grown by one common factor s, the growth
//! servo-controlled on the mean stress, until the packing holds the target
//! confining stress in equilibrium. Frictionless linear springs (grains and
//! walls), no rotation, the motion damped by the FIRE minimiser (Bitzek et
//! al. 2006; measured: 2× fewer steps than local damping α = 0.7, the
//! field's usual): the dynamics is only a way to the static packing.
//!
//! The contact stiffness is stepped up in stages (overlap ratios 1e-2,
//! 1e-3, … down to `overlap_ratio`, 1e-4): a soft stage finds the jammed
//! structure fast, the stiffer ones shrink the overlaps to the asked ratio
//! with the structure kept. Deterministic: one thread, fixed loop orders.

use super::region::Region;
use crate::deposit::SplitMix64;
use crate::detect::CellList;
use crate::error::{Error, Result};
use crate::math::Vector;

/// How a compaction runs (the defaults are the documented ones).
#[derive(Clone, Debug)]
pub struct CompactionSettings {
    /// Target isotropic stress p = tr σ / 2 (Pa), > 0.
    pub confining_stress: f64,
    /// Relative tolerance on the mean stress and the wall stress (0.02).
    pub tolerance: f64,
    /// The last stage's stiffness: k_n = confining_stress / overlap_ratio
    /// (Pa, force per unit length per unit overlap); the mean overlap at the
    /// target is then about 2 overlap_ratio × r (1e-4; measured: a last
    /// stage at 1e-5 took 10× the steps of all the others, the packing
    /// creeping under the servo).
    pub overlap_ratio: f64,
    /// Kinetic energy over the springs' elastic energy below which the
    /// packing is taken as static (1e-2: the motion's amplitude about a
    /// tenth of the overlaps, ≈ 2e-5 r).
    pub kinetic_ratio: f64,
    /// Packing fraction of the random initial placement (0.35).
    pub initial_packing: f64,
    /// Steps allowed in all (the compaction fails past them).
    pub max_steps: u64,
    /// Seed of the placement.
    pub seed: u64,
}

impl Default for CompactionSettings {
    fn default() -> Self {
        CompactionSettings {
            confining_stress: 1e5,
            tolerance: 0.02,
            overlap_ratio: 1e-4,
            kinetic_ratio: 1e-2,
            initial_packing: 0.35,
            max_steps: 1_000_000,
            seed: 0,
        }
    }
}

/// A compacted packing and how it ended.
#[derive(Clone, Debug)]
pub struct Compacted {
    /// Centres (m), sorted by cells of the plane (for locality).
    pub position: Vec<Vector>,
    /// Radii (m): the drawn radius of `source[k]` times `scale`.
    pub radius: Vec<f64>,
    /// Index in the drawn radii of each grain.
    pub source: Vec<u32>,
    /// The common factor s of the radii at the end.
    pub scale: f64,
    /// p = (σ_xx + σ_yy)/2 of the average stress (Pa), Eq. in `average_stress`.
    pub mean_stress: f64,
    /// Σ wall normal forces (N/m) / perimeter (m): the boundary's pressure (Pa).
    pub wall_stress: f64,
    /// σ_xx, σ_yy, σ_xy of the average stress (Pa, compression > 0).
    pub stress: [f64; 3],
    /// Kinetic over elastic energy at the end.
    pub kinetic_ratio: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps of each stage of stiffness.
    pub stage_steps: Vec<u64>,
}

/// The average stress of the packing, σ = (1/A) Σ_c f^c ⊗ l^c (Love–Weber;
/// Christoffersen et al. 1981), f^c the contact force per unit length (N/m)
/// and l^c the branch vector: centre to centre for two discs, contact
/// point to centre for a wall. Compression positive. In equilibrium it
/// equals the boundary's traction average. Returns [σ_xx, σ_yy, σ_xy] (Pa).
fn average_stress_term(force: f64, branch: f64, normal: Vector) -> [f64; 3] {
    let fl = force * branch;
    [fl * normal.x * normal.x, fl * normal.y * normal.y, fl * normal.x * normal.y]
}

struct Packing<'a> {
    region: &'a Region,
    r0: Vec<f64>,
    pos: Vec<Vector>,
    vel: Vec<Vector>,
    force: Vec<Vector>,
    /// One mass for all grains (per unit length, unit density): the
    /// dynamics only leads to the static packing, and equal masses let the
    /// step be set by the mean grain, not the lightest.
    inv_mass: f64,
    scale: f64,
    // Verlet lists and their state.
    cells: CellList,
    pairs: Vec<(u32, u32)>,
    walls: Vec<(u32, u32)>,
    scaled: Vec<f64>,
    skin: f64,
    drift: f64,
    built_scale: f64,
    r_max: f64,
}

/// FIRE's state.
struct Fire {
    dt: f64,
    dt_max: f64,
    a: f64,
    positive: u32,
}

/// What one force pass measured.
#[derive(Default, Clone, Copy)]
struct Measure {
    stress: [f64; 3],
    wall_force: f64,
    elastic: f64,
    /// Σ overlap / (R_i + R_j) over the grain contacts, and their count.
    relative_overlap: f64,
    contacts: u32,
}

impl<'a> Packing<'a> {
    fn rebuild(&mut self) {
        let s = self.scale;
        self.scaled.clear();
        self.scaled.extend(self.r0.iter().map(|r| r * s));
        self.cells.find_pairs(&self.pos, &self.scaled, self.skin, &mut self.pairs);
        self.walls.clear();
        for (i, (&p, &r)) in self.pos.iter().zip(&self.scaled).enumerate() {
            for w in 0..self.region.walls() {
                if self.region.wall_distance(p, w) < r + self.skin {
                    self.walls.push((i as u32, w as u32));
                }
            }
        }
        self.drift = 0.0;
        self.built_scale = s;
    }

    /// Rebuild when a pair could have come within reach unseen: twice the
    /// largest drift plus the radii's growth past the skin.
    fn maybe_rebuild(&mut self) {
        let growth = 2.0 * self.r_max * (self.scale - self.built_scale).max(0.0);
        if 2.0 * self.drift + growth > self.skin {
            self.rebuild();
        }
    }

    fn forces(&mut self, k: f64) -> Measure {
        let s = self.scale;
        let mut m = Measure::default();
        for &(i, j) in &self.pairs {
            let (i, j) = (i as usize, j as usize);
            let d = self.pos[j] - self.pos[i];
            let reach = s * (self.r0[i] + self.r0[j]);
            let d2 = d.norm2();
            if d2 >= reach * reach || d2 == 0.0 {
                continue;
            }
            let dist = d2.sqrt();
            let overlap = reach - dist;
            let n = d * (1.0 / dist);
            let f = k * overlap;
            self.force[i] -= n * f;
            self.force[j] += n * f;
            let t = average_stress_term(f, dist, n);
            for (sum, term) in m.stress.iter_mut().zip(t) {
                *sum += term;
            }
            m.elastic += 0.5 * f * overlap;
            m.relative_overlap += overlap / reach;
            m.contacts += 1;
        }
        for &(i, w) in &self.walls {
            let i = i as usize;
            let r = s * self.r0[i];
            if let Some(c) = self.region.wall_contact(self.pos[i], r, w as usize) {
                let f = k * c.overlap;
                self.force[i] += c.normal * f;
                let t = average_stress_term(f, r - c.overlap, c.normal);
                for (sum, term) in m.stress.iter_mut().zip(t) {
                    *sum += term;
                }
                m.wall_force += f;
                m.elastic += 0.5 * f * c.overlap;
            }
        }
        let a = self.region.area();
        for q in &mut m.stress {
            *q /= a;
        }
        m
    }

    /// One step of FIRE (Bitzek et al., PRL 97, 170201, 2006): the velocity
    /// turned towards the force while the power F·v stays positive, the
    /// step lengthened; everything stopped and the step halved when it
    /// turns negative. Semi-implicit Euler. Returns the kinetic energy.
    fn fire_step(&mut self, fire: &mut Fire) -> f64 {
        let (mut power, mut f2, mut v2) = (0.0, 0.0, 0.0);
        for (f, v) in self.force.iter().zip(&self.vel) {
            power += f.dot(*v);
            f2 += f.norm2();
            v2 += v.norm2();
        }
        // v ← (1 − a) v + a |v| F/|F| while the power is positive, else 0.
        let (keep, mix) = if power > 0.0 {
            fire.positive += 1;
            let mix = if f2 > 0.0 { fire.a * (v2 / f2).sqrt() } else { 0.0 };
            let keep = 1.0 - fire.a;
            if fire.positive > 5 {
                fire.dt = (fire.dt * 1.1).min(fire.dt_max);
                fire.a *= 0.99;
            }
            (keep, mix)
        } else {
            fire.dt *= 0.5;
            fire.a = 0.1;
            fire.positive = 0;
            (0.0, 0.0)
        };
        let dt = fire.dt;
        let kick = dt * self.inv_mass;
        let mut v2_sum = 0.0;
        let mut largest = 0.0f64;
        for k in 0..self.pos.len() {
            let f = self.force[k];
            let v = self.vel[k] * keep + f * mix + f * kick;
            self.vel[k] = v;
            self.pos[k] += v * dt;
            // The next force pass adds onto zero.
            self.force[k] = Vector::ZERO;
            let v2 = v.norm2();
            v2_sum += v2;
            largest = largest.max(v2);
        }
        let kinetic = 0.5 * v2_sum / self.inv_mass;
        self.drift += largest.sqrt() * dt;
        kinetic
    }
}

/// Places grains of radii `radii` (m) at random in `region` and compacts them
/// to `settings.confining_stress`. Errors: a region that cannot hold the
/// discs at the initial packing, or no equilibrium within `max_steps`.
pub fn compact(radii: &[f64], region: &Region, settings: &CompactionSettings) -> Result<Compacted> {
    let n = radii.len();
    if n == 0 {
        return Err(Error::invalid("radii", 0, "at least one disc"));
    }
    let area = region.area();
    let drawn: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let s0 = (settings.initial_packing * area / drawn).sqrt().min(1.0);
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let r_min = radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let (lo, hi) = region.bounding_box();
    let mut rng = SplitMix64::new(settings.seed);
    let mut pos = Vec::with_capacity(n);
    for (k, &r) in radii.iter().enumerate() {
        let clearance = s0 * r;
        let mut tries = 0u32;
        loop {
            let p = Vector::new(lo.x + (hi.x - lo.x) * rng.next_f64(), lo.y + (hi.y - lo.y) * rng.next_f64());
            if region.contains(p) && region.boundary_distance(p) >= clearance {
                pos.push(p);
                break;
            }
            tries += 1;
            if tries > 100_000 {
                return Err(Error::invalid(
                    format!("region (disc {k} of radius {r:e} m)"),
                    "no room",
                    "a region where a disc of the sample fits",
                ));
            }
        }
    }
    // Grains sorted by cells of about two radii (row by row): neighbours
    // close in memory.
    let cell = 4.0 * s0 * r_max;
    let cols = (((hi.x - lo.x) / cell) as u64 + 1).min(1 << 31);
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by_key(|&k| {
        let p = pos[k as usize];
        let (cx, cy) = (((p.x - lo.x) / cell) as u64, ((p.y - lo.y) / cell) as u64);
        (cy * cols + cx, k)
    });
    let r0: Vec<f64> = order.iter().map(|&k| radii[k as usize]).collect();
    let pos: Vec<Vector> = order.iter().map(|&k| pos[k as usize]).collect();
    // One mass, π <r²> (unit density): the dynamics only leads to the static packing.
    let mass = std::f64::consts::PI * r0.iter().map(|r| r * r).sum::<f64>() / n as f64;
    let inv_mass = 1.0 / mass;
    let mut p = Packing {
        region,
        r0,
        vel: vec![Vector::ZERO; n],
        force: vec![Vector::ZERO; n],
        pos,
        inv_mass,
        scale: s0,
        cells: CellList::default(),
        pairs: Vec::new(),
        walls: Vec::new(),
        scaled: Vec::with_capacity(n),
        skin: 0.0,
        drift: 0.0,
        built_scale: s0,
        r_max,
    };
    let target = settings.confining_stress;
    let perimeter = region.perimeter();
    let mut steps = 0u64;
    // Stages of stiffness: overlap ratio 1e-2, 1e-3, ... down to the asked one.
    let mut stages = vec![];
    let mut e = 1e-2f64.max(settings.overlap_ratio);
    while e > settings.overlap_ratio * 1.000001 {
        stages.push(e);
        e /= 10.0;
    }
    stages.push(settings.overlap_ratio);
    let mut last = Measure::default();
    let mut kinetic = 0.0;
    let mut stage_steps = Vec::new();
    for (stage, &e) in stages.iter().enumerate() {
        let final_stage = stage + 1 == stages.len();
        let k = target / e;
        if stage > 0 && last.contacts > 0 {
            // Stiffer springs: the overlaps shrunk in the same ratio at once
            // (radii reduced by that much of the mean overlap), so that the
            // stress stays near the target and the structure is kept.
            let mean = last.relative_overlap / last.contacts as f64;
            p.scale *= 1.0 - (1.0 - e / stages[stage - 1]) * mean;
        }
        let dt = 0.3 * (mass / k).sqrt();
        // The largest growth a step: a tenth of the stage's overlap ratio.
        let rate_max = 0.1 * e;
        let tol = if final_stage { settings.tolerance } else { 5.0 * settings.tolerance };
        p.skin = 0.2 * p.scale * r_min;
        p.rebuild();
        let mut fire = Fire { dt, dt_max: 1.5 * dt, a: 0.1, positive: 0 };
        let mut settled = 0;
        let start = steps;
        loop {
            p.maybe_rebuild();
            last = p.forces(k);
            kinetic = p.fire_step(&mut fire);
            steps += 1;
            let mean = 0.5 * (last.stress[0] + last.stress[1]);
            // Servo on the growth: d ln s = clamp(gain (1 − p/σ₀)) with the
            // gain of a stage's ratio: the stress follows ln s over ~ e.
            let err = 1.0 - mean / target;
            let rate = (0.05 * e * err).clamp(-rate_max, rate_max);
            let rate = if mean == 0.0 { rate_max } else { rate };
            p.scale *= 1.0 + rate;
            if steps.is_multiple_of(50) {
                // The walls' pressure is reported, not required: in a finite
                // sample whose stress is a little anisotropic it differs from
                // the mean stress by (h σ_xx + w σ_yy)/(w + h) − (σ_xx + σ_yy)/2.
                let ke_tol = if final_stage { settings.kinetic_ratio } else { 10.0 * settings.kinetic_ratio };
                let ok = err.abs() < tol && kinetic < ke_tol * last.elastic;
                settled = if ok { settled + 1 } else { 0 };
                if settled >= 2 {
                    stage_steps.push(steps - start);
                    break;
                }
            }
            if steps >= settings.max_steps {
                let mean = 0.5 * (last.stress[0] + last.stress[1]);
                return Err(Error::invalid(
                    "compaction",
                    format!(
                        "mean stress {mean:.4e} Pa, wall stress {:.4e} Pa, kinetic/elastic {:.2e} after {steps} steps",
                        last.wall_force / perimeter,
                        kinetic / last.elastic.max(f64::MIN_POSITIVE)
                    ),
                    format!(
                        "{target:e} Pa within {} and a static packing; try fewer discs or a lower confining stress",
                        settings.tolerance
                    ),
                ));
            }
        }
    }
    let mut source = order;
    let radius: Vec<f64> = p.r0.iter().map(|r| r * p.scale).collect();
    source.shrink_to_fit();
    Ok(Compacted {
        position: p.pos,
        radius,
        source,
        scale: p.scale,
        mean_stress: 0.5 * (last.stress[0] + last.stress[1]),
        wall_stress: last.wall_force / perimeter,
        stress: last.stress,
        kinetic_ratio: kinetic / last.elastic.max(f64::MIN_POSITIVE),
        steps,
        stage_steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn radii(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = SplitMix64::new(seed);
        (0..n).map(|_| 0.001 + 0.001 * rng.next_f64()).collect()
    }

    fn square(side: f64) -> Region {
        Region::polygon(vec![
            Vector::new(0.0, 0.0),
            Vector::new(side, 0.0),
            Vector::new(side, side),
            Vector::new(0.0, side),
        ])
    }

    /// 150 discs of mean area π (1.5 mm)² · 28/27 in a square sized for a
    /// packing fraction of 0.8: the mean stress within the tolerance (2%),
    /// static (kinetic below 1e-2 of elastic), every disc inside the walls
    /// to within 2e-3 r_min, and the same bits from the same seed.
    #[test]
    fn a_small_packing_reaches_the_stress_inside_its_walls_and_repeats_bitwise() {
        let r = radii(150, 1);
        let area: f64 = r.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let region = square((area / 0.8).sqrt());
        let s = CompactionSettings { seed: 5, ..Default::default() };
        let c = compact(&r, &region, &s).unwrap();
        assert!((c.mean_stress / s.confining_stress - 1.0).abs() < s.tolerance, "{}", c.mean_stress);
        assert!(c.kinetic_ratio < s.kinetic_ratio);
        for (p, &rad) in c.position.iter().zip(&c.radius) {
            assert!(region.contains(*p) && region.boundary_distance(*p) > rad - 2e-6, "{p:?}");
        }
        // Radii are the drawn ones, in the grains' order, times one factor.
        for (k, &src) in c.source.iter().enumerate() {
            assert_eq!(c.radius[k], r[src as usize] * c.scale);
        }
        let again = compact(&r, &region, &s).unwrap();
        assert_eq!(c.position, again.position);
        assert_eq!(c.scale.to_bits(), again.scale.to_bits());
        let other = compact(&r, &region, &CompactionSettings { seed: 6, ..Default::default() }).unwrap();
        assert_ne!(c.position, other.position);
    }

    /// In a disc region the packing's stress is the walls' pressure (Love–Weber
    /// equals the boundary's traction average in equilibrium; a disc's
    /// boundary has one curvature, so no anisotropy term): within 5%.
    #[test]
    fn in_a_disc_the_mean_stress_is_the_wall_pressure() {
        let r = radii(120, 2);
        let area: f64 = r.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let radius = (area / 0.8 / std::f64::consts::PI).sqrt();
        let region = Region::Disc { centre: Vector::new(0.0, 0.0), radius };
        let c = compact(&r, &region, &CompactionSettings::default()).unwrap();
        assert!((c.wall_stress / c.mean_stress - 1.0).abs() < 0.05, "{} {}", c.wall_stress, c.mean_stress);
    }
}
