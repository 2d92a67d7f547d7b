// The GTU's geometry stages (paper §3.3): vertex interpolation between two key frames, then, in
// leaf order, index fetch, vertex fetch and the per-triangle PrimAabb and TriAccel records.
// Twins: `KeySample::lerp` (src/scene/sample.rs) and `records` (src/records/), the same f32
// operations in the same order. The records stage reads plain vertex positions, so morph
// targets and skinning can write them instead of the interpolation.
//
// Bit-exactness: GPU compilers may fuse a multiply feeding an add into one FMA (WGSL allows it;
// llvmpipe does), which changes the rounding. Every such product here goes through `opaque`, an
// xor with a uniform zero that no compiler can see through, so each is rounded on its own as in
// Rust. Products that feed only multiplies or comparisons need no guard.

// `GtuParams` is declared from Rust (`gpu::gtu::GtuParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> gp: GtuParams;
// Key frames k0 and k1 of every vertex, and the interpolated positions (x, y, z per vertex).
@group(0) @binding(1) var<storage, read> key0: array<f32>; // paged: vertices
@group(0) @binding(2) var<storage, read> key1: array<f32>; // paged: vertices
@group(0) @binding(3) var<storage, read_write> positions: array<f32>; // paged: vertices
// Scene-order triangles: three global vertex indices each.
@group(0) @binding(4) var<storage, read> indices: array<u32>; // paged: triangles
// Leaf order: the scene-order triangle of each slot.
@group(0) @binding(5) var<storage, read> perm: array<u32>; // paged: triangles
// Per scene-order triangle: 1 when its mesh moved this frame.
@group(0) @binding(6) var<storage, read> moved: array<u32>; // paged: triangles
@group(0) @binding(7) var<storage, read_write> prims: array<PrimAabb>; // paged: records
@group(0) @binding(8) var<storage, read_write> tris: array<TriAccel>; // paged: records
// TriVerts (src/records/tri_verts.rs): A and the index word, B, C; as u32 so the id word is
// stored bit for bit.
@group(0) @binding(9) var<storage, read_write> verts: array<vec4<u32>>; // paged: verts

const DEGENERATE_K: u32 = 3u;

fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ gp.zero);
}

// `a + w (b - a)` per component.
@compute @workgroup_size(256)
fn interpolate(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= gp.count) {
        return;
    }
    let v = gp.first + gid.x;
    for (var c = 0u; c < 3u; c = c + 1u) {
        let a = key0_ld(3u * v + c);
        let b = key1_ld(3u * v + c);
        positions_st(3u * v + c, a + opaque(gp.w * (b - a)));
    }
}

fn vertex(i: u32) -> vec3<f32> {
    return vec3<f32>(positions_ld(3u * i), positions_ld(3u * i + 1u), positions_ld(3u * i + 2u));
}

fn finite(x: f32) -> bool {
    // Not NaN and not ±inf: the exponent is not all ones.
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

@compute @workgroup_size(256)
fn records(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= gp.count) {
        return;
    }
    let slot = gp.first + gid.x;
    let id = perm_ld(slot);
    if (gp.all == 0u && moved_ld(id) == 0u) {
        return;
    }
    let va = vertex(indices_ld(3u * id));
    let vb = vertex(indices_ld(3u * id + 1u));
    let vc = vertex(indices_ld(3u * id + 2u));
    // PrimAabb::of
    let lo = min_first(min_first(va, vb), vc);
    let hi = max_first(max_first(va, vb), vc);
    // TriAccel::wald: Wald's b = C − A, c = B − A, N = c × b.
    let b = vc - va;
    let c = vb - va;
    let a = va;
    let n = vec3<f32>(
        opaque(c.y * b.z) - opaque(c.z * b.y),
        opaque(c.z * b.x) - opaque(c.x * b.z),
        opaque(c.x * b.y) - opaque(c.y * b.x),
    );
    let k = max_axis(abs(n));
    let u = (k + 1u) % 3u;
    let w = (k + 2u) % 3u;
    let nk = n[k];
    var p = PrimAabb(lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, 0.0, 0.0);
    var t = TriAccel(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, id | (DEGENERATE_K << 30u));
    if (nk != 0.0 && finite(nk)) {
        let inv_nk = 1.0 / nk;
        let n_u = n[u] * inv_nk;
        let n_v = n[w] * inv_nk;
        let n_d = a[k] + opaque(n_u * a[u]) + opaque(n_v * a[w]);
        let r = TriAccel(
            n_d,
            b[w] * inv_nk,
            -b[u] * inv_nk,
            (opaque(b[u] * a[w]) - opaque(b[w] * a[u])) * inv_nk,
            -c[w] * inv_nk,
            c[u] * inv_nk,
            (opaque(c[w] * a[u]) - opaque(c[u] * a[w])) * inv_nk,
            id | (k << 30u),
        );
        let ok = finite(n_u) && finite(n_v) && finite(r.n_d) && finite(r.b_nu) && finite(r.b_nv) && finite(r.b_d)
            && finite(r.c_nu) && finite(r.c_nv) && finite(r.c_d);
        if (ok) {
            p.n_u = n_u;
            p.n_v = n_v;
            t = r;
        }
    }
    prims_st(slot, p);
    tris_st(slot, t);
    if (gp.verts != 0u) {
        verts_st(3u * slot, vec4<u32>(bitcast<vec3<u32>>(va), t.id_k));
        verts_st(3u * slot + 1u, vec4<u32>(bitcast<vec3<u32>>(vb), 0u));
        verts_st(3u * slot + 2u, vec4<u32>(bitcast<vec3<u32>>(vc), 0u));
    }
}
