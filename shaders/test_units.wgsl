// Shader unit tests: each entry point runs one function of the kernels over an array of inputs
// (tests/shader_units.rs compares the outputs with the Rust twins). Prepended on the host:
// common_ray.wgsl, common_trail.wgsl, cache.wgsl.

// The case structs `SlabCase`, `WaldCase` and `WatertightCase` are declared from the test's
// Rust types (tests/shader_units.rs).

@group(0) @binding(0) var<storage, read> slab_in: array<SlabCase>;
@group(0) @binding(1) var<storage, read> wald_in: array<WaldCase>;
@group(0) @binding(2) var<storage, read> words_in: array<u32>;
@group(0) @binding(3) var<storage, read_write> out: array<u32>;
@group(0) @binding(4) var<storage, read_write> cache_tags: array<u32>;

@compute @workgroup_size(64)
fn test_slab(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&slab_in)) {
        return;
    }
    let c = slab_in[i];
    let d = c.ray.dir;
    let nf = ray_box(c.ray.origin, ray_inv(d), ray_par(d), c.ray.tmin, c.ray.tmax, c.lo, c.hi);
    out[3u * i] = bitcast<u32>(nf.x);
    out[3u * i + 1u] = bitcast<u32>(nf.y);
    out[3u * i + 2u] = select(0u, 1u, nf.x <= nf.y);
}

@compute @workgroup_size(64)
fn test_wald(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&wald_in)) {
        return;
    }
    let c = wald_in[i];
    // words_in is a zero-filled buffer here: a zero the compiler cannot see.
    let r = wald(c.ray.origin, c.ray.dir, c.ray.tmin, c.ray.tmax, c.prim.n_u, c.prim.n_v, c.acc, words_in[0]);
    out[4u * i] = bitcast<u32>(r.x);
    out[4u * i + 1u] = bitcast<u32>(r.y);
    out[4u * i + 2u] = bitcast<u32>(r.z);
    out[4u * i + 3u] = bitcast<u32>(r.w);
}

// The watertight cases come in `slab_in`'s binding, read as this other type.
@group(0) @binding(5) var<storage, read> watertight_in: array<WatertightCase>;

@compute @workgroup_size(64)
fn test_watertight(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&watertight_in)) {
        return;
    }
    let c = watertight_in[i];
    let r = watertight(c.ray.origin, c.ray.dir, c.ray.tmin, c.ray.tmax, c.a.xyz, c.b.xyz, c.c.xyz, bitcast<u32>(c.a.w), words_in[0]);
    out[4u * i] = bitcast<u32>(r.x);
    out[4u * i + 1u] = bitcast<u32>(r.y);
    out[4u * i + 2u] = bitcast<u32>(r.z);
    out[4u * i + 3u] = bitcast<u32>(r.w);
}

// words_in: (count, batch, lanes); out[i] = batch_ray(i, batch, lanes, count) for i < count.
@compute @workgroup_size(64)
fn test_ray_order(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= words_in[0]) {
        return;
    }
    out[i] = batch_ray(i, words_in[1], words_in[2], words_in[0]);
}

// words_in: pairs (trail, depth).
@compute @workgroup_size(64)
fn test_trail(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (2u * i + 1u >= arrayLength(&words_in)) {
        return;
    }
    let r = trail_pop(words_in[2u * i], words_in[2u * i + 1u]);
    out[2u * i] = r.x;
    out[2u * i + 1u] = r.y;
}

// words_in: per case 64 words: word 0 the capacity, then 63 operations — 0 is a pop, anything
// else a push of (op, op * 3 with the SATO bit when op is odd, op % 33). Output per case 64
// words: each pop's entry as link | (meta & 0xfff) << 10 | depth << 22 | SATO << 28 (ops are
// at most 1000) or 0xffffffff when empty, each push's discard flag; the last word the final
// length.
var<private> stack: ShortStack;

@compute @workgroup_size(64)
fn test_stack(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (64u * i + 63u >= arrayLength(&words_in)) {
        return;
    }
    stack.len = 0u;
    let cap = words_in[64u * i];
    for (var k = 1u; k < 64u; k = k + 1u) {
        let op = words_in[64u * i + k];
        if (op == 0u) {
            var e = vec3<u32>(0u);
            let ok = stack_pop(&stack, cap, &e);
            out[64u * i + k - 1u] = select(0xffffffffu, e.x | ((e.y & 0xfffu) << 10u) | (e.z << 22u) | ((e.y >> 31u) << 28u), ok);
        } else {
            let info = (op * 3u) | ((op & 1u) << 31u);
            out[64u * i + k - 1u] = select(0u, 1u, stack_push(&stack, cap, vec3<u32>(op, info, op % 33u)));
        }
    }
    out[64u * i + 63u] = stack.len;
}

// words_in: per case 128 words: sets, ways, then 126 block addresses. Each case has its own
// region of 128 words: its tags (sets × ways <= 64), then their ready words from 64. A miss's
// way is given ready round k (the access's index). Output per access: the hit flag, the
// block's ready word after the access << 1, and `cache_peek` of the next address's block << 8
// (0xff for absent).
@compute @workgroup_size(64)
fn test_cache(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (128u * i + 127u >= arrayLength(&words_in)) {
        return;
    }
    let sets = words_in[128u * i];
    let ways = words_in[128u * i + 1u];
    let base = 128u * i;
    for (var k = 2u; k < 128u; k = k + 1u) {
        let b = words_in[128u * i + k];
        let hit = cache_access(base, sets, ways, b, 64u);
        let front = cache_front(base, sets, ways, b) + 64u;
        if (!hit) {
            cache_tags[front] = k;
        }
        let next = words_in[128u * i + min(k + 1u, 127u)];
        let peek = min(cache_peek(base, sets, ways, next, 64u), 0xffu);
        out[128u * i + k - 2u] = select(0u, 1u, hit) | (cache_tags[front] << 1u) | (peek << 8u);
    }
}
