// A textbook traversal, the yardstick of `hart bench --trace` (not a path for users). Twin:
// src/golden/plain.rs, step for step. Prepended on the host: common_ray.wgsl, common_records.wgsl.
//
// One ray per invocation, a full stack of node indices in private memory, both children tested
// at each inner node, the nearer (closest hit) or the SATO child (shadow rays) taken and the
// other pushed; a leaf's triangles go straight to Wald's test. It reads the T&I unit's records
// (nodes, primAABBs for Wald's n_u and n_v, triAccels) on a tree built for it (1:1).
//
// Loops: one ray's walk is bounded by its tree, not by the dispatch; every loop body counts in
// `iters`, and a ray that would pass BUDGET stops and is reported (control[2]) instead of being
// cut silently by llvmpipe's cap of 65,535 iterations.

override SHADOW: bool = false;
override BUDGET: u32 = 60000u;
// Stack entries: the tree is at most 32 levels deep (TRAIL_WIDTH) and a visit pushes one node.
const PLAIN_STACK: u32 = 32u;

// `PlainParams` is declared from Rust (`gpu::plain::PlainParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> params: PlainParams;
// Nodes, primAABBs and triAccels as pairs of vec4, read by common_records.wgsl.
@group(0) @binding(1) var<storage, read> nodes: array<vec4<f32>>; // paged: nodes
@group(0) @binding(2) var<storage, read> prims: array<vec4<f32>>; // paged: records
@group(0) @binding(3) var<storage, read> tris: array<vec4<f32>>; // paged: verts
@group(0) @binding(4) var<storage, read> rays: array<Ray>;
@group(0) @binding(5) var<storage, read_write> hits: array<HitRecord>;
// [0] the largest loop count of an invocation, [1] rays finished, [2] rays stopped at BUDGET.
@group(0) @binding(6) var<storage, read_write> control: array<atomic<u32>>;

@compute @workgroup_size(64)
fn trace_plain(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    // Rows of at most 65,535 workgroups: a wave of more than 4M rays takes several.
    let index = gid.x + gid.y * groups.x * 64u;
    if (index >= params.ray_count) {
        return;
    }
    let ray = rays[index];
    let inv = ray_inv(ray.dir);
    let par = ray_par(ray.dir);
    var tmax = ray.tmax;
    var h: HitRecord;
    h.t = -1.0;
    h.prim = 0xffffffffu;
    h.id = 0xffffffffu;
    var stack: array<u32, PLAIN_STACK>;
    var sp = 0u;
    var node = 0u;
    var iters = 0u;
    var done = false;
    loop {
        if (done || iters >= BUDGET) {
            break;
        }
        iters = iters + 1u;
        let n = load_node(node);
        let count = n.info & 0x7fffffffu;
        if (count != 0u) {
            var i = n.link;
            loop {
                if (i >= n.link + count || iters >= BUDGET) {
                    break;
                }
                iters = iters + 1u;
                h.ist = h.ist + 1u;
                h.tri_fetches = h.tri_fetches + 1u;
                let a = load_tri(i);
                let q = prims_ld(2u * i + 1u);
                let w = wald(ray.origin, ray.dir, ray.tmin, tmax, q.z, q.w, a, params.zero);
                if (w.w == 1.0) {
                    h.t = w.x;
                    h.prim = i;
                    h.id = a.id_k & 0x3fffffffu;
                    h.beta = w.y;
                    h.gamma = w.z;
                    tmax = w.x;
                    if (SHADOW) {
                        done = true;
                        break;
                    }
                }
                i = i + 1u;
            }
            if (done || i < n.link + count) {
                continue;
            }
        } else {
            h.trv = h.trv + 2u;
            h.node_fetches = h.node_fetches + 1u;
            let l = load_node(n.link);
            let r = load_node(n.link + 1u);
            let hl = ray_box(ray.origin, inv, par, ray.tmin, tmax, node_lo(l), node_hi(l));
            let hr = ray_box(ray.origin, inv, par, ray.tmin, tmax, node_lo(r), node_hi(r));
            let bl = hl.x <= hl.y;
            let br = hr.x <= hr.y;
            if (bl && br) {
                var right_first = hr.x < hl.x;
                if (SHADOW) {
                    right_first = (n.info & 0x80000000u) != 0u;
                }
                stack[sp] = select(n.link + 1u, n.link, right_first);
                sp = sp + 1u;
                node = select(n.link, n.link + 1u, right_first);
                continue;
            }
            if (bl || br) {
                node = select(n.link + 1u, n.link, bl);
                continue;
            }
        }
        if (sp == 0u) {
            done = true;
        } else {
            sp = sp - 1u;
            node = stack[sp];
        }
    }
    hits[index] = h;
    atomicMax(&control[0], iters);
    if (done) {
        atomicAdd(&control[1], 1u);
    } else {
        atomicAdd(&control[2], 1u);
    }
}
