//! The IST unit: Wald's ray-triangle test on the precomputed `TriAccel` (Wald 2004, §7.1).

use super::ray::Ray;
use crate::records::{PrimAabb, TriAccel, DEGENERATE_K};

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
