// Queue compaction: packs the emitted rays of a wave (sparse `Emit` slots, one per shaded ray)
// into the next wave's ray and path queues, in slot order, with a three-pass exclusive scan.
// Order matters: the emulate kernel deals rays to T&I units by index, so a deterministic
// queue order keeps its counters deterministic (an atomic append would not). Twin:
// `golden::shade::compact`. Prepended on the host: common_ray.wgsl and common_path.wgsl.
//
// Each invocation of `scan_blocks` counts a run of RUN slots in turn and invocation 0 scans the
// workgroup's counts: two barriers a block of BLOCK * RUN slots, where a tree scan of one slot an
// invocation takes eight workgroup-memory loads a slot (llvmpipe loads lane by lane) and sixteen
// barriers a block of BLOCK. The slots are read and written as vec4 words: llvmpipe loads and
// stores a struct member by member, each in its own per-lane loop.

const BLOCK: u32 = 256u;
// Slots per invocation in `scan_blocks`: a block is BLOCK * RUN slots (`compact_blocks` on the
// host). A pipeline constant so that the tests can make blocks small.
override RUN: u32 = 16u;

// `CompactParams` is declared from Rust (`gpu::wavefront::CompactParams`, see gpu::layout).

// Read-only storage, not a uniform: see raygen.wgsl.
@group(0) @binding(0) var<storage, read> cp: CompactParams;
// `Emit` slots, three words each: the ray's (origin, tmin), (dir, tmax), the path's (weight, pixel).
@group(0) @binding(1) var<storage, read> emits: array<vec4<u32>>;
// Exclusive offset of each slot within its block.
@group(0) @binding(2) var<storage, read_write> offsets: array<u32>;
// Per block: its number of rays (pass 1), then its first output index (pass 2).
@group(0) @binding(3) var<storage, read_write> block_sums: array<u32>;
// Rays, two words each, and paths, one word each.
@group(0) @binding(4) var<storage, read_write> out_rays: array<vec4<u32>>;
@group(0) @binding(5) var<storage, read_write> out_paths: array<vec4<u32>>;
// [0]: the number of rays in the new queue.
@group(0) @binding(6) var<storage, read_write> total: array<u32>;

var<workgroup> scan: array<u32, BLOCK>;

// Whether slot `i` (below the count) holds a ray.
fn emitted(i: u32) -> bool {
    return emits[3u * i + 2u].w != NO_PIXEL;
}

// Inclusive Hillis-Steele scan of `scan`; every invocation of the workgroup calls it.
fn scan_workgroup(lid: u32) {
    for (var s = 1u; s < BLOCK; s = s * 2u) {
        workgroupBarrier();
        let add = select(0u, scan[lid - s], lid >= s);
        workgroupBarrier();
        scan[lid] = scan[lid] + add;
    }
    workgroupBarrier();
}

@compute @workgroup_size(256)
fn scan_blocks(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3<u32>) {
    let first = (wid.x * BLOCK + lid) * RUN;
    let end = min(first + RUN, cp.count);
    var n = 0u;
    for (var i = first; i < end; i = i + 1u) {
        n = n + select(0u, 1u, emitted(i));
    }
    scan[lid] = n;
    workgroupBarrier();
    // Exclusive offsets of the runs in the block: one invocation walks the BLOCK counts.
    if (lid == 0u) {
        var acc = 0u;
        for (var k = 0u; k < BLOCK; k = k + 1u) {
            let c = scan[k];
            scan[k] = acc;
            acc = acc + c;
        }
        block_sums[wid.x] = acc;
    }
    workgroupBarrier();
    var o = scan[lid];
    for (var i = first; i < end; i = i + 1u) {
        offsets[i] = o;
        o = o + select(0u, 1u, emitted(i));
    }
}

// One workgroup: the block sums become exclusive block offsets, 256 at a time with a carry.
@compute @workgroup_size(256)
fn scan_tops(@builtin(local_invocation_index) lid: u32) {
    var carry = 0u;
    let chunks = (cp.blocks + BLOCK - 1u) / BLOCK;
    for (var c = 0u; c < chunks; c = c + 1u) {
        let b = c * BLOCK + lid;
        var v = 0u;
        if (b < cp.blocks) {
            v = block_sums[b];
        }
        scan[lid] = v;
        scan_workgroup(lid);
        if (b < cp.blocks) {
            block_sums[b] = carry + scan[lid] - v;
        }
        carry = carry + scan[BLOCK - 1u];
        // Everyone has read the last element before the next chunk overwrites it.
        workgroupBarrier();
    }
    if (lid == 0u) {
        total[0] = carry;
    }
}

// One slot an invocation (dispatched over count / BLOCK workgroups, not `cp.blocks`).
@compute @workgroup_size(256)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= cp.count) {
        return;
    }
    let p = emits[3u * i + 2u];
    if (p.w != NO_PIXEL) {
        let j = block_sums[i / (BLOCK * RUN)] + offsets[i];
        out_rays[2u * j] = emits[3u * i];
        out_rays[2u * j + 1u] = emits[3u * i + 1u];
        out_paths[j] = p;
    }
}
