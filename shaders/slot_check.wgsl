// The device side of the tree slots' ownership check (src/gpu/slots.rs; twin: `slots::check`).
// Dispatched at the start and at the end of a frame's T&I stage: the slot's generation word must
// hold the stamp its GTU stage wrote, so no other frame's stage wrote the slot in between.

// `CheckParams` is declared from Rust (`gpu::slots::CheckParams`, see gpu::layout).

// Read-only storage, not a uniform: see raygen.wgsl.
@group(0) @binding(0) var<storage, read> params: CheckParams;
@group(0) @binding(1) var<storage, read> generation: array<u32>;
// checks, mismatches, the last mismatching word's seq low, seq high and stage.
@group(0) @binding(2) var<storage, read_write> result: array<u32>;

@compute @workgroup_size(1)
fn check_slot() {
    result[0] = result[0] + 1u;
    let found = vec3<u32>(generation[0], generation[1], generation[2]);
    if (any(found != params.expected.xyz)) {
        result[1] = result[1] + 1u;
        result[2] = found.x;
        result[3] = found.y;
        result[4] = found.z;
    }
}
