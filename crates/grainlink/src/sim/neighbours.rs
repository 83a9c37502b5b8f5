//! Verlet lists with a skin: the candidate grain pairs (within R_i + R_j +
//! skin, not held by an intact bond) and the candidate grain–platen pairs
//! (within R + skin), rebuilt only when a grain or a platen has moved by
//! more than 0.45 of the skin since the build (half, less a margin), or a
//! bond broke. The contacts found each step are the candidates that touch,
//! so results do not depend on the skin or on when the lists were rebuilt.
//!
//! Grains' displacements are not tracked one by one each step: the drift
//! gives the largest step of any grain, whose sum over steps bounds every
//! displacement (`travelled`). Only when that bound passes the limit are
//! the grains' centres compared with their centres at the build (kept in
//! f32), which either confirms the lists or makes them stale.

use crate::bond::Bonds;
use crate::boundary::Platen;
use crate::detect::CellList;
use crate::math::Vector;
use crate::state::Grains;

#[derive(Clone, Debug, Default)]
pub(crate) struct Neighbours {
    /// Grain pairs (i < j), sorted.
    pub candidates: Vec<(u32, u32)>,
    /// (platen, grain) pairs, sorted.
    pub platen_candidates: Vec<(u32, u32)>,
    /// Each grain's centre at the build less `origin`, in f32 (m): 8 bytes
    /// a grain, read only by `stale` when `travelled` passes the limit.
    built_at: Vec<[f32; 2]>,
    /// The lower corner of the grains' centres at the build (m).
    origin: Vector,
    /// How far an f32 of `built_at` may be from the centre it was made of
    /// (m, a bound: 2⁻²³ of the largest coordinate, times √2).
    rounding: f64,
    /// A bound on every grain's displacement since the build (m): the sum
    /// of each step's largest step, or since `stale` last looked, the
    /// largest displacement it found plus the steps after.
    travelled: f64,
    /// Platen points at the build (m).
    platen_reference: Vec<Vector>,
    /// Skin (m).
    pub skin: f64,
    pub valid: bool,
    pub rebuilds: u64,
    cells: CellList,
}

impl Neighbours {
    /// The squared displacement beyond which a grain makes the lists stale
    /// (m²): (0.45 skin)², 0.05 skin short of half the skin.
    pub fn limit(&self) -> f64 {
        let d = 0.45 * self.skin;
        d * d
    }

    /// Adds a step to the bound on displacements: `largest_step2` is the
    /// largest |Δx|² of a grain in the last drift (m²).
    pub fn advance(&mut self, largest_step2: f64) {
        self.travelled += largest_step2.sqrt();
    }

    /// Whether the lists must be rebuilt: never built or made invalid, a
    /// platen moved past the limit, or a grain did. A grain may have only
    /// when `travelled` is past the limit; then the centres (`position`)
    /// are compared with those at the build, and if none moved that far,
    /// `travelled` restarts from the largest displacement found.
    pub fn stale(&mut self, position: &[Vector], platens: &[Platen]) -> bool {
        if !self.valid || position.len() != self.built_at.len() {
            return true;
        }
        if platens.iter().zip(&self.platen_reference).any(|(p, r)| (p.point - *r).norm2() > self.limit()) {
            return true;
        }
        if !(self.travelled * self.travelled > self.limit()) {
            return false;
        }
        let largest = largest_displacement2(position, &self.built_at, self.origin).sqrt() + self.rounding;
        if !(largest * largest <= self.limit()) {
            return true;
        }
        self.travelled = largest;
        false
    }

    /// Rebuilds both lists. `first_bond[i]..first_bond[i+1]` are the bonds
    /// whose grain i is slot i (bonds sorted by (i, j)).
    pub fn rebuild(&mut self, g: &Grains, bonds: &Bonds, first_bond: &[u32], platens: &[Platen], skin_fraction: f64) {
        let r_min = g.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        self.skin = skin_fraction * r_min;
        let unbonded = |i: u32, j: u32| {
            let of_i = first_bond[i as usize] as usize..first_bond[i as usize + 1] as usize;
            !of_i.into_iter().any(|b| bonds.j[b] == j && bonds.intact[b])
        };
        self.cells.find_pairs_where(&g.position, &g.radius, self.skin, unbonded, &mut self.candidates);
        self.platen_candidates.clear();
        for (w, p) in platens.iter().enumerate() {
            for (k, (&c, &r)) in g.position.iter().zip(&g.radius).enumerate() {
                if p.distance(c) < r + self.skin {
                    self.platen_candidates.push((w as u32, k as u32));
                }
            }
        }
        let (lo, hi) = g.position.iter().fold(
            (Vector::new(f64::INFINITY, f64::INFINITY), Vector::new(f64::NEG_INFINITY, f64::NEG_INFINITY)),
            |(lo, hi), c| (Vector::new(lo.x.min(c.x), lo.y.min(c.y)), Vector::new(hi.x.max(c.x), hi.y.max(c.y))),
        );
        self.origin = lo;
        self.built_at.clear();
        self.built_at.extend(g.position.iter().map(|&c| from_origin(c, self.origin)));
        // The largest coordinate less the origin (the centres' x and y are ≥ it).
        let extent = (hi.x - lo.x).max(hi.y - lo.y).max(0.0);
        self.rounding = std::f64::consts::SQRT_2 * extent * f64::from(f32::EPSILON);
        self.travelled = 0.0;
        self.platen_reference.clear();
        self.platen_reference.extend(platens.iter().map(|p| p.point));
        self.valid = true;
        self.rebuilds += 1;
    }
}

/// A centre less `origin`, in f32 (m).
fn from_origin(c: Vector, origin: Vector) -> [f32; 2] {
    [(c.x - origin.x) as f32, (c.y - origin.y) as f32]
}

/// The largest squared distance of a centre from its place at the build
/// (`built_at`, less `origin`, in f32) (m²).
fn largest_displacement2(position: &[Vector], built_at: &[[f32; 2]], origin: Vector) -> f64 {
    let mut largest = 0.0f64;
    for (c, b) in position.iter().zip(built_at) {
        let d = Vector::new(c.x - origin.x - b[0] as f64, c.y - origin.y - b[1] as f64);
        largest = largest.max(d.norm2());
    }
    largest
}

/// For bonds sorted by (i, j): `first[k]..first[k+1]` are those with i = k.
pub(crate) fn first_bond_of(bonds: &Bonds, n: usize, first: &mut Vec<u32>) {
    first.clear();
    first.resize(n + 1, 0);
    for &i in &bonds.i {
        first[i as usize + 1] += 1;
    }
    for k in 0..n {
        first[k + 1] += first[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::GrainSpec;

    /// A row of 10 discs of radius 1 mm, 2.5 mm apart, far from the origin
    /// (at x = 100 m an f32 is 7.6 µm coarse: the centres are kept from the
    /// row's corner), lists built with a skin of 0.3 mm.
    fn built() -> (Grains, Neighbours) {
        let specs: Vec<GrainSpec> =
            (0..10).map(|k| GrainSpec::new(k, Vector::new(100.0 + 0.0025 * k as f64, 50.0), 0.001)).collect();
        let g = Grains::from_specs(&specs, &[1500.0], 0.01).unwrap();
        let bonds = Bonds::from_specs(&[], &g).unwrap();
        let mut first = Vec::new();
        first_bond_of(&bonds, g.len(), &mut first);
        let mut nb = Neighbours::default();
        nb.rebuild(&g, &bonds, &first, &[], 0.3);
        (g, nb)
    }

    /// The rule of the lists' bound, against the displacements themselves
    /// (limit 0.45 skin = 135 µm): a grain moved past the limit makes the
    /// lists stale once the steps that moved it are counted; a grain that
    /// went back and forth (a long path, a short displacement) does not, and
    /// the bound then restarts from the displacement found, within the f32
    /// rounding bound (2⁻²³ √2 of the 0.0225 m extent of the row, 3.8 nm).
    #[test]
    fn the_lists_go_stale_when_a_grain_moved_past_the_limit_not_when_it_only_travelled_that_far() {
        let (mut g, mut nb) = built();
        assert!((nb.skin - 3e-4).abs() < 1e-12 && !nb.stale(&g.position, &[]));
        // 20 steps of 5 µm back and forth: a path of 100 µm, within the limit.
        for s in 0..20 {
            g.position[3].x += if s % 2 == 0 { 5e-6 } else { -5e-6 };
            nb.advance(25e-12);
        }
        assert!((nb.travelled - 1e-4).abs() < 1e-12 && !nb.stale(&g.position, &[]));
        // 20 more: the path (200 µm) passes the limit, the grain is 0 from where it was.
        for s in 0..20 {
            g.position[3].x += if s % 2 == 0 { 5e-6 } else { -5e-6 };
            nb.advance(25e-12);
        }
        assert!(!nb.stale(&g.position, &[]), "only travelled");
        assert!(nb.travelled < 1e-8, "the bound restarts from the displacement found: {}", nb.travelled);
        // Moved for good: 130 µm (within the limit), then 140 µm (past it).
        g.position[7] += Vector::new(0.0, 1.3e-4);
        nb.advance(1.3e-4 * 1.3e-4);
        assert!(!nb.stale(&g.position, &[]), "130 µm");
        assert!((nb.travelled - 1.3e-4).abs() < 1e-8, "{}", nb.travelled);
        g.position[7] += Vector::new(0.0, 1e-5);
        nb.advance(1e-10);
        assert!(nb.stale(&g.position, &[]), "140 µm");
    }

    /// The bound is the one looked at: while it stays below the limit the
    /// centres are not read (a grain moved without its steps being counted
    /// goes unseen), and a step of ∞ (loads asked for after grains were set
    /// by hand) makes the centres be compared.
    #[test]
    fn the_centres_are_compared_only_when_the_bound_passes_the_limit() {
        let (mut g, mut nb) = built();
        g.position[0].x -= 2e-4;
        nb.advance(1e-10);
        assert!(!nb.stale(&g.position, &[]), "bound 10 µm: not looked at");
        nb.advance(f64::INFINITY);
        assert!(nb.stale(&g.position, &[]), "200 µm, seen");
    }

    /// A platen that moved past the limit makes the lists stale; a changed
    /// number of grains and an invalidation (a bond broke) do too.
    #[test]
    fn a_platen_past_the_limit_an_other_sample_or_a_broken_bond_make_the_lists_stale() {
        let (g, mut nb) = built();
        let spec = crate::boundary::PlatenSpec {
            point: Vector::new(0.0, 49.0),
            normal: Vector::new(0.0, 1.0),
            velocity: Vector::ZERO,
            material: 0,
            control: Default::default(),
        };
        let mut platen = Platen::from_spec(&spec, 0, 1).unwrap();
        let bonds = Bonds::from_specs(&[], &g).unwrap();
        let mut first = Vec::new();
        first_bond_of(&bonds, g.len(), &mut first);
        nb.rebuild(&g, &bonds, &first, std::slice::from_ref(&platen), 0.3);
        platen.point.y += 1.3e-4;
        assert!(!nb.stale(&g.position, std::slice::from_ref(&platen)));
        platen.point.y += 1e-5;
        assert!(nb.stale(&g.position, std::slice::from_ref(&platen)));
        assert!(nb.stale(&g.position[..9], &[]));
        nb.valid = false;
        assert!(nb.stale(&g.position, &[]));
    }
}
