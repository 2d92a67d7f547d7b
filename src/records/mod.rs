//! The per-triangle records of DESIGN §3 and paper Fig. 3, computed by the GTU every frame in
//! leaf order and uploaded to the T&I unit as-is. Together a `PrimAabb` and a `TriAccel` hold the
//! triangle's AABB (24 B), Wald's precomputed triangle (9 words: 36 B, the projection axis packed
//! into the index word) and the original triangle index: 64 B, one cache block.

mod prim_aabb;
mod tri_accel;
mod tri_verts;

pub use prim_aabb::PrimAabb;
pub use tri_accel::{TriAccel, DEGENERATE_K};
pub use tri_verts::TriVerts;

use glam::Vec3;

/// Both records of one triangle. `id` is its index in scene order (for shading).
pub fn records(v: [Vec3; 3], id: u32) -> (PrimAabb, TriAccel) {
    let (nu, nv, acc) = TriAccel::wald(v, id);
    (PrimAabb::of(v, nu, nv), acc)
}

/// The smaller of `a` and `b`, `a` on a tie: the kernels' `select(a, b, b < a)`. `f32::min` and
/// WGSL's `min` may return either zero of `min(-0, +0)`; bounds made this way keep the same one
/// on every backend, so records and refitted nodes equal their twins bit for bit.
#[inline]
pub fn min_first(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

/// The larger of `a` and `b`, `a` on a tie: the kernels' `select(a, b, b > a)`.
#[inline]
pub fn max_first(a: f32, b: f32) -> f32 {
    if b > a {
        b
    } else {
        a
    }
}

/// The axis of the largest of three non-negative values; on ties the later axis, as the
/// kernels' `max_axis` (the projection axis of Wald's test, the shear axis of the watertight one).
#[inline]
pub fn max_axis(a: [f32; 3]) -> usize {
    if a[0] > a[1] {
        if a[0] > a[2] {
            0
        } else {
            2
        }
    } else if a[1] > a[2] {
        1
    } else {
        2
    }
}
