//! The anatomy of a cache miss (Hill's three Cs), a golden-model analysis beside the emulated
//! caches (`golden::unit`): every miss of a TRV L1, the TRV L2 and the IST L1 is
//! - *compulsory*: the block's first access by that cache since it was empty (in the wave, or
//!   with warm caches in the frame);
//! - *capacity*: not compulsory, and a fully associative LRU cache of the same size, seeing the
//!   same accesses, misses too (the workload touches more than the cache holds);
//! - *conflict*: the rest (the set mapping and the associativity lose it).
//!
//! Hits on a block that is still on its way (its line's arrival round is after the round that
//! asks, with the ray accumulation buffers' latency) stay hits — the buffers serve the rays
//! that wait for one block together (§3.4, after the paper's [23]) — and are counted as
//! `in_flight`. The kernels do not classify: the classes are the golden model's
//! (`UnitConfig::classify_misses`), and the counters the kernels share with it are unchanged.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// The classes of one cache's misses, and its hits on blocks in flight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MissClasses {
    pub compulsory: u64,
    pub capacity: u64,
    pub conflict: u64,
    /// Hits (not misses) on a block that had not arrived yet.
    pub in_flight: u64,
}

impl MissClasses {
    pub fn add(&mut self, o: &MissClasses) {
        self.compulsory += o.compulsory;
        self.capacity += o.capacity;
        self.conflict += o.conflict;
        self.in_flight += o.in_flight;
    }

    pub fn misses(&self) -> u64 {
        self.compulsory + self.capacity + self.conflict
    }

    /// The hit rate a fully associative LRU cache of the same size would have on `accesses`:
    /// it misses the compulsory and capacity misses only.
    pub fn fully_associative_hit_rate(&self, accesses: u64) -> f64 {
        if accesses == 0 {
            0.0
        } else {
            1.0 - (self.compulsory + self.capacity) as f64 / accesses as f64
        }
    }
}

/// The miss classes of the three caches, summed over units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MissAnatomy {
    pub trv_l1: MissClasses,
    pub trv_l2: MissClasses,
    pub ist_l1: MissClasses,
}

impl MissAnatomy {
    pub fn is_empty(&self) -> bool {
        *self == MissAnatomy::default()
    }

    pub fn add(&mut self, o: &MissAnatomy) {
        self.trv_l1.add(&o.trv_l1);
        self.trv_l2.add(&o.trv_l2);
        self.ist_l1.add(&o.ist_l1);
    }
}

/// Hashes a block number by one multiplication (the maps hold at most a cache's blocks, and
/// SipHash would cost more than the cache it shadows).
#[derive(Default)]
struct BlockHasher(u64);

impl Hasher for BlockHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn write_u32(&mut self, x: u32) {
        self.0 = (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

const NIL: u32 = u32::MAX;

/// A fully associative LRU cache of `capacity` blocks: a doubly linked list of its ways, most
/// recent first, and the way of each block it holds, so that an access is O(1).
struct FullyAssociative {
    capacity: usize,
    way_of: HashMap<u32, u32, BuildHasherDefault<BlockHasher>>,
    block: Vec<u32>,
    prev: Vec<u32>,
    next: Vec<u32>,
    head: u32,
    tail: u32,
}

impl FullyAssociative {
    fn new(capacity: usize) -> Self {
        FullyAssociative {
            capacity: capacity.max(1),
            way_of: HashMap::default(),
            block: Vec::new(),
            prev: Vec::new(),
            next: Vec::new(),
            head: NIL,
            tail: NIL,
        }
    }

    fn unlink(&mut self, w: u32) {
        let (p, n) = (self.prev[w as usize], self.next[w as usize]);
        match p {
            NIL => self.head = n,
            p => self.next[p as usize] = n,
        }
        match n {
            NIL => self.tail = p,
            n => self.prev[n as usize] = p,
        }
    }

    fn push_front(&mut self, w: u32) {
        self.prev[w as usize] = NIL;
        self.next[w as usize] = self.head;
        match self.head {
            NIL => self.tail = w,
            h => self.prev[h as usize] = w,
        }
        self.head = w;
    }

    /// True on a hit; the block becomes the most recent.
    fn access(&mut self, block: u32) -> bool {
        if let Some(&w) = self.way_of.get(&block) {
            self.unlink(w);
            self.push_front(w);
            return true;
        }
        let w = if self.block.len() < self.capacity {
            self.block.push(block);
            self.prev.push(NIL);
            self.next.push(NIL);
            (self.block.len() - 1) as u32
        } else {
            // The least recent way makes room.
            let w = self.tail;
            self.unlink(w);
            self.way_of.remove(&self.block[w as usize]);
            self.block[w as usize] = block;
            w
        };
        self.way_of.insert(block, w);
        self.push_front(w);
        false
    }
}

/// The shadow of one emulated cache: the blocks it has seen (a bit per block number), and a
/// fully associative LRU cache of its size fed the same accesses.
pub struct Shadow {
    seen: Vec<u64>,
    full: FullyAssociative,
}

impl Shadow {
    pub fn new(c: &super::cache::CacheConfig) -> Self {
        Shadow { seen: Vec::new(), full: FullyAssociative::new((c.size_bytes / c.block_bytes) as usize) }
    }

    /// True the first time `block` is seen.
    fn first_sight(&mut self, block: u32) -> bool {
        let (w, bit) = ((block >> 6) as usize, 1u64 << (block & 63));
        if w >= self.seen.len() {
            self.seen.resize(w + 1, 0);
        }
        let first = self.seen[w] & bit == 0;
        self.seen[w] |= bit;
        first
    }

    /// Sees the emulated cache's access of `block`: `hit` is the cache's answer, `in_flight`
    /// whether a hit's line had not arrived yet.
    pub fn see(&mut self, block: u32, hit: bool, in_flight: bool, into: &mut MissClasses) {
        let first = self.first_sight(block);
        let full_hit = self.full.access(block);
        if hit {
            into.in_flight += in_flight as u64;
        } else if first {
            into.compulsory += 1;
        } else if !full_hit {
            into.capacity += 1;
        } else {
            into.conflict += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::golden::cache::{Cache, CacheConfig};

    /// A 2-block direct-mapped cache and its 2-block fully associative shadow on a stream with
    /// each class in it, worked by hand.
    #[test]
    fn each_class_on_a_hand_worked_stream() {
        let cfg = CacheConfig { size_bytes: 64, ways: 1, block_bytes: 32 };
        let (mut cache, mut shadow, mut m) = (Cache::new(&cfg), Shadow::new(&cfg), MissClasses::default());
        // 0 and 2 share set 0: 0, 2 compulsory; 0 again a conflict (the shadow holds both);
        // 4 compulsory; 2 a capacity miss (the shadow holds 0 and 4 now); 2 a hit.
        for b in [0, 2, 0, 4, 2, 2] {
            let hit = cache.access(b);
            shadow.see(b, hit, false, &mut m);
        }
        assert_eq!(m, MissClasses { compulsory: 3, capacity: 1, conflict: 1, in_flight: 0 });
    }

    /// A fully associative cache has no conflict misses: its shadow misses exactly when it does.
    #[test]
    fn a_fully_associative_cache_has_no_conflicts() {
        let cfg = CacheConfig { size_bytes: 8 * 64, ways: 8, block_bytes: 64 };
        let (mut cache, mut shadow, mut m) = (Cache::new(&cfg), Shadow::new(&cfg), MissClasses::default());
        let mut x = 12345u32;
        let mut misses = 0;
        for _ in 0..5000 {
            x = x.wrapping_mul(1664525).wrapping_add(1013904223);
            let b = (x >> 16) % 24;
            let hit = cache.access(b);
            misses += !hit as u64;
            shadow.see(b, hit, false, &mut m);
        }
        assert_eq!((m.conflict, m.misses()), (0, misses));
        assert_eq!(m.compulsory, 24);
    }
}
