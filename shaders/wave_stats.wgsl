// Per-wave totals of the T&I counters: each workgroup sums the hit records of 256 rays and
// writes its partial sums; the host adds the partials in u64 (no u32 overflow on big waves,
// and the same totals whatever order the workgroups run in). Twin: `golden::wavefront::WaveStats`.
// Prepended on the host: common_ray.wgsl (`HitRecord`).

// hits, trv steps, ist steps, restarts, node fetches, primAABB fetches.
const FIELDS: u32 = 6u;

// `StatsParams` is declared from Rust (`gpu::wavefront::StatsParams`, see gpu::layout).

// Read-only storage, not a uniform: see raygen.wgsl.
@group(0) @binding(0) var<storage, read> wp: StatsParams;
@group(0) @binding(1) var<storage, read> hits: array<HitRecord>;
@group(0) @binding(2) var<storage, read_write> partials: array<u32>;

var<workgroup> sums: array<atomic<u32>, FIELDS>;

@compute @workgroup_size(256)
fn wave_stats(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
              @builtin(workgroup_id) wid: vec3<u32>) {
    if (lid < FIELDS) {
        atomicStore(&sums[lid], 0u);
    }
    workgroupBarrier();
    let i = gid.x;
    if (i < wp.count) {
        let h = hits[i];
        atomicAdd(&sums[0], select(0u, 1u, h.prim != 0xffffffffu));
        atomicAdd(&sums[1], h.trv);
        atomicAdd(&sums[2], h.ist);
        atomicAdd(&sums[3], h.restarts);
        atomicAdd(&sums[4], h.node_fetches);
        atomicAdd(&sums[5], h.prim_fetches);
    }
    workgroupBarrier();
    if (lid < FIELDS) {
        partials[wid.x * FIELDS + lid] = atomicLoad(&sums[lid]);
    }
}
