//! The GTU's twin (paper §3.3): per frame, in leaf order, fetch each triangle's vertices,
//! compute its `PrimAabb` and `TriAccel`, then refit the tree bottom-up.

use crate::bvh::{refit, Bvh};
use crate::records::{records, PrimAabb, TriAccel};
use glam::Vec3;
use rayon::prelude::*;

/// The records of every triangle, in the tree's leaf order. `tris` is in scene order.
pub fn geometry(tris: &[[Vec3; 3]], perm: &[u32]) -> (Vec<PrimAabb>, Vec<TriAccel>) {
    perm.par_iter().map(|&id| records(tris[id as usize], id)).unzip()
}

/// Geometry, then refit: what the T&I unit reads this frame.
pub fn update(bvh: &mut Bvh, tris: &[[Vec3; 3]]) -> (Vec<PrimAabb>, Vec<TriAccel>) {
    let (prims, accs) = geometry(tris, &bvh.perm);
    refit(bvh, &prims);
    (prims, accs)
}
