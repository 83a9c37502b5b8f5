//! Spatial sorting: grains renumbered along a Morton (Z-order) curve so
//! that neighbours in space are neighbours in memory, and bonds re-sorted
//! by their new slots. Ids do not change, so bonds, events and outputs
//! (which `input_slot` presents in the order grains were given) do not
//! see it. Deterministic: the order depends on positions and slots only.

use super::{neighbours, Simulation};
use crate::bond::PairLoad;
use crate::contact::{ContactKinematics, Contacts};

/// The 16 low bits of `x` spread to the even bits.
fn spread(x: u32) -> u64 {
    let mut v = (x & 0xFFFF) as u64;
    v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
    v = (v | (v << 2)) & 0x3333_3333_3333_3333;
    v = (v | (v << 1)) & 0x5555_5555_5555_5555;
    v
}

/// Morton code of the cell (cx, cy) < 2¹⁶: the bits of x and y interleaved (32 bits).
fn morton(cx: u32, cy: u32) -> u64 {
    spread(cx) | (spread(cy) << 1)
}

/// Applies `new_to_old` to `a` in place (a[new] ← a[old]) by following its
/// cycles; `done` is scratch.
pub(crate) fn permute<T: Copy>(a: &mut [T], new_to_old: &[u32], done: &mut [bool]) {
    if a.is_empty() {
        return;
    }
    done.fill(false);
    for s in 0..a.len() {
        if done[s] {
            continue;
        }
        let keep = a[s];
        let mut k = s;
        loop {
            done[k] = true;
            let next = new_to_old[k] as usize;
            if next == s {
                a[k] = keep;
                break;
            }
            a[k] = a[next];
            k = next;
        }
    }
}

impl Simulation {
    /// Renumbers grains in Morton order of cells two mean radii wide, and
    /// every table that refers to slots; the Verlet lists are rebuilt at the
    /// next step.
    pub(crate) fn spatial_sort(&mut self) {
        self.work.bond_slots_by_id = Default::default(); // bonds are renumbered below
        let g = &self.grains;
        let n = g.len();
        let (mut lo_x, mut lo_y) = (f64::INFINITY, f64::INFINITY);
        let mut r_sum = 0.0;
        for k in 0..n {
            lo_x = lo_x.min(g.position[k].x);
            lo_y = lo_y.min(g.position[k].y);
            r_sum += g.radius[k];
        }
        let cell = 2.0 * r_sum / n as f64;
        // Key: the Morton code of 16-bit cell coordinates above the slot
        // (8 bytes a grain; farther than 65 535 cells the grid is clamped).
        let quantise = |v: f64| ((v / cell) as u64).min(0xFFFF) as u32;
        let mut keys: Vec<u64> = (0..n)
            .map(|k| (morton(quantise(g.position[k].x - lo_x), quantise(g.position[k].y - lo_y)) << 32) | k as u64)
            .collect();
        keys.sort_unstable();
        let new_to_old: Vec<u32> = keys.iter().map(|&k| k as u32).collect();
        drop(keys);
        if new_to_old.iter().enumerate().all(|(a, &b)| a == b as usize) {
            return; // already in order
        }
        let mut old_to_new = vec![0u32; n];
        for (new, &old) in new_to_old.iter().enumerate() {
            old_to_new[old as usize] = new as u32;
        }
        let mut done = vec![false; n];
        let g = &mut self.grains;
        permute(&mut g.id, &new_to_old, &mut done);
        permute(&mut g.position, &new_to_old, &mut done);
        permute(&mut g.velocity, &new_to_old, &mut done);
        permute(&mut g.angle, &new_to_old, &mut done);
        permute(&mut g.rotation, &new_to_old, &mut done);
        permute(&mut g.angular_velocity, &new_to_old, &mut done);
        permute(&mut g.force, &new_to_old, &mut done);
        permute(&mut g.torque, &new_to_old, &mut done);
        permute(&mut g.radius, &new_to_old, &mut done);
        permute(&mut g.reference_position, &new_to_old, &mut done);
        permute(&mut g.inv_mass, &new_to_old, &mut done);
        permute(&mut g.rotates, &new_to_old, &mut done);
        permute(&mut g.material, &new_to_old, &mut done);
        drop((new_to_old, done));
        if self.input_slot.is_empty() {
            self.input_slot = old_to_new.clone();
        } else {
            for s in &mut self.input_slot {
                *s = old_to_new[*s as usize];
            }
        }
        self.renumber_bonds(&old_to_new);
        renumber_contacts(&mut self.contacts, true, |(i, j)| (old_to_new[i as usize], old_to_new[j as usize]));
        renumber_contacts(&mut self.platen_contacts.list, false, |(w, k)| (w, old_to_new[k as usize]));
        self.work.neighbours.valid = false;
        self.find_driven();
        self.work.chunks.build(&self.bonds, self.grains.len());
    }

    /// New slots for the bonds' grains, (i < j) again, and the bonds sorted
    /// by (i, j) (a counting sort on i; each grain's few bonds by j).
    fn renumber_bonds(&mut self, old_to_new: &[u32]) {
        let (n, b) = (self.grains.len(), &mut self.bonds);
        let m = b.len();
        for k in 0..m {
            let (i, j) = (old_to_new[b.i[k] as usize], old_to_new[b.j[k] as usize]);
            (b.i[k], b.j[k]) = (i.min(j), i.max(j));
        }
        neighbours::first_bond_of(b, n, &mut self.work.first_bond);
        let mut cursor = self.work.first_bond.clone();
        let mut new_to_old = vec![0u32; m];
        for k in 0..m {
            let i = b.i[k] as usize;
            new_to_old[cursor[i] as usize] = k as u32;
            cursor[i] += 1;
        }
        drop(cursor);
        for i in 0..n {
            let range = self.work.first_bond[i] as usize..self.work.first_bond[i + 1] as usize;
            new_to_old[range].sort_unstable_by_key(|&k| b.j[k as usize]);
        }
        let mut done = vec![false; m];
        permute(&mut b.id, &new_to_old, &mut done);
        permute(&mut b.i, &new_to_old, &mut done);
        permute(&mut b.j, &new_to_old, &mut done);
        permute(&mut b.reference_distance, &new_to_old, &mut done);
        permute(&mut b.intact, &new_to_old, &mut done);
        permute(&mut b.fails, &new_to_old, &mut done);
        b.memory.permute(&new_to_old, &mut done);
        permute(&mut b.strength_factor, &new_to_old, &mut done);
        permute(&mut b.stiffness_factor, &new_to_old, &mut done);
    }
}

/// A contact seen from its other body: i and j swapped.
fn swapped(k: ContactKinematics, p: PairLoad) -> (ContactKinematics, PairLoad) {
    // n and t turn over; the overlap, the contact point, the sliding
    // velocity of j relative to i along t (both signs flip) and the friction
    // along t are unchanged; the force on the new i is the old one on j.
    let k = ContactKinematics { normal: -k.normal, tangent: -k.tangent, ..k };
    (k, PairLoad { force_i: -p.force_i, torque_i: p.torque_j, torque_j: p.torque_i })
}

/// Renumbers a contact list's pairs by `map`, keeps (i < j) for grain
/// pairs (`grains`; platen pairs are (platen, grain)), and sorts it again.
fn renumber_contacts(c: &mut Contacts, grains: bool, map: impl Fn((u32, u32)) -> (u32, u32)) {
    let mut rows: Vec<_> = (0..c.len())
        .map(|k| {
            let (i, j) = map(c.pairs[k]);
            let (kin, pl) = (c.kinematics[k], c.pair_load[k]);
            let (pair, (kin, pl)) = if grains && i > j { ((j, i), swapped(kin, pl)) } else { ((i, j), (kin, pl)) };
            (pair, c.memory[k], kin, c.loads[k], pl)
        })
        .collect();
    rows.sort_unstable_by_key(|r| r.0); // pairs are unique: no order among equals to keep
    for (k, r) in rows.into_iter().enumerate() {
        (c.pairs[k], c.memory[k], c.kinematics[k], c.loads[k], c.pair_load[k]) = r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_codes_interleave_x_then_y() {
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
        assert_eq!(morton(2, 1), 0b0110);
        assert_eq!(morton(0xFFFF, 0xFFFF), 0xFFFF_FFFF);
    }

    #[test]
    fn permute_applies_new_to_old() {
        let mut a = vec![10, 11, 12, 13, 14];
        let new_to_old = [3, 0, 4, 1, 2];
        permute(&mut a, &new_to_old, &mut [false; 5]);
        assert_eq!(a, vec![13, 10, 14, 11, 12]);
    }
}
