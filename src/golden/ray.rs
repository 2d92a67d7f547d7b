//! Rays, hits, and the TRV unit's ray-box slab test.

use glam::Vec3;

/// Closest-hit rays (primary, reflection) search the nearest hit; shadow rays stop at the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum RayKind {
    Closest,
    Shadow,
}

crate::wgsl_struct! {
    /// A ray with its valid interval `(tmin, tmax)`; hits need `tmin < t < tmax`.
    #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct Ray {
        pub origin: [f32; 3],
        pub tmin: f32,
        pub dir: [f32; 3],
        pub tmax: f32,
    }
}

const _: () = assert!(std::mem::size_of::<Ray>() == 32);

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Ray {
        Ray { origin: origin.to_array(), tmin, dir: dir.to_array(), tmax }
    }

    pub fn o(&self) -> Vec3 {
        Vec3::from(self.origin)
    }

    pub fn d(&self) -> Vec3 {
        Vec3::from(self.dir)
    }
}

/// The nearest (or, for shadow rays, the first) hit of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    /// Index in leaf order (the primAABB / triAccel slot).
    pub prim: u32,
    /// Index in scene order (from the triAccel record).
    pub id: u32,
    /// Barycentrics of vertices B and C.
    pub beta: f32,
    pub gamma: f32,
}

pub use crate::records::max_axis;

/// Direction components smaller than this are flushed to (signed) zero before the reciprocal,
/// so that the Rust twin and every GPU (some flush denormals, some do not) agree on which axes
/// are parallel: those get an infinite reciprocal and the slab test treats them exactly.
pub const MIN_DIR: f32 = 1e-30;

/// The RD unit's reciprocal direction: ±inf on parallel axes.
pub fn inv_dir(d: [f32; 3]) -> [f32; 3] {
    d.map(|c| 1.0 / if c.abs() < MIN_DIR { 0.0f32.copysign(c) } else { c })
}

/// The RD unit's ray order in the fast kernel (`batch_ray` in `shaders/common_ray.wgsl`): the ray
/// at place `i` of a wave's queue of `count` rays, handed out in runs of `batch` places. In each
/// whole block of `batch * lanes` places, the k-th place of the q-th run is ray `k * lanes + q`
/// of the block: invocations that took consecutive runs trace neighbouring rays side by side.
/// A last, partial block keeps its order. A permutation of `0..count`.
pub fn batch_ray(i: u32, batch: u32, lanes: u32, count: u32) -> u32 {
    let block = batch * lanes;
    let base = i - i % block;
    if count - base < block {
        return i;
    }
    let r = i - base;
    base + (r % batch) * lanes + r / batch
}

/// `1 + 2γ₃` rounded up (Ize 2013): scaling the far distance of a slab test by this makes it
/// conservative against the rounding of its operations, so a box is never missed by a ray that
/// hits what it bounds.
pub const ROBUST_FAR: f32 = 1.0 + 4.0 * f32::EPSILON;

/// One slab: the interval of t inside `[lo, hi]` along one axis. A parallel axis (infinite
/// reciprocal) is inside for all t when the origin lies in the slab, boundary included, and
/// never otherwise — computed without `0 · ∞`, the NaN a plain slab test makes there.
#[inline]
fn slab(o: f32, inv: f32, lo: f32, hi: f32) -> (f32, f32) {
    if inv.is_infinite() {
        if lo <= o && o <= hi {
            (f32::NEG_INFINITY, f32::INFINITY)
        } else {
            (f32::INFINITY, f32::NEG_INFINITY)
        }
    } else {
        let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
        (t0.min(t1), t0.max(t1))
    }
}

/// The slab test's entry and exit distances: the box is hit when `near <= far`. Operation order
/// is the kernel's (`shaders/common_ray.wgsl`).
#[inline]
pub fn ray_box_interval(o: [f32; 3], inv: [f32; 3], tmin: f32, tmax: f32, lo: [f32; 3], hi: [f32; 3]) -> (f32, f32) {
    let (x0, x1) = slab(o[0], inv[0], lo[0], hi[0]);
    let (y0, y1) = slab(o[1], inv[1], lo[1], hi[1]);
    let (z0, z1) = slab(o[2], inv[2], lo[2], hi[2]);
    let near = x0.max(y0).max(z0).max(tmin);
    let far = (x1.min(y1).min(z1) * ROBUST_FAR).min(tmax);
    (near, far)
}

/// The slab test: the entry distance when the ray's interval `[tmin, tmax]` overlaps the box.
#[inline]
pub fn ray_box(o: [f32; 3], inv: [f32; 3], tmin: f32, tmax: f32, lo: [f32; 3], hi: [f32; 3]) -> Option<f32> {
    let (near, far) = ray_box_interval(o, inv, tmin, tmax, lo, hi);
    (near <= far).then_some(near)
}
