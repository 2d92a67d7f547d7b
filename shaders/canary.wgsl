// The loop-cap canary (DESIGN §7): each invocation runs a loop of `iterations` steps, each step
// advancing a hash, and writes its count and hash. The host compares them with the Rust twin
// (src/gpu/canary.rs); a loop that llvmpipe ended early reports a short count and a wrong hash.

// `CanaryParams` is declared from Rust (`gpu::canary::CanaryParams`, see gpu::layout).

@group(0) @binding(0) var<uniform> params: CanaryParams;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (2u * i + 1u >= arrayLength(&out)) {
        return;
    }
    var h = params.seed ^ i;
    var count = 0u;
    loop {
        if (count >= params.iterations) {
            break;
        }
        h = h * 1664525u + 1013904223u;
        count = count + 1u;
    }
    out[2u * i] = count;
    out[2u * i + 1u] = h;
}
