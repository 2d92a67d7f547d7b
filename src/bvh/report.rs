//! The tree report: what Table 1 and Fig. 8 of the paper count.

use super::{BuildParams, Bvh};
use crate::bvh::node::half_area;

#[derive(Clone, Debug, serde::Serialize)]
pub struct TreeReport {
    pub nodes: usize,
    pub leaves: usize,
    pub triangles: usize,
    pub avg_tris_per_leaf: f64,
    pub max_tris_per_leaf: u32,
    pub depth: u32,
    /// SAH cost with the tree's own KT and KI, relative to a ray hitting the root box.
    pub sah_cost: f64,
    /// Node data: nodes × 32 B, triple-buffered (CPU → upload, GTU, T&I).
    pub node_bytes: u64,
    /// PrimAABB boxes: 24 B each (the 8 B of Wald data in their padding not counted), double
    /// buffered; only for trees traversed with primAABB tests.
    pub prim_aabb_bytes: u64,
    /// Triangle index list: 4 B per triangle, double-buffered.
    pub index_bytes: u64,
    /// The sum: the tree size of Fig. 8.
    pub tree_bytes: u64,
}

impl TreeReport {
    pub fn of(bvh: &Bvh, p: &BuildParams) -> Self {
        let root_area = bvh.nodes[0].surface_area().max(f32::MIN_POSITIVE) as f64;
        let mut leaves = 0;
        let mut max_leaf = 0;
        let mut sah = 0.0;
        for (i, n) in bvh.nodes.iter().enumerate() {
            if i == 1 && bvh.nodes.len() > 1 {
                continue; // padding
            }
            let a = half_area(n.min, n.max) as f64 / root_area;
            if n.is_leaf() {
                leaves += 1;
                max_leaf = max_leaf.max(n.count());
                sah += p.ki as f64 * n.count() as f64 * a;
            } else {
                sah += p.kt as f64 * a;
            }
        }
        let tris = bvh.perm.len();
        let nodes = bvh.node_count();
        let node_bytes = nodes as u64 * 32 * 3;
        let prim_aabb_bytes = tris as u64 * 24 * if p.prim_aabb { 2 } else { 1 };
        let index_bytes = tris as u64 * 4 * 2;
        TreeReport {
            nodes,
            leaves,
            triangles: tris,
            avg_tris_per_leaf: tris as f64 / leaves as f64,
            max_tris_per_leaf: max_leaf,
            depth: bvh.depth(),
            sah_cost: sah,
            node_bytes,
            prim_aabb_bytes,
            index_bytes,
            tree_bytes: node_bytes + prim_aabb_bytes + index_bytes,
        }
    }
}
