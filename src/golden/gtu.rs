//! The GTU's twin (paper §3.3): per frame, in leaf order, fetch each triangle's vertices,
//! compute its `PrimAabb` and `TriAccel`, then refit the tree bottom-up. The interpolation's
//! twin is `Mesh::positions_at` (`KeySample::lerp`). `shaders/gtu_geometry.wgsl` and
//! `shaders/gtu_refit.wgsl` compute the same bits (`src/gpu/gtu.rs` is their host).

use crate::bvh::{refit, Bvh};
use crate::records::{records, PrimAabb, TriAccel, TriVerts};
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

/// The nodes a refit must visit, level by level (root level first), when only the triangles
/// with `moved[id]` (scene order) changed: those whose subtree holds one. The others keep their
/// boxes and SATO bits, which is what skipping static geometry relies on.
pub fn refit_lists(bvh: &Bvh, moved: &[bool]) -> Vec<Vec<u32>> {
    let mut dirty = vec![false; bvh.nodes.len()];
    for range in bvh.levels.iter().rev() {
        for i in range.clone() {
            let n = bvh.nodes[i as usize];
            dirty[i as usize] = if n.is_leaf() {
                let s = n.link as usize;
                bvh.perm[s..s + n.count() as usize].iter().any(|&id| moved[id as usize])
            } else {
                dirty[n.link as usize] || dirty[n.link as usize + 1]
            };
        }
    }
    bvh.levels.iter().map(|r| r.clone().filter(|&i| dirty[i as usize]).collect()).collect()
}

/// The watertight IST's vertex records in leaf order. `accs` supplies each slot's index word,
/// so degenerate triangles stay marked.
pub fn tri_verts(tris: &[[Vec3; 3]], perm: &[u32], accs: &[TriAccel]) -> Vec<TriVerts> {
    perm.par_iter().zip(accs.par_iter()).map(|(&id, a)| TriVerts::of(tris[id as usize], a)).collect()
}

/// The vertex records `ist` reads: [`tri_verts`] for the watertight IST, none for Wald's (the
/// GTU makes them only when asked).
pub fn verts_for(ist: crate::golden::Ist, tris: &[[Vec3; 3]], perm: &[u32], accs: &[TriAccel]) -> Vec<TriVerts> {
    match ist {
        crate::golden::Ist::Wald => Vec::new(),
        crate::golden::Ist::Watertight => tri_verts(tris, perm, accs),
    }
}
