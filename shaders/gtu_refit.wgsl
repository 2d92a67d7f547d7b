// The GTU's BV refit unit (paper §3.3): bottom-up, one dispatch per tree level from the deepest
// up, so a level reads only boxes the previous dispatch finished (no ordering between
// workgroups is needed). Each invocation refits one node of the level's list: a leaf from its
// primAABBs (consecutive in leaf order), an inner node from its two children, with the SATO bit
// recomputed. Twin: `bvh::refit` (src/bvh/refit.rs). Prepended on the host: common_ray.wgsl
// (`Node`, `PrimAabb`).

const SATO_BIT: u32 = 0x80000000u;

// `RefitParams` is declared from Rust (`gpu::gtu::RefitParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> rp: RefitParams;
@group(0) @binding(1) var<storage, read_write> nodes: array<Node>; // paged: nodes
@group(0) @binding(2) var<storage, read> prims: array<PrimAabb>; // paged: records
// Node indices, level by level (only the levels' nodes that need a refit).
@group(0) @binding(3) var<storage, read> level_nodes: array<u32>; // paged: nodes

fn opaque(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) ^ rp.zero);
}

// `bvh::half_area`: d0 d1 + d1 d2 + d2 d0.
fn half_area(n: Node) -> f32 {
    let d0 = n.hi_x - n.lo_x;
    let d1 = n.hi_y - n.lo_y;
    let d2 = n.hi_z - n.lo_z;
    return opaque(d0 * d1) + opaque(d1 * d2) + opaque(d2 * d0);
}

@compute @workgroup_size(64)
fn refit(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= rp.count) {
        return;
    }
    let i = level_nodes_ld(rp.first + gid.x);
    var n = nodes_ld(i);
    let count = n.info & ~SATO_BIT;
    var lo = vec3<f32>(inf());
    var hi = vec3<f32>(-inf());
    if (count > 0u) {
        for (var j = 0u; j < count; j = j + 1u) {
            let p = prims_ld(n.link + j);
            lo = min_first(lo, prim_lo(p));
            hi = max_first(hi, prim_hi(p));
        }
    } else {
        let l = nodes_ld(n.link);
        let r = nodes_ld(n.link + 1u);
        // `bvh::sato_bit`: the right child first when its area is larger.
        n.info = select(0u, SATO_BIT, half_area(r) > half_area(l));
        lo = min_first(min_first(lo, node_lo(l)), node_lo(r));
        hi = max_first(max_first(hi, node_hi(l)), node_hi(r));
    }
    n.lo_x = lo.x;
    n.lo_y = lo.y;
    n.lo_z = lo.z;
    n.hi_x = hi.x;
    n.hi_y = hi.y;
    n.hi_z = hi.z;
    nodes_st(i, n);
}
