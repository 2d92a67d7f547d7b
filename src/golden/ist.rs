//! The IST unit: Wald's ray-triangle test on the precomputed `TriAccel` (Wald 2004, §7.1), and
//! the watertight test on the vertices (`TriVerts`), selected with `--ist watertight`.

use super::ray::Ray;
use crate::records::{PrimAabb, TriAccel, TriVerts, DEGENERATE_K};

/// `(t, beta, gamma)` when the ray hits the triangle within `(ray.tmin, tmax)`. `tmax` is the
/// current closest hit (it shrinks during traversal). Operation order is the kernel's.
#[inline]
pub fn wald(ray: &Ray, tmax: f32, p: &PrimAabb, a: &TriAccel) -> Option<(f32, f32, f32)> {
    let k = a.id_k >> 30;
    if k == DEGENERATE_K {
        return None;
    }
    let (k, u, v) = (k as usize, ((k + 1) % 3) as usize, ((k + 2) % 3) as usize);
    let (o, d) = (ray.origin, ray.dir);
    let denom = d[k] + p.n_u * d[u] + p.n_v * d[v];
    let numer = a.n_d - o[k] - p.n_u * o[u] - p.n_v * o[v];
    let t = numer / denom;
    // Also rejects NaN (a ray in the triangle's plane: 0/0) and ±inf.
    if !(t > ray.tmin && t < tmax) {
        return None;
    }
    let hu = o[u] + t * d[u];
    let hv = o[v] + t * d[v];
    let beta = hu * a.b_nu + hv * a.b_nv + a.b_d;
    if beta < 0.0 {
        return None;
    }
    let gamma = hu * a.c_nu + hv * a.c_nv + a.c_d;
    if gamma < 0.0 || beta + gamma > 1.0 {
        return None;
    }
    Some((t, beta, gamma))
}

/// The ray-space shear of the watertight test: `kz` is the axis of the largest direction
/// component, `kx`, `ky` the other two (swapped when `d[kz] < 0`, which keeps the winding), and
/// `(sx, sy, sz)` the shear that maps the ray onto the +z axis. Per ray; computed per test here
/// as in the kernel (hardware would keep it with the ray).
#[derive(Clone, Copy, Debug)]
pub struct Shear {
    pub kx: usize,
    pub ky: usize,
    pub kz: usize,
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
}

#[inline]
pub fn shear(d: [f32; 3]) -> Shear {
    let kz = super::ray::max_axis(d.map(f32::abs));
    let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    Shear { kx, ky, kz, sx: d[kx] / d[kz], sy: d[ky] / d[kz], sz: 1.0 / d[kz] }
}

/// The watertight ray-triangle test (Woop, Benthin and Wald 2013) without its f64 fallback:
/// `(t, beta, gamma)` on a hit within `(ray.tmin, tmax)`. Watertight because a shared edge's
/// function is computed from the same two transformed vertices in both triangles (the transform
/// is per vertex), so the two values are exact negatives and a ray cannot pass between them;
/// a zero edge value counts as inside, so a ray through an edge or vertex hits at least one
/// triangle. The vertices are taken relative to the ray origin first, which also keeps `t`
/// accurate far from the world origin (Wald's plane equation cancels there). Operation order is
/// the kernel's (`watertight` in shaders/common_ray.wgsl).
#[inline]
pub fn watertight(ray: &Ray, tmax: f32, v: &TriVerts) -> Option<(f32, f32, f32)> {
    if v.is_degenerate() {
        return None;
    }
    let Shear { kx, ky, kz, sx, sy, sz } = shear(ray.dir);
    let o = ray.origin;
    let rel = |p: [f32; 3]| [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    let (a, b, c) = (rel(v.a), rel(v.b), rel(v.c));
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    let u = cx * by - cy * bx;
    let w_b = ax * cy - ay * cx;
    let w_c = bx * ay - by * ax;
    if (u < 0.0 || w_b < 0.0 || w_c < 0.0) && (u > 0.0 || w_b > 0.0 || w_c > 0.0) {
        return None;
    }
    let det = u + w_b + w_c;
    if det == 0.0 {
        return None;
    }
    let (az, bz, cz) = (sz * a[kz], sz * b[kz], sz * c[kz]);
    let t = (u * az + w_b * bz + w_c * cz) / det;
    // Also rejects NaN (a zero direction) and ±inf.
    if !(t > ray.tmin && t < tmax) {
        return None;
    }
    Some((t, w_b / det, w_c / det))
}
