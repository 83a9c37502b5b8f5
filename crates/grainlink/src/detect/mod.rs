//! Neighbour search: a cell list rebuilt by counting sort, O(N) per call,
//! with buffers reused from call to call (no allocation once grown).
//! `brute_force_pairs` is the O(N²) oracle the tests compare it with.

use crate::math::Vector;

/// A uniform grid of square cells over the grains' bounding box.
#[derive(Clone, Debug, Default)]
pub struct CellList {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    entries: Vec<u32>,
}

impl CellList {
    /// Appends to `out` every pair (i, j), i < j, whose discs are closer than
    /// `margin` (m): |C_iC_j| < R_i + R_j + margin. `out` is sorted on return.
    pub fn find_pairs(&mut self, position: &[Vector], radius: &[f64], margin: f64, out: &mut Vec<(u32, u32)>) {
        self.find_pairs_where(position, radius, margin, |_, _| true, out)
    }

    /// As `find_pairs`, keeping only the pairs for which `keep(i, j)` holds.
    pub fn find_pairs_where(
        &mut self,
        position: &[Vector],
        radius: &[f64],
        margin: f64,
        keep: impl Fn(u32, u32) -> bool,
        out: &mut Vec<(u32, u32)>,
    ) {
        out.clear();
        let n = position.len();
        if n < 2 {
            return;
        }
        let (mut lo, mut hi) = (position[0], position[0]);
        let mut rmax = 0.0f64;
        for (p, &r) in position.iter().zip(radius) {
            lo = Vector::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vector::new(hi.x.max(p.x), hi.y.max(p.y));
            rmax = rmax.max(r);
        }
        // Cells at least one interaction range wide, and no more than ~2N of them
        // (grains flying apart must not blow the grid up).
        let range = 2.0 * rmax + margin;
        let (w, h) = ((hi.x - lo.x).max(range), (hi.y - lo.y).max(range));
        let size = range.max((w * h / (2.0 * n as f64)).sqrt());
        // And whatever the extents (a box of 1e140 m by a grain's width
        // would ask for 1e72 cells along it): at most 4N + 4 columns, and
        // rows to keep nx·ny within about three times that. Grains past the
        // last column or row fall in it (cell_xy clamps), which merges
        // cells and keeps neighbours neighbours: the same pairs.
        let cap = (4 * n + 4) as f64;
        let nx = (w / size).min(cap) as usize + 1;
        let ny = (h / size).min((cap / nx as f64).max(1.0)) as usize + 1;
        let ncell = nx * ny;
        self.cell_of.resize(n, 0);
        self.cell_start.clear();
        // A sample that widens under load adds a column of cells now and then.
        crate::buffers::reserve_with_room(&mut self.cell_start, ncell + 1);
        self.cell_start.resize(ncell + 1, 0);
        self.entries.resize(n, 0);
        let cell_xy = |p: Vector| -> (usize, usize) {
            let cx = (((p.x - lo.x) / size) as usize).min(nx - 1);
            let cy = (((p.y - lo.y) / size) as usize).min(ny - 1);
            (cx, cy)
        };
        for (k, &p) in position.iter().enumerate() {
            let (cx, cy) = cell_xy(p);
            let c = cy * nx + cx;
            self.cell_of[k] = c as u32;
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Fill (each cell's entries end up in slot order: k increases).
        for k in 0..n {
            let c = self.cell_of[k] as usize;
            // cell_start[c] is used as the running cursor, restored below.
            let pos = self.cell_start[c] as usize;
            self.entries[pos] = k as u32;
            self.cell_start[c] += 1;
        }
        for c in (1..=ncell).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
        for i in 0..n {
            let (cx, cy) = cell_xy(position[i]);
            let (pi, ri) = (position[i], radius[i]);
            for dy in [-1i64, 0, 1] {
                let y = cy as i64 + dy;
                if y < 0 || y >= ny as i64 {
                    continue;
                }
                for dx in [-1i64, 0, 1] {
                    let x = cx as i64 + dx;
                    if x < 0 || x >= nx as i64 {
                        continue;
                    }
                    let c = y as usize * nx + x as usize;
                    for e in self.cell_start[c]..self.cell_start[c + 1] {
                        let j = self.entries[e as usize] as usize;
                        if j <= i {
                            continue;
                        }
                        let reach = ri + radius[j] + margin;
                        if (position[j] - pi).norm2() < reach * reach && keep(i as u32, j as u32) {
                            out.push((i as u32, j as u32));
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The O(N²) oracle: every pair i < j closer than `margin`, sorted.
pub fn brute_force_pairs(position: &[Vector], radius: &[f64], margin: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..position.len() {
        for j in i + 1..position.len() {
            let reach = radius[i] + radius[j] + margin;
            if (position[j] - position[i]).norm2() < reach * reach {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (no dependency): SplitMix64.
    fn rng(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Grains spread over 1e140 m along y (a run whose dt came out at 1e142
    /// s), others over 1e300 m along x: the grid stays within O(N) cells
    /// (no overflow, no allocation of 1e16 bytes) and finds the brute-force pairs.
    #[test]
    fn extents_far_beyond_the_grains_give_a_bounded_grid_and_the_same_pairs() {
        for far in
            [Vector::new(0.0, 1e140), Vector::new(1e300, 0.0), Vector::new(1e300, -1e300), Vector::new(3.0, 1e12)]
        {
            let mut position: Vec<Vector> =
                (0..50).map(|k| Vector::new(0.0021 * (k % 7) as f64, 0.0021 * (k / 7) as f64)).collect();
            position.push(far);
            position.push(far + Vector::new(0.0015, 0.0));
            let radius = vec![0.001; position.len()];
            let mut cells = CellList::default();
            let mut out = Vec::new();
            cells.find_pairs(&position, &radius, 0.0003, &mut out);
            assert_eq!(out, brute_force_pairs(&position, &radius, 0.0003), "far point {far:?}");
            assert!(cells.cell_start.len() <= 3 * (4 * position.len() + 4) + 8, "{} cells", cells.cell_start.len());
        }
        // Non-finite centres, radii or margin (the binding's find_pairs takes any): no panic, a bounded grid.
        let position = vec![
            Vector::new(f64::NAN, 0.0),
            Vector::new(f64::INFINITY, 1.0),
            Vector::new(0.0, f64::NEG_INFINITY),
            Vector::ZERO,
        ];
        for (radius, margin) in [
            (vec![0.001; 4], 0.0),
            (vec![f64::NAN, 1e300, -1.0, f64::INFINITY], f64::NAN),
            (vec![0.001; 4], f64::INFINITY),
        ] {
            let mut cells = CellList::default();
            let mut out = Vec::new();
            cells.find_pairs(&position, &radius, margin, &mut out);
            assert!(cells.cell_start.len() <= 3 * (4 * position.len() + 4) + 8, "{} cells", cells.cell_start.len());
        }
    }

    #[test]
    fn cell_list_matches_brute_force() {
        let mut s = 7u64;
        for &(n, box_size) in &[(2usize, 0.01), (50, 0.05), (400, 0.1), (1000, 2.0)] {
            let pos: Vec<Vector> =
                (0..n).map(|_| Vector::new(rng(&mut s) * box_size, rng(&mut s) * box_size)).collect();
            let rad: Vec<f64> = (0..n).map(|_| 0.002 + 0.003 * rng(&mut s)).collect();
            let mut cl = CellList::default();
            let mut out = Vec::new();
            for margin in [0.0, 1e-3] {
                cl.find_pairs(&pos, &rad, margin, &mut out);
                assert_eq!(out, brute_force_pairs(&pos, &rad, margin), "n = {n}, margin = {margin}");
            }
        }
    }

    #[test]
    fn a_far_outlier_does_not_blow_up_the_grid() {
        let mut pos = vec![Vector::new(0.0, 0.0), Vector::new(0.0039, 0.0), Vector::new(1e6, 1e6)];
        pos.push(Vector::new(1e6 + 0.001, 1e6));
        let rad = vec![0.002; 4];
        let mut cl = CellList::default();
        let mut out = Vec::new();
        cl.find_pairs(&pos, &rad, 0.0, &mut out);
        assert_eq!(out, vec![(0, 1), (2, 3)]);
        assert!(cl.cell_start.len() < 100);
    }
}
