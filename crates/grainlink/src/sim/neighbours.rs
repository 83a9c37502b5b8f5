//! Verlet lists with a skin: the candidate grain pairs (within R_i + R_j +
//! skin, not held by an intact bond) and the candidate grain–platen pairs
//! (within R + skin), rebuilt only when a grain or a platen has moved by
//! more than 0.45 of the skin since the build (half, less a margin for the
//! f32 sums), or a bond broke. The contacts
//! found each step are the candidates that touch, so results do not depend
//! on the skin or on when the lists were rebuilt.

use crate::bond::Bonds;
use crate::boundary::Platen;
use crate::detect::CellList;
use crate::math::Vec2;
use crate::state::Grains;

/// Steps after which the lists are rebuilt whatever the displacements.
const MAX_STEPS: u64 = 1_000_000;

#[derive(Clone, Debug, Default)]
pub(crate) struct Neighbours {
    /// Grain pairs (i < j), sorted.
    pub candidates: Vec<(u32, u32)>,
    /// (platen, grain) pairs, sorted.
    pub platen_candidates: Vec<(u32, u32)>,
    /// Each grain's displacement since the build, summed step by step in
    /// f32 (m): 8 bytes a grain instead of 16 for its centre then.
    pub moved: Vec<[f32; 2]>,
    /// Steps since the build (the f32 sums are trusted for a bounded number).
    pub steps: u64,
    /// Platen points at the build (m).
    platen_reference: Vec<Vec2>,
    /// Skin (m).
    pub skin: f64,
    pub valid: bool,
    pub rebuilds: u64,
    cells: CellList,
}

impl Neighbours {
    /// The squared displacement beyond which a grain makes the lists stale
    /// (m²): (0.45 skin)², 0.05 skin short of half the skin, a margin far
    /// above the rounding of the f32 sums over `MAX_STEPS` steps
    /// (≤ 0.45 skin × 2⁻²⁴ per step).
    pub fn limit(&self) -> f64 {
        let d = 0.45 * self.skin;
        d * d
    }

    /// Whether the lists must be rebuilt, given the largest squared
    /// displacement of a grain since the build (summed during the drift).
    pub fn stale(&self, max_displacement2: f64, platens: &[Platen]) -> bool {
        !self.valid
            || self.steps >= MAX_STEPS
            || max_displacement2 > self.limit()
            || platens.iter().zip(&self.platen_reference).any(|(p, r)| (p.point - *r).norm2() > self.limit())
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
        self.moved.clear();
        self.moved.resize(g.len(), [0.0; 2]);
        self.steps = 0;
        self.platen_reference.clear();
        self.platen_reference.extend(platens.iter().map(|p| p.point));
        self.valid = true;
        self.rebuilds += 1;
    }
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
