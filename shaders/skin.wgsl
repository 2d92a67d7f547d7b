// Linear-blend skinning, the pass before the GTU's record stage for a skinned mesh: each vertex
// is the weighted sum of its four joints' transforms of its rest position. Twin:
// `golden::skin::skin_vertex`, the same f32 operations in the same order; every product that
// feeds an addition goes through `opaque` (see gtu_geometry.wgsl) so no FMA changes a bit.

// `SkinParams` is declared from Rust (`gpu::gtu::SkinParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> kp: SkinParams;
// Rest positions (the mesh's key frame 0) and the output, x, y, z per vertex.
@group(0) @binding(1) var<storage, read> rest: array<f32>; // paged: vertices
@group(0) @binding(2) var<storage, read_write> positions: array<f32>; // paged: vertices
// Per mesh vertex: four joint indices and four weights.
@group(0) @binding(3) var<storage, read> joints: array<vec4<u32>>; // paged: vertices
@group(0) @binding(4) var<storage, read> weights: array<vec4<f32>>; // paged: vertices
// Joint matrices at this frame's time, column-major.
@group(0) @binding(5) var<storage, read> matrices: array<mat4x4<f32>>;

fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ kp.zero);
}

@compute @workgroup_size(256)
fn skin(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= kp.count) {
        return;
    }
    let v = kp.first + gid.x;
    let p = vec3<f32>(rest_ld(3u * v), rest_ld(3u * v + 1u), rest_ld(3u * v + 2u));
    let j = joints_ld(kp.within + gid.x);
    let w = weights_ld(kp.within + gid.x);
    var out = vec3<f32>(0.0);
    for (var k = 0u; k < 4u; k = k + 1u) {
        let m = matrices[j[k]];
        for (var r = 0u; r < 3u; r = r + 1u) {
            let q = opaque(m[0][r] * p.x) + opaque(m[1][r] * p.y) + opaque(m[2][r] * p.z) + m[3][r];
            out[r] = out[r] + opaque(w[k] * q);
        }
    }
    positions_st(3u * v, out.x);
    positions_st(3u * v + 1u, out.y);
    positions_st(3u * v + 2u, out.z);
}
