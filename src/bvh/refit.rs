//! The CPU refit, twin of the GTU's BV refit unit (paper §3.3, `shaders/gtu_refit.wgsl`):
//! bottom-up, level by level, each node's box the union of its children's (inner) or of its
//! primAABBs (leaf), and the SATO bit recomputed from the new child boxes.

use super::node::{sato_bit, Node};
use super::Bvh;
use crate::records::{max_first, min_first, PrimAabb};

fn union(a: ([f32; 3], [f32; 3]), lo: [f32; 3], hi: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let mut r = a;
    for i in 0..3 {
        r.0[i] = min_first(r.0[i], lo[i]);
        r.1[i] = max_first(r.1[i], hi[i]);
    }
    r
}

const EMPTY: ([f32; 3], [f32; 3]) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);

/// Refits `bvh` to `prims` (in leaf order). Processes levels from the deepest to the root; the
/// nodes of one level are independent, which is what the GPU kernel parallelises.
pub fn refit(bvh: &mut Bvh, prims: &[PrimAabb]) {
    assert_eq!(prims.len(), bvh.perm.len(), "refit: one primAABB per triangle in leaf order");
    for range in bvh.levels.clone().into_iter().rev() {
        for i in range {
            let n = bvh.nodes[i as usize];
            let b = if n.is_leaf() {
                let s = n.link as usize;
                prims[s..s + n.count() as usize].iter().fold(EMPTY, |b, p| union(b, p.min, p.max))
            } else {
                let (l, r) = (bvh.nodes[n.link as usize], bvh.nodes[n.link as usize + 1]);
                let meta = sato_bit(&l, &r);
                bvh.nodes[i as usize].meta = meta;
                union(union(EMPTY, l.min, l.max), r.min, r.max)
            };
            let node: &mut Node = &mut bvh.nodes[i as usize];
            node.min = b.0;
            node.max = b.1;
        }
    }
}
