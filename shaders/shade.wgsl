// Whitted shading (paper §3.1, the programmable shaders): shades one wave of closest-hit rays
// and one wave of shadow rays, and emits the next waves' rays into sparse slots (one per input
// ray and kind) that compact.wgsl packs in order. Twin: src/golden/shade.rs, the same f32
// operations in the same order (a GPU may fuse multiply-adds; the render test counts the pixels
// where that shows). Prepended on the host: common_ray.wgsl (`Ray`, `HitRecord`, `PrimAabb`,
// `TriAccel`, `inf`) and common_path.wgsl (`Path`, `Emit`).

const AMBIENT: f32 = 0.08;
const SKY_HORIZON: vec3<f32> = vec3<f32>(0.80, 0.85, 0.90);
const SKY_ZENITH: vec3<f32> = vec3<f32>(0.25, 0.45, 0.80);
const NO_HIT: u32 = 0xffffffffu;

// `ShadeParams` is declared from Rust (`gpu::wavefront::ShadeParams`, see gpu::layout).

// `TriShade` is declared from Rust (`golden::shade::TriShade`, see gpu::layout).

// Read-only storage, not a uniform: see raygen.wgsl.
@group(0) @binding(0) var<storage, read> sp: ShadeParams;
@group(0) @binding(1) var<storage, read> rays: array<Ray>;
@group(0) @binding(2) var<storage, read> hits: array<HitRecord>;
@group(0) @binding(3) var<storage, read> paths: array<Path>;
@group(0) @binding(4) var<storage, read> prims: array<PrimAabb>; // paged: records
@group(0) @binding(5) var<storage, read> tris: array<TriAccel>; // paged: records
@group(0) @binding(6) var<storage, read> tri_shade: array<TriShade>; // paged: shading
// The tile's pixels (linear RGB as f32 bits), then each workgroup's counts of the five
// `Skips`, in field order, in two words of its own (a binding of their own would pass the 10).
@group(0) @binding(8) var<storage, read_write> image: array<vec4<u32>>;
@group(0) @binding(9) var<storage, read_write> emit_shadow: array<Emit>;
@group(0) @binding(10) var<storage, read_write> emit_reflection: array<Emit>;

var<workgroup> wg_skips: array<atomic<u32>, 5>;

// glam's `dot`: ((x·x) + y·y) + z·z, written out so no backend reorders it.
fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

// glam's `normalize`: times the reciprocal of the length.
fn normalize3(a: vec3<f32>) -> vec3<f32> {
    return a * (1.0 / sqrt(dot3(a, a)));
}

fn sky(d: vec3<f32>) -> vec3<f32> {
    let s = d.y * 0.5 + 0.5;
    return SKY_HORIZON + (SKY_ZENITH - SKY_HORIZON) * s;
}

// The geometric normal from the Wald data (golden `raygen::normal`).
fn tri_normal(p: PrimAabb, a: TriAccel) -> vec3<f32> {
    let k = a.id_k >> 30u;
    var n = vec3<f32>(0.0);
    n[k] = 1.0;
    n[(k + 1u) % 3u] = p.n_u;
    n[(k + 2u) % 3u] = p.n_v;
    return normalize3(n);
}

// Wächter and Binder's origin offset (golden `raygen::offset_origin`).
fn offset_axis(p: f32, n: f32) -> f32 {
    let off = i32(256.0 * n);
    let pi = bitcast<f32>(bitcast<i32>(p) + select(off, -off, p < 0.0));
    return select(pi, p + (1.0 / 65536.0) * n, abs(p) < 1.0 / 32.0);
}

const OFFSET_EPSILON: f32 = 1e-4;

// golden `Offset::apply`.
fn offset_origin(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    if (sp.offset == 1u) {
        let z = sp.zero;
        return vec3<f32>(
            p.x + opaque_with(n.x * OFFSET_EPSILON, z),
            p.y + opaque_with(n.y * OFFSET_EPSILON, z),
            p.z + opaque_with(n.z * OFFSET_EPSILON, z),
        );
    }
    return vec3<f32>(offset_axis(p.x, n.x), offset_axis(p.y, n.y), offset_axis(p.z, n.z));
}

fn corner_normal(s: TriShade, c: u32) -> vec3<f32> {
    return vec3<f32>(s.normals[3u * c], s.normals[3u * c + 1u], s.normals[3u * c + 2u]);
}

// golden `shade::smooth_normal`: the vertex normals blended by the hit's barycentrics, unit
// length, on the side of `ng`; `ng` where the blend vanishes.
fn smooth_normal(h: HitRecord, s: TriShade, ng: vec3<f32>) -> vec3<f32> {
    let na = corner_normal(s, 0u);
    let nb = corner_normal(s, 1u);
    let nc = corner_normal(s, 2u);
    let alpha = 1.0 - h.beta - h.gamma;
    let n = na * alpha + nb * h.beta + nc * h.gamma;
    let l2 = dot3(n, n);
    // `l2 > 0` is false for NaN; `l2 <= max` rejects inf.
    if (!(l2 > 0.0 && l2 <= 0x1.fffffep+127f)) {
        return ng;
    }
    let u = n * (1.0 / sqrt(l2));
    return select(u, -u, dot3(u, ng) < 0.0);
}

fn no_emit() -> Emit {
    return Emit(Ray(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0), Path(vec3<f32>(0.0), NO_PIXEL));
}

fn skip(code: u32) {
    atomicAdd(&wg_skips[code], 1u);
}

fn add_light(pixel: u32, light: vec3<f32>) {
    image[pixel] = bitcast<vec4<u32>>(bitcast<vec4<f32>>(image[pixel]) + vec4<f32>(light, 0.0));
}

@compute @workgroup_size(256)
fn shade_hits(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
) {
    if (lid < 5u) {
        atomicStore(&wg_skips[lid], 0u);
    }
    workgroupBarrier();
    let i = gid.x;
    if (i < sp.ray_count) {
        shade_one(i);
    }
    workgroupBarrier();
    if (lid == 0u) {
        // Dispatches run in order and each workgroup owns its words: no atomics needed.
        let t = sp.tile_rays + 2u * wg.x;
        let c = vec4<u32>(atomicLoad(&wg_skips[0]), atomicLoad(&wg_skips[1]), atomicLoad(&wg_skips[2]), atomicLoad(&wg_skips[3]));
        image[t] = image[t] + c;
        image[t + 1u] = image[t + 1u] + vec4<u32>(atomicLoad(&wg_skips[4]), 0u, 0u, 0u);
    }
}

fn shade_one(i: u32) {
    let ray = rays[i];
    // Every wave's rays carry paths; raygen writes the primary wave's.
    let path = paths[i];
    let w = path.weight;
    var shadow = no_emit();
    var refl = no_emit();
    let h = hits[i];
    var add: vec3<f32>;
    if (h.prim == NO_HIT) {
        add = w * sky(ray.dir);
    } else {
        let m = tri_shade_ld(h.id);
        // golden `raygen::surface`: the hit point and the normal facing the ray.
        // golden `raygen::surface`: o + t d, then onto the triangle's plane along axis k.
        var p = ray.origin + ray.dir * h.t;
        let pa = prims_ld(h.prim);
        let ta = tris_ld(h.prim);
        let k = ta.id_k >> 30u;
        if (k < 3u) {
            let u = (k + 1u) % 3u;
            let v = (k + 2u) % 3u;
            p[k] = ta.n_d - opaque_with(pa.n_u * p[u], sp.zero) - opaque_with(pa.n_v * p[v], sp.zero);
        }
        var ng = tri_normal(pa, ta);
        if (dot3(ng, ray.dir) > 0.0) {
            ng = -ng;
        }
        var n = ng;
        if (sp.smooth_normals != 0u) {
            n = smooth_normal(h, m, ng);
        }
        let r = select(m.reflectivity, 0.0, sp.last != 0u);
        let lw = w * (m.base * (1.0 - r));
        add = lw * AMBIENT;
        if (sp.has_light == 0u) {
            skip(1u);
        } else if (dot3(ng, sp.light - p) <= 0.0) {
            // Whether the light is in front, and where the shadow ray starts, follow the
            // surface itself (`ng`); how much light it brings follows the shading normal.
            skip(0u);
        } else {
            let o = offset_origin(p, ng);
            let to_l = normalize3(sp.light - p);
            let cos = max(dot3(n, to_l), 0.0);
            let sw = lw * (sp.intensity * cos);
            if (sp.forced != 0u || any(sw != vec3<f32>(0.0))) {
                shadow = Emit(Ray(o, 0.0, sp.light - o, 1.0), Path(sw, path.pixel));
            } else {
                skip(2u);
            }
        }
        if (!(sp.forced != 0u || m.reflectivity > 0.0)) {
            skip(3u);
        } else if (sp.last != 0u) {
            skip(4u);
        } else {
            // golden `raygen::reflection_ray_shaded`: about `n`, or about `ng` where that
            // would go into the surface.
            let d = ray.dir;
            var rd = d - n * (2.0 * dot3(d, n));
            if (dot3(rd, ng) <= 0.0) {
                rd = d - ng * (2.0 * dot3(d, ng));
            }
            refl = Emit(Ray(offset_origin(p, ng), 0.0, normalize3(rd), inf()), Path(w * r, path.pixel));
        }
    }
    add_light(path.pixel, add);
    emit_shadow[i] = shadow;
    emit_reflection[i] = refl;
}

// Shadow rays: the light is added where nothing is in the way.
@compute @workgroup_size(256)
fn shade_shadow(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= sp.ray_count) {
        return;
    }
    if (hits[i].prim == NO_HIT) {
        let path = paths[i];
        add_light(path.pixel, path.weight);
    }
}
