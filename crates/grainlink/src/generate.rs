//! Sample generators that belong to the engine (large samples are built here,
//! in O(N), not in Python).

use crate::bond::BondSpec;
use crate::math::Vec2;
use crate::state::GrainSpec;

/// A bonded hexagonal lattice of `rows` × `cols` tangent discs of radius `r`
/// (m): odd rows shifted by r, rows √3 r apart, the lowest disc touching y = 0
/// and the leftmost x = 0. Every tangent pair is bonded (≈ 3 bonds per disc).
/// Grain ids are row × cols + col; bond ids count from 0. O(N).
pub fn hexagonal_lattice(rows: usize, cols: usize, r: f64) -> (Vec<GrainSpec>, Vec<BondSpec>) {
    let mut grains = Vec::with_capacity(rows * cols);
    for row in 0..rows {
        for col in 0..cols {
            let x = r + 2.0 * r * col as f64 + if row % 2 == 1 { r } else { 0.0 };
            let y = r + r * 3f64.sqrt() * row as f64;
            grains.push(GrainSpec::new((row * cols + col) as u64, Vec2::new(x, y), r));
        }
    }
    let id = |row: usize, col: usize| (row * cols + col) as u64;
    let mut bonds = Vec::with_capacity(3 * rows * cols);
    for row in 0..rows {
        for col in 0..cols {
            let mut add = |j: u64| bonds.push(BondSpec { id: bonds.len() as u64, grain_i: id(row, col), grain_j: j });
            if col + 1 < cols {
                add(id(row, col + 1));
            }
            if row + 1 < rows {
                let (a, b) = if row % 2 == 0 { (col as isize - 1, col as isize) } else { (col as isize, col as isize + 1) };
                for c in [a, b] {
                    if c >= 0 && (c as usize) < cols {
                        add(id(row + 1, c as usize));
                    }
                }
            }
        }
    }
    (grains, bonds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_bonds_are_exactly_the_tangent_pairs() {
        let (g, b) = hexagonal_lattice(7, 9, 0.004);
        let pairs = crate::detect::brute_force_pairs(&g.iter().map(|s| s.position).collect::<Vec<_>>(), &vec![0.004; g.len()], 1e-9);
        assert_eq!(b.len(), pairs.len());
        for s in &b {
            let d = (g[s.grain_j as usize].position - g[s.grain_i as usize].position).norm();
            assert!((d - 0.008).abs() < 1e-12);
        }
    }
}
