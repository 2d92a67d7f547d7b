//! The f64 watertight oracle: Woop, Benthin and Wald's watertight ray-triangle test (JCGT 2013)
//! in double precision on the original vertices — a ray through a shared edge or vertex of a
//! closed mesh hits one of its triangles, never none. Two drivers: brute force over every
//! triangle (small inputs), and a traversal of a tree's boxes in f64 with a padded slab test
//! (boxes from exact f32 min/max bound their triangles exactly), which finds the same nearest
//! hit at BVH speed.

use super::ray::{Ray, RayKind};
use crate::bvh::Node;
use glam::{DVec3, Vec3};

/// The oracle's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OracleHit {
    pub t: f64,
    /// Scene-order triangle index.
    pub id: u32,
    /// Barycentrics (u, v, w) of vertices A, B, C: all ≥ 0, sum 1.
    pub bary: [f64; 3],
}

/// The watertight test in f64. Returns `(t, [u, v, w])` for `tmin < t < tmax`; two-sided.
pub fn watertight(o: DVec3, d: DVec3, tmin: f64, tmax: f64, v: [DVec3; 3]) -> Option<(f64, [f64; 3])> {
    let ad = d.abs();
    let kz = if ad.x > ad.y {
        if ad.x > ad.z {
            0
        } else {
            2
        }
    } else if ad.y > ad.z {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let (sx, sy, sz) = (d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
    let [a, b, c] = v.map(|p| p - o);
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    let u = cx * by - cy * bx;
    let vv = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + vv + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = u * (sz * a[kz]) + vv * (sz * b[kz]) + w * (sz * c[kz]);
    let t = t_scaled / det;
    if !(t > tmin && t < tmax) {
        return None;
    }
    Some((t, [u / det, vv / det, w / det]))
}

fn dv(p: Vec3) -> DVec3 {
    p.as_dvec3()
}

fn ray64(r: &Ray) -> (DVec3, DVec3) {
    (dv(r.o()), dv(r.d()))
}

/// Nearest (or, for shadow rays, any) hit by testing every triangle (scene order).
pub fn brute_force(ray: &Ray, kind: RayKind, tris: &[[Vec3; 3]]) -> Option<OracleHit> {
    let (o, d) = ray64(ray);
    let mut best: Option<OracleHit> = None;
    for (id, t) in tris.iter().enumerate() {
        let tmax = best.map_or(ray.tmax as f64, |b| b.t);
        if let Some((t, bary)) = watertight(o, d, ray.tmin as f64, tmax, t.map(dv)) {
            best = Some(OracleHit { t, id: id as u32, bary });
            if kind == RayKind::Shadow {
                break;
            }
        }
    }
    best
}

/// f64 slab test with a relative pad, so it never misses what an exact box bounds.
fn slab64(o: DVec3, inv: DVec3, tmin: f64, tmax: f64, lo: [f32; 3], hi: [f32; 3]) -> bool {
    let pad = 1e-9
        * (DVec3::from(lo.map(|x| x as f64)).abs().max(DVec3::from(hi.map(|x| x as f64)).abs())).max_element()
        + 1e-30;
    let (lo, hi) = (DVec3::from(lo.map(|x| x as f64)) - pad, DVec3::from(hi.map(|x| x as f64)) + pad);
    let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
    let near = t0.min(t1).max_element().max(tmin);
    let far = t0.max(t1).min_element().min(tmax);
    near <= far * (1.0 + 1e-12)
}

/// Nearest hit over a tree: `tris` in scene order, `perm` the tree's leaf order. Ties in t
/// between triangles go to the lower scene index, so the answer does not depend on the tree.
pub fn traverse(ray: &Ray, kind: RayKind, nodes: &[Node], perm: &[u32], tris: &[[Vec3; 3]]) -> Option<OracleHit> {
    let (o, d) = ray64(ray);
    // ±0 components give ±inf reciprocals; the pad keeps 0·inf out of the slab test.
    let inv = DVec3::ONE / d.map(|c| if c == 0.0 { 1e-300 } else { c });
    let mut best: Option<OracleHit> = None;
    let mut stack = vec![0u32];
    while let Some(i) = stack.pop() {
        let n = &nodes[i as usize];
        let tmax = best.map_or(ray.tmax as f64, |b| b.t);
        if !slab64(o, inv, ray.tmin as f64, tmax, n.min, n.max) {
            continue;
        }
        if n.is_leaf() {
            for &id in &perm[n.link as usize..(n.link + n.count()) as usize] {
                // Accept t equal to the best so far, so that ties resolve by index below.
                let tmax = best.map_or(ray.tmax as f64, |b| b.t.next_up());
                if let Some((t, bary)) = watertight(o, d, ray.tmin as f64, tmax, tris[id as usize].map(dv)) {
                    if best.is_none_or(|b| t < b.t || (t == b.t && id < b.id)) {
                        best = Some(OracleHit { t, id, bary });
                    }
                    if kind == RayKind::Shadow {
                        return best;
                    }
                }
            }
        } else {
            stack.push(n.link);
            stack.push(n.link + 1);
        }
    }
    best
}

/// Distance from a point to the nearest edge (as a segment) of a triangle, in f64.
pub fn edge_distance(p: DVec3, v: [Vec3; 3]) -> f64 {
    let v = v.map(dv);
    (0..3)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let ab = b - a;
            let s =
                if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
            (p - (a + ab * s)).length()
        })
        .fold(f64::INFINITY, f64::min)
}
