// Rays, the TRV unit's slab test and the IST unit's Wald test. Twin: src/golden/ray.rs and
// src/golden/ist.rs, the same f32 operations in the same order.

const MIN_DIR: f32 = 1e-30;
// 1 + 4 ulp: `1 + 2γ₃` rounded up (Ize 2013), a conservative far distance.
const ROBUST_FAR: f32 = 1.0000005;

// +inf. A constant expression may not be infinite, and Tint (the browser's WGSL compiler)
// folds a bitcast of a literal: the bits are loaded from a variable, so it is made at run time.
fn inf() -> f32 {
    var bits = 0x7f800000u;
    return bitcast<f32>(bits);
}

// `Ray` is declared from Rust (`golden::Ray`, see gpu::layout).

// `HitRecord` is declared from Rust (`gpu::tni::HitRecord`, see gpu::layout).

// `Node` is declared from Rust (`bvh::Node`, see gpu::layout).

fn node_lo(n: Node) -> vec3<f32> {
    return vec3<f32>(n.lo_x, n.lo_y, n.lo_z);
}

fn node_hi(n: Node) -> vec3<f32> {
    return vec3<f32>(n.hi_x, n.hi_y, n.hi_z);
}

// `PrimAabb` is declared from Rust (`records::PrimAabb`, see gpu::layout).

fn prim_lo(p: PrimAabb) -> vec3<f32> {
    return vec3<f32>(p.lo_x, p.lo_y, p.lo_z);
}

fn prim_hi(p: PrimAabb) -> vec3<f32> {
    return vec3<f32>(p.hi_x, p.hi_y, p.hi_z);
}

// `TriAccel` is declared from Rust (`records::TriAccel`, see gpu::layout).

// The RD unit: components under MIN_DIR become signed zeros, whose reciprocals are ±inf; the
// slab test handles those axes by `par` without computing 0 · inf.
fn ray_par(d: vec3<f32>) -> vec3<bool> {
    return abs(d) < vec3<f32>(MIN_DIR);
}

fn ray_inv(d: vec3<f32>) -> vec3<f32> {
    let z = bitcast<vec3<f32>>(bitcast<vec3<u32>>(d) & vec3<u32>(0x80000000u));
    return vec3<f32>(1.0) / select(d, z, ray_par(d));
}

// The RD unit's ray order in the fast kernel: the ray at place `i` of the wave's queue, which
// hands out runs of `batch` places. In each whole block of `batch * lanes` places the k-th place
// of the q-th run is ray `k * lanes + q` of the block, so that `lanes` invocations that took
// consecutive runs trace neighbouring rays side by side; a last, partial block keeps its order.
// Twin: `golden::ray::batch_ray`.
fn batch_ray(i: u32, batch: u32, lanes: u32, count: u32) -> u32 {
    let block = batch * lanes;
    let base = i - i % block;
    if (count - base < block) {
        return i;
    }
    let r = i - base;
    return base + (r % batch) * lanes + r / batch;
}

// Entry and exit distance of one axis.
fn slab(o: f32, inv: f32, par: bool, lo: f32, hi: f32) -> vec2<f32> {
    let t0 = (lo - o) * inv;
    let t1 = (hi - o) * inv;
    let inside = lo <= o && o <= hi;
    let p = select(vec2<f32>(inf(), -inf()), vec2<f32>(-inf(), inf()), inside);
    return select(vec2<f32>(min(t0, t1), max(t0, t1)), p, par);
}

// (near, far): the box is hit when near <= far.
fn ray_box(o: vec3<f32>, inv: vec3<f32>, par: vec3<bool>, tmin: f32, tmax: f32, lo: vec3<f32>, hi: vec3<f32>) -> vec2<f32> {
    let x = slab(o.x, inv.x, par.x, lo.x, hi.x);
    let y = slab(o.y, inv.y, par.y, lo.y, hi.y);
    let z = slab(o.z, inv.z, par.z, lo.z, hi.z);
    let near = max(max(max(x.x, y.x), z.x), tmin);
    let far = min(min(min(x.y, y.y), z.y) * ROBUST_FAR, tmax);
    return vec2<f32>(near, far);
}

// Wald's test: (t, beta, gamma, 1) on a hit within (tmin, tmax), else w = 0. `zero` is a
// uniform 0: the products that feed adds go through `opaque_with`, so no FMA contraction makes
// the kernel round differently from its twin (which matters most far from the origin, where the
// plane equation cancels).
fn wald(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32, n_u: f32, n_v: f32, a: TriAccel, zero: u32) -> vec4<f32> {
    let k = a.id_k >> 30u;
    if (k == 3u) {
        return vec4<f32>(0.0);
    }
    let u = (k + 1u) % 3u;
    let v = (k + 2u) % 3u;
    let denom = d[k] + opaque_with(n_u * d[u], zero) + opaque_with(n_v * d[v], zero);
    let numer = a.n_d - o[k] - opaque_with(n_u * o[u], zero) - opaque_with(n_v * o[v], zero);
    let t = numer / denom;
    if (!(t > tmin && t < tmax)) {
        return vec4<f32>(0.0);
    }
    let hu = o[u] + opaque_with(t * d[u], zero);
    let hv = o[v] + opaque_with(t * d[v], zero);
    let beta = opaque_with(hu * a.b_nu, zero) + opaque_with(hv * a.b_nv, zero) + a.b_d;
    if (beta < 0.0) {
        return vec4<f32>(0.0);
    }
    let gamma = opaque_with(hu * a.c_nu, zero) + opaque_with(hv * a.c_nv, zero) + a.c_d;
    if (gamma < 0.0 || beta + gamma > 1.0) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(t, beta, gamma, 1.0);
}

// `records::min_first` and `max_first`: `a` on a tie, so a bound keeps the same zero of
// min(-0, +0) as the twin (WGSL's min and max may return either).
fn min_first(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return select(a, b, b < a);
}

fn max_first(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return select(a, b, b > a);
}

// The axis of the largest of three non-negative values (ties as `golden::ray::max_axis`).
fn max_axis(a: vec3<f32>) -> u32 {
    var k = 2u;
    if (a.x > a.y) {
        if (a.x > a.z) {
            k = 0u;
        }
    } else if (a.y > a.z) {
        k = 1u;
    }
    return k;
}

// `x` as it is, hidden from the compiler by an xor with a zero it cannot see (a parameter word
// read at run time, from a uniform or a storage buffer): a product passed through it cannot be
// fused into an FMA with the add it feeds, so it is rounded on its own as in Rust.
fn opaque_with(x: f32, zero: u32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ zero);
}

// The watertight test (Woop, Benthin, Wald 2013) on a triangle's vertices `a`, `b`, `c` and index
// word `id_k`: (t, beta, gamma, 1) on a hit within (tmin, tmax), else w = 0. Twin:
// `golden::ist::watertight`. Every product that feeds an add is `opaque`: an FMA there would
// round the two triangles of a shared edge differently and open the very gaps this test closes.
fn watertight(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32, a0: vec3<f32>, b0: vec3<f32>, c0: vec3<f32>, id_k: u32, zero: u32) -> vec4<f32> {
    if ((id_k >> 30u) == 3u) {
        return vec4<f32>(0.0);
    }
    let kz = max_axis(abs(d));
    var kx = (kz + 1u) % 3u;
    var ky = (kz + 2u) % 3u;
    if (d[kz] < 0.0) {
        let tmp = kx;
        kx = ky;
        ky = tmp;
    }
    let sx = d[kx] / d[kz];
    let sy = d[ky] / d[kz];
    let sz = 1.0 / d[kz];
    let a = a0 - o;
    let b = b0 - o;
    let c = c0 - o;
    let ax = a[kx] - opaque_with(sx * a[kz], zero);
    let ay = a[ky] - opaque_with(sy * a[kz], zero);
    let bx = b[kx] - opaque_with(sx * b[kz], zero);
    let by = b[ky] - opaque_with(sy * b[kz], zero);
    let cx = c[kx] - opaque_with(sx * c[kz], zero);
    let cy = c[ky] - opaque_with(sy * c[kz], zero);
    let u = opaque_with(cx * by, zero) - opaque_with(cy * bx, zero);
    let wb = opaque_with(ax * cy, zero) - opaque_with(ay * cx, zero);
    let wc = opaque_with(bx * ay, zero) - opaque_with(by * ax, zero);
    if ((u < 0.0 || wb < 0.0 || wc < 0.0) && (u > 0.0 || wb > 0.0 || wc > 0.0)) {
        return vec4<f32>(0.0);
    }
    let det = u + wb + wc;
    if (det == 0.0) {
        return vec4<f32>(0.0);
    }
    let az = sz * a[kz];
    let bz = sz * b[kz];
    let cz = sz * c[kz];
    let t = (opaque_with(u * az, zero) + opaque_with(wb * bz, zero) + opaque_with(wc * cz, zero)) / det;
    if (!(t > tmin && t < tmax)) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(t, wb / det, wc / det, 1.0);
}
