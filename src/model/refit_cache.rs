//! The GTU's BV refit caches (paper §3.3: "Each BV refit unit has a cache including node data and
//! primAABB data"; §4.2: 256-byte blocks "for data prefetching with a sequential access pattern")
//! fed the refit's own reads, in the order the units make them: level by level from the deepest
//! (§3.3: "Only if all BV refit units finish the current updates, further BV updates at the upper
//! levels of the tree are started"), each level's nodes split into equal consecutive parts, one
//! per unit ("the number of nodes at the level divided by the number of parallel units"). A node
//! reads itself, then its primAABBs (a leaf) or its two children (an inner node); its write goes
//! through to memory and does not touch the cache (§3.3: write-through).

use crate::bvh::Bvh;
use crate::golden::cache::{Cache, CacheConfig, CacheStats};

/// Hits and misses of all the refit units' caches over one refit of `lists` (the nodes of each
/// level, root level first: `golden::gtu::refit_lists`).
pub fn emulate(bvh: &Bvh, lists: &[Vec<u32>], units: u32, cfg: &CacheConfig) -> CacheStats {
    let shift = cfg.block_bytes.trailing_zeros();
    // Nodes from address 0, the primAABBs after them on a block boundary.
    let node_bytes = bvh.nodes.len() as u64 * 32;
    let prim_base = node_bytes.div_ceil(cfg.block_bytes as u64) * cfg.block_bytes as u64;
    let mut caches: Vec<Cache> = (0..units.max(1)).map(|_| Cache::new(cfg)).collect();
    let mut stats = CacheStats::default();
    let mut read = |cache: &mut Cache, addr: u64, bytes: u64| {
        for b in (addr >> shift)..=((addr + bytes - 1) >> shift) {
            stats.record(cache.access(b as u32));
        }
    };
    for level in lists.iter().rev() {
        let per = level.len().div_ceil(caches.len()).max(1);
        for (cache, part) in caches.iter_mut().zip(level.chunks(per)) {
            for &i in part {
                let n = bvh.nodes[i as usize];
                read(cache, i as u64 * 32, 32);
                if n.is_leaf() {
                    read(cache, prim_base + n.link as u64 * 32, n.count() as u64 * 32);
                } else {
                    read(cache, n.link as u64 * 32, 64);
                }
            }
        }
    }
    stats
}
