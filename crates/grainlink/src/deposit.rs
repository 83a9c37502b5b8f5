//! Random polydisperse packings by sequential deposition (Visscher &
//! Bolsterli 1972): discs with radii drawn uniformly in [r_min, r_max] are
//! dropped one at a time at a random abscissa into a box (floor y = 0, walls
//! x = 0 and x = width), fall straight down until they touch the pile, then
//! roll down on their support until they rest on two discs, a disc and a
//! wall, or the floor. Every disc is placed tangent to its supports, so a
//! gap tolerance of round-off bonds it to them. O(1) per disc with a grid
//! and a height per column; deterministic from the seed. Packing fraction
//! about 0.8 away from the walls and the free top.

use crate::math::Vector;

/// SplitMix64: a small, well-mixed deterministic generator.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// A uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

struct Pile {
    pos: Vec<Vector>,
    rad: Vec<f64>,
    cell: f64,
    nx: usize,
    cells: Vec<Vec<Vec<u32>>>, // [column][row] -> discs
    top: Vec<f64>,             // highest disc top per column
    width: f64,
}

impl Pile {
    fn column(&self, x: f64) -> usize {
        ((x / self.cell).max(0.0) as usize).min(self.nx - 1)
    }
    fn insert(&mut self, p: Vector, r: f64) {
        let k = self.pos.len() as u32;
        let (cx, cy) = (self.column(p.x), (p.y / self.cell).max(0.0) as usize);
        let col = &mut self.cells[cx];
        if col.len() <= cy {
            col.resize(cy + 1, Vec::new());
        }
        col[cy].push(k);
        for c in self.column(p.x - r)..=self.column(p.x + r) {
            self.top[c] = self.top[c].max(p.y + r);
        }
        self.pos.push(p);
        self.rad.push(r);
    }
    /// Discs in the cells around `p` within `reach` (m).
    fn near(&self, p: Vector, reach: f64, out: &mut Vec<u32>) {
        out.clear();
        let (c0, c1) = (self.column(p.x - reach), self.column(p.x + reach));
        let (r0, r1) = (((p.y - reach) / self.cell).max(0.0) as usize, ((p.y + reach) / self.cell).max(0.0) as usize);
        for c in c0..=c1 {
            let col = &self.cells[c];
            for row in r0..=r1.min(col.len().saturating_sub(1)) {
                if row < col.len() {
                    out.extend_from_slice(&col[row]);
                }
            }
        }
    }
    /// Where a disc of radius r falling at abscissa x from height y_max
    /// lands: (height, support disc or None for the floor).
    fn land(&self, x: f64, r: f64, y_max: f64, skip: Option<u32>) -> (f64, Option<u32>) {
        let rmax = self.cell * 0.5;
        let (c0, c1) = (self.column(x - r - rmax), self.column(x + r + rmax));
        let mut best = (r, None);
        let start = self.top[c0..=c1].iter().cloned().fold(0.0, f64::max);
        let mut row = ((start.min(y_max) + rmax) / self.cell) as isize;
        while row >= 0 {
            // A disc in this row cannot land us higher than its row top + r + rmax.
            if best.0 >= (row as f64 + 1.0) * self.cell + r + rmax {
                break;
            }
            for c in c0..=c1 {
                if let Some(list) = self.cells[c].get(row as usize) {
                    for &j in list {
                        if Some(j) == skip {
                            continue;
                        }
                        let (pj, rj) = (self.pos[j as usize], self.rad[j as usize]);
                        let dx = x - pj.x;
                        let reach = r + rj;
                        if dx.abs() < reach {
                            let y = pj.y + (reach * reach - dx * dx).sqrt();
                            if y <= y_max + 1e-12 * reach && y > best.0 {
                                best = (y, Some(j));
                            }
                        }
                    }
                }
            }
            row -= 1;
        }
        best
    }
}

/// The angles φ (about centre c, radius rho) where the circle meets the
/// circle (ck, reach).
fn meet(c: Vector, rho: f64, ck: Vector, reach: f64) -> Option<(f64, f64)> {
    let d = ck - c;
    let dist = d.norm();
    if dist < 1e-300 || dist > rho + reach || dist < (rho - reach).abs() {
        return None;
    }
    let base = d.angle();
    let cos_a = ((rho * rho + dist * dist - reach * reach) / (2.0 * rho * dist)).clamp(-1.0, 1.0);
    let a = cos_a.acos();
    Some((base - a, base + a))
}

/// How far (in angle, ≥ 0) one must travel from φ in direction `dir` (±1) to reach ψ.
fn travel(phi: f64, psi: f64, dir: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (((psi - phi) * dir) % tau + tau) % tau
}

/// A packing of `n` discs, radii uniform in [r_min, r_max] (m), in a box of
/// the given width (m). Returns (centres, radii) in placement order.
pub fn deposit(n: usize, r_min: f64, r_max: f64, width: f64, seed: u64) -> (Vec<Vector>, Vec<f64>) {
    let cell = 2.0 * r_max;
    let nx = ((width / cell).ceil() as usize).max(1);
    let mut pile = Pile {
        pos: Vec::with_capacity(n),
        rad: Vec::with_capacity(n),
        cell,
        nx,
        cells: vec![Vec::new(); nx],
        top: vec![0.0; nx],
        width,
    };
    let mut rng = SplitMix64::new(seed);
    let mut near = Vec::new();
    for _ in 0..n {
        let r = r_min + (r_max - r_min) * rng.next_f64();
        let mut x = r + (width - 2.0 * r) * rng.next_f64();
        let (mut y, mut support) = pile.land(x, r, f64::INFINITY, None);
        let mut rolls = 0;
        while let Some(j) = support {
            rolls += 1;
            if rolls > 200 {
                break;
            }
            let (cj, rj) = (pile.pos[j as usize], pile.rad[j as usize]);
            let rho = r + rj;
            let phi = (Vector::new(x, y) - cj).angle();
            let dir = if x >= cj.x { -1.0 } else { 1.0 }; // downhill: towards the horizontal
            let end = if dir < 0.0 { 0.0 } else { std::f64::consts::PI };
            let mut best = (travel(phi, end, dir), None::<u32>, 0u8); // 0 end, 1 disc, 2 wall, 3 floor
            pile.near(cj, rho + r + r_max, &mut near);
            for &k in &near {
                if k == j {
                    continue;
                }
                let (ck, rk) = (pile.pos[k as usize], pile.rad[k as usize]);
                if let Some((a, b)) = meet(cj, rho, ck, r + rk) {
                    for psi in [a, b] {
                        let t = travel(phi, psi, dir);
                        if t > 1e-12 && t < best.0 {
                            best = (t, Some(k), 1);
                        }
                    }
                }
            }
            for (wall_x, kind) in [(r, 2u8), (width - r, 2u8)] {
                let c = (wall_x - cj.x) / rho;
                if c.abs() <= 1.0 {
                    for psi in [c.acos(), -c.acos()] {
                        let t = travel(phi, psi, dir);
                        if t > 1e-12 && t < best.0 {
                            best = (t, None, kind);
                        }
                    }
                }
            }
            let s = (r - cj.y) / rho;
            if s.abs() <= 1.0 {
                for psi in [s.asin(), std::f64::consts::PI - s.asin()] {
                    let t = travel(phi, psi, dir);
                    if t > 1e-12 && t < best.0 {
                        best = (t, None, 3);
                    }
                }
            }
            let psi = phi + dir * best.0;
            let c = cj + Vector::from_angle(psi) * rho;
            x = c.x;
            y = c.y;
            match best.2 {
                1 => {
                    let k = best.1.unwrap();
                    let xk = pile.pos[k as usize].x;
                    if (x - cj.x) * (x - xk) <= 0.0 {
                        break; // between its two supports: at rest
                    }
                    support = Some(k); // both supports on one side: roll on over k
                }
                2 | 3 => break, // against a wall, or on the floor
                _ => {
                    // Rolled off the side of j: fall again from here.
                    let (y2, s2) = pile.land(x, r, y, Some(j));
                    y = y2;
                    support = s2;
                }
            }
        }
        pile.insert(Vector::new(x, y.max(r)), r);
    }
    let _ = pile.width;
    (pile.pos, pile.rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::CellList;

    #[test]
    fn deposited_discs_never_overlap_and_rest_on_supports() {
        let (r_min, r_max, width) = (0.002, 0.004, 0.2);
        let (pos, rad) = deposit(3000, r_min, r_max, width, 11);
        let mut out = Vec::new();
        CellList::default().find_pairs(&pos, &rad, 1e-9, &mut out);
        let mut contacts = vec![0usize; pos.len()];
        for &(i, j) in &out {
            let (i, j) = (i as usize, j as usize);
            let gap = (pos[j] - pos[i]).norm() - rad[i] - rad[j];
            assert!(gap > -1e-9 * r_max, "discs {i} and {j} overlap by {}", -gap);
            if gap < 1e-9 * r_max {
                contacts[i] += 1;
                contacts[j] += 1;
            }
        }
        for k in 0..pos.len() {
            assert!(
                pos[k].x >= rad[k] * (1.0 - 1e-9)
                    && pos[k].x <= width - rad[k] * (1.0 - 1e-9)
                    && pos[k].y >= rad[k] * (1.0 - 1e-9)
            );
            let on_floor = pos[k].y - rad[k] < 1e-9;
            let on_wall = pos[k].x - rad[k] < 1e-9 || width - pos[k].x - rad[k] < 1e-9;
            assert!(
                on_floor || contacts[k] >= 2 || (on_wall && contacts[k] >= 1),
                "disc {k} floats: {} contacts",
                contacts[k]
            );
        }
        // Packing fraction of the middle of the pile (away from floor, walls and top).
        let top = pos.iter().zip(&rad).map(|(p, r)| p.y + r).fold(0.0, f64::max);
        let (x0, x1, y0, y1) = (0.2 * width, 0.8 * width, 0.2 * top, 0.6 * top);
        let area: f64 = pos
            .iter()
            .zip(&rad)
            .filter(|(p, _)| p.x > x0 && p.x < x1 && p.y > y0 && p.y < y1)
            .map(|(_, r)| std::f64::consts::PI * r * r)
            .sum();
        let phi = area / ((x1 - x0) * (y1 - y0));
        assert!(phi > 0.75 && phi < 0.9, "packing fraction {phi}");
    }

    #[test]
    fn deposition_is_deterministic_from_the_seed() {
        let a = deposit(500, 0.002, 0.004, 0.1, 3);
        let b = deposit(500, 0.002, 0.004, 0.1, 3);
        let c = deposit(500, 0.002, 0.004, 0.1, 4);
        assert_eq!(a.0, b.0);
        assert_ne!(a.0, c.0);
    }
}
