//! How bonds are shared among threads without changing a bit.
//!
//! Grains are cut into fixed chunks of `CHUNK` slots; bonds are sorted by
//! (i, j), so the bonds whose grain i lies in a chunk are one range. A bond
//! whose grain j lies in the same chunk is *internal*: the chunk's task adds
//! its loads to both grains. A bond whose j lies in a later chunk is
//! *outgoing*: it is evaluated first, in a pass of its own, its loads kept
//! in a slot; the task of i's chunk adds them to i in bond order, the task of
//! j's chunk adds them to j before anything else (they come before every
//! bond of that chunk in bond order, having a smaller i). So every grain
//! sums its bonds in bond order, as one thread adding bond after bond does,
//! on any number of threads; and each task reads and writes its own grains
//! only (its vector lanes give a chunk-crossing bond j = i, and do not use
//! the result), so that it may also kick and drift them at the end of the
//! pass.

use crate::bond::{Bonds, PairLoad};
use crate::buffers::reserve_with_room;
use crate::par::CHUNK;

#[derive(Clone, Debug, Default)]
pub(crate) struct BondChunks {
    /// Outgoing bonds, in bond order (so grouped by the chunk of i).
    pub outgoing: Vec<u32>,
    /// Their grain slots and reference distances (copies of the bonds', read
    /// in order by the outgoing pass).
    pub out_i: Vec<u32>,
    pub out_j: Vec<u32>,
    pub out_d0: Vec<f64>,
    /// Their loads, once evaluated this step.
    pub load: Vec<PairLoad>,
    /// Their non-potential loads (`nonpotential_load`), once evaluated this step.
    pub nonpotential: Vec<PairLoad>,
    /// outgoing[out_start[c]..out_start[c+1]] have i in chunk c.
    pub out_start: Vec<u32>,
    /// Indices into `outgoing` of the bonds whose j is in chunk c, in bond
    /// order: incoming[in_start[c]..in_start[c+1]].
    pub incoming: Vec<u32>,
    pub in_start: Vec<u32>,
    /// For how many grains the tables were built.
    pub grains: usize,
    /// Scratch of `build` (kept: no allocation when the tables are rebuilt).
    cursor: Vec<u32>,
}

impl BondChunks {
    /// The tables for bonds sorted by (i, j) over `n` grains.
    pub fn build(&mut self, bonds: &Bonds, n: usize) {
        let chunks = n.div_ceil(CHUNK);
        let chunk = |slot: u32| slot as usize / CHUNK;
        // Each spatial sort rebuilds the tables, and their length changes a
        // little from sort to sort: room to spare in each (`buffers.rs`).
        let crossing = (0..bonds.len()).filter(|&b| chunk(bonds.i[b]) != chunk(bonds.j[b])).count();
        for v in [&mut self.outgoing, &mut self.out_i, &mut self.out_j, &mut self.incoming] {
            reserve_with_room(v, crossing);
        }
        reserve_with_room(&mut self.out_d0, crossing);
        reserve_with_room(&mut self.load, crossing);
        reserve_with_room(&mut self.nonpotential, crossing);
        self.outgoing.clear();
        self.out_start.clear();
        self.out_start.resize(chunks + 1, 0);
        for b in 0..bonds.len() {
            let (ci, cj) = (chunk(bonds.i[b]), chunk(bonds.j[b]));
            if ci != cj {
                self.outgoing.push(b as u32);
                self.out_start[ci + 1] += 1;
            }
        }
        for c in 0..chunks {
            self.out_start[c + 1] += self.out_start[c];
        }
        self.in_start.clear();
        self.in_start.resize(chunks + 1, 0);
        for &b in &self.outgoing {
            self.in_start[chunk(bonds.j[b as usize]) + 1] += 1;
        }
        for c in 0..chunks {
            self.in_start[c + 1] += self.in_start[c];
        }
        let cursor = &mut self.cursor;
        cursor.clear();
        cursor.extend_from_slice(&self.in_start);
        self.incoming.clear();
        self.incoming.resize(self.outgoing.len(), 0);
        for (e, &b) in self.outgoing.iter().enumerate() {
            let c = chunk(bonds.j[b as usize]);
            self.incoming[cursor[c] as usize] = e as u32;
            cursor[c] += 1;
        }
        let at = |b: &u32| *b as usize;
        self.out_i.clear();
        self.out_i.extend(self.outgoing.iter().map(|b| bonds.i[at(b)]));
        self.out_j.clear();
        self.out_j.extend(self.outgoing.iter().map(|b| bonds.j[at(b)]));
        self.out_d0.clear();
        self.out_d0.extend(self.outgoing.iter().map(|b| bonds.reference_distance[at(b)]));
        self.load.clear();
        self.load.resize(self.outgoing.len(), PairLoad::default());
        self.nonpotential.clear();
        self.nonpotential.resize(self.outgoing.len(), PairLoad::default());
        self.grains = n;
    }
}
