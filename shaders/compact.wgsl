// Queue compaction: packs the emitted rays of a wave (sparse `Emit` slots, one per shaded ray)
// into the next wave's ray and path queues, in slot order, with a three-pass exclusive scan.
// Order matters: the emulate kernel deals rays to T&I units by index, so a deterministic
// queue order keeps its counters deterministic (an atomic append would not). Twin:
// `golden::shade::compact`. Prepended on the host: common_ray.wgsl and common_path.wgsl.

const BLOCK: u32 = 256u;

struct CompactParams {
    count: u32,
    blocks: u32,
    pad0: u32,
    pad1: u32,
}

@group(0) @binding(0) var<uniform> cp: CompactParams;
@group(0) @binding(1) var<storage, read> emits: array<Emit>;
// Exclusive offset of each slot within its block.
@group(0) @binding(2) var<storage, read_write> offsets: array<u32>;
// Per block: its number of rays (pass 1), then its first output index (pass 2).
@group(0) @binding(3) var<storage, read_write> block_sums: array<u32>;
@group(0) @binding(4) var<storage, read_write> out_rays: array<Ray>;
@group(0) @binding(5) var<storage, read_write> out_paths: array<Path>;
// [0]: the number of rays in the new queue.
@group(0) @binding(6) var<storage, read_write> total: array<u32>;

var<workgroup> scan: array<u32, BLOCK>;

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
fn scan_blocks(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
               @builtin(workgroup_id) wid: vec3<u32>) {
    let i = gid.x;
    var flag = 0u;
    if (i < cp.count) {
        flag = select(0u, 1u, emits[i].path.pixel != 0xffffffffu);
    }
    scan[lid] = flag;
    scan_workgroup(lid);
    if (i < cp.count) {
        offsets[i] = scan[lid] - flag;
    }
    if (lid == BLOCK - 1u) {
        block_sums[wid.x] = scan[lid];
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

@compute @workgroup_size(256)
fn scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let i = gid.x;
    if (i >= cp.count) {
        return;
    }
    let e = emits[i];
    if (e.path.pixel != 0xffffffffu) {
        let j = block_sums[wid.x] + offsets[i];
        out_rays[j] = e.ray;
        out_paths[j] = e.path;
    }
}
