// The harness smoke test: squares floats (one correctly rounded multiply, so the result is
// bit-exact against Rust) and mixes integers, reading one buffer and writing another.

@group(0) @binding(0) var<storage, read> x: array<f32>;
@group(0) @binding(1) var<storage, read_write> y: array<f32>;
@group(0) @binding(2) var<storage, read_write> k: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&x)) {
        return;
    }
    y[i] = x[i] * x[i];
    k[i] = (i * 2654435761u) ^ (i >> 3u);
}
