//! Sample generators that belong to the engine (large samples are built here,
//! in O(N), not in Python).

use crate::bond::BondSpec;
use crate::math::Vector;
use crate::state::GrainSpec;

/// A bonded hexagonal lattice of `rows` × `cols` tangent discs of radius `r`
/// (m): odd rows shifted by r, rows √3 r apart, the lowest disc touching y = 0
/// and the leftmost x = 0. Every tangent pair is bonded (≈ 3 bonds per disc).
/// Grain ids are row × cols + col; bond ids count from 0. O(N).
pub fn hexagonal_lattice(rows: usize, cols: usize, r: f64) -> (Vec<GrainSpec>, Vec<BondSpec>) {
    let grains = hexagonal_lattice_grains(rows, cols, r);
    let (i, j) = hexagonal_lattice_pairs(rows, cols);
    let bonds = i
        .iter()
        .zip(&j)
        .enumerate()
        .map(|(k, (&i, &j))| BondSpec { id: k as u64, grain_i: i as u64, grain_j: j as u64 })
        .collect();
    (grains, bonds)
}

/// The discs of `hexagonal_lattice`, in row-major order (ids = slots).
pub fn hexagonal_lattice_grains(rows: usize, cols: usize, r: f64) -> Vec<GrainSpec> {
    let mut grains = Vec::with_capacity(rows * cols);
    for row in 0..rows {
        for col in 0..cols {
            let x = r + 2.0 * r * col as f64 + if row % 2 == 1 { r } else { 0.0 };
            let y = r + r * 3f64.sqrt() * row as f64;
            grains.push(GrainSpec::new((row * cols + col) as u64, Vector::new(x, y), r));
        }
    }
    grains
}

/// The tangent pairs (i < j) of `hexagonal_lattice`, sorted, as two arrays
/// of slots (for `Bonds::from_sorted_pairs`).
pub fn hexagonal_lattice_pairs(rows: usize, cols: usize) -> (Vec<u32>, Vec<u32>) {
    let slot = |row: usize, col: usize| (row * cols + col) as u32;
    let (mut i, mut j) = (Vec::with_capacity(3 * rows * cols), Vec::with_capacity(3 * rows * cols));
    for row in 0..rows {
        for col in 0..cols {
            let mut add = |other: u32| {
                i.push(slot(row, col));
                j.push(other);
            };
            if col + 1 < cols {
                add(slot(row, col + 1));
            }
            if row + 1 < rows {
                let (a, b) =
                    if row % 2 == 0 { (col as isize - 1, col as isize) } else { (col as isize, col as isize + 1) };
                for c in [a, b] {
                    if c >= 0 && (c as usize) < cols {
                        add(slot(row + 1, c as usize));
                    }
                }
            }
        }
    }
    (i, j)
}

/// Bonds at every pair of `grains` whose gap |C_iC_j| − (R_i + R_j) lies
/// within ±`gap_tolerance` (m): the bonds of tangent discs, made where they
/// touch. Bond ids count from 1 in pair order (grains by their order in the
/// slice). O(N) by the cell list.
pub fn bonds_at_contacts(grains: &[GrainSpec], gap_tolerance: f64) -> Vec<BondSpec> {
    let position: Vec<Vector> = grains.iter().map(|g| g.position).collect();
    let radius: Vec<f64> = grains.iter().map(|g| g.radius).collect();
    let mut pairs = Vec::new();
    crate::detect::CellList::default().find_pairs(&position, &radius, gap_tolerance, &mut pairs);
    pairs
        .into_iter()
        .filter(|&(i, j)| {
            let (a, b) = (&grains[i as usize], &grains[j as usize]);
            ((b.position - a.position).norm() - a.radius - b.radius).abs() <= gap_tolerance
        })
        .enumerate()
        .map(|(k, (i, j))| BondSpec {
            id: k as u64 + 1,
            grain_i: grains[i as usize].id,
            grain_j: grains[j as usize].id,
        })
        .collect()
}

/// Rows of tangent discs of radius `r` (m), bottom up, `counts[k]` discs in
/// row k, rows √3 r apart and odd rows shifted by r (the paper's sample is
/// rows 6, 5, 6, 5, 6, 5, MODEL.md §7); the lowest disc touches y = 0 and
/// the leftmost x = 0; ids from 1 row by row; every tangent pair bonded.
pub fn triangular_rows(counts: &[usize], r: f64) -> (Vec<GrainSpec>, Vec<BondSpec>) {
    let mut g = Vec::new();
    for (row, &n) in counts.iter().enumerate() {
        let shift = if row % 2 == 1 { r } else { 0.0 };
        for c in 0..n {
            let p = Vector::new(r + shift + 2.0 * r * c as f64, r + 3f64.sqrt() * r * row as f64);
            g.push(GrainSpec::new(g.len() as u64 + 1, p, r));
        }
    }
    let b = bonds_at_contacts(&g, 1e-9);
    (g, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_bonds_are_exactly_the_tangent_pairs() {
        let (g, b) = hexagonal_lattice(7, 9, 0.004);
        let pairs = crate::detect::brute_force_pairs(
            &g.iter().map(|s| s.position).collect::<Vec<_>>(),
            &vec![0.004; g.len()],
            1e-9,
        );
        assert_eq!(b.len(), pairs.len());
        for s in &b {
            let d = (g[s.grain_j as usize].position - g[s.grain_i as usize].position).norm();
            assert!((d - 0.008).abs() < 1e-12);
        }
    }
}
