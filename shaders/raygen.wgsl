// Ray generation (a programmable shader of paper §3.1): pinhole primary rays, one per pixel,
// in the hardware file's ray order, a tile of that order at a time, each with its path and its
// pixel. Twin: `Pinhole::ray` and `RayOrder::pixel` in src/golden/raygen.rs, the same
// operations in the same order, every product that feeds an add kept from FMA contraction
// (`opaque_with` and the parameter `zero`), so the two agree bit for bit. Prepended on the host:
// common_ray.wgsl (`Ray`, `inf`, `opaque_with`) and common_path.wgsl (`Path`).

// `Camera` is declared from Rust (`gpu::raygen::CameraParams`, see gpu::layout).

// Read-only storage, not a uniform, as every per-dispatch parameter block of the wavefront's
// kernels (raygen, shade, compact, wave_stats, slot_check): Mesa 22.3's lavapipe compiles a shader again at
// each dispatch that binds new uniforms its branches depend on, and keeps every copy until the
// device is destroyed (0.14 MiB a dispatch for this one; docs/testing.md, "Long runs").
@group(0) @binding(0) var<storage, read> cam: Camera;
@group(0) @binding(1) var<storage, read_write> rays: array<Ray>;
@group(0) @binding(2) var<storage, read_write> paths: array<Path>;
// Each ray's pixel (y * width + x), where the host puts the tile's image slot.
@group(0) @binding(3) var<storage, read_write> pixels: array<u32>;

// golden `raygen::even_bits`.
fn even_bits(k: u32) -> u32 {
    var v = k & 0x55555555u;
    v = (v | (v >> 1u)) & 0x33333333u;
    v = (v | (v >> 2u)) & 0x0f0f0f0fu;
    v = (v | (v >> 4u)) & 0x00ff00ffu;
    return (v | (v >> 8u)) & 0x0000ffffu;
}

// golden `RayOrder::pixel`: the pixel of the i-th ray.
fn issue_pixel(i: u32) -> vec2<u32> {
    let w = cam.width;
    let kind = cam.order & 0xffu;
    if (kind == 0u) {
        return vec2<u32>(i % w, i / w);
    }
    let n = cam.order >> 8u;
    let ty = i / (w * n);
    let rem = i - ty * w * n;
    let th = min(n, cam.height - ty * n);
    let tx = rem / (n * th);
    let k = rem - tx * n * th;
    let tw = min(n, w - tx * n);
    var p = vec2<u32>(k % tw, k / tw);
    if (kind == 2u && tw == n && th == n) {
        p = vec2<u32>(even_bits(k), even_bits(k >> 1u));
    }
    return vec2<u32>(tx * n + p.x, ty * n + p.y);
}

@compute @workgroup_size(64)
fn raygen(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = gid.x;
    if (j >= cam.count) {
        return;
    }
    let xy = issue_pixel(cam.first + j);
    let x = xy.x;
    let y = xy.y;
    let px = (f32(x) + 0.5) / f32(cam.width) * 2.0 - 1.0;
    let py = 1.0 - (f32(y) + 0.5) / f32(cam.height) * 2.0;
    let z = cam.zero;
    let rx = cam.right * px;
    let uy = cam.up * py;
    let d = vec3<f32>(
        cam.fwd.x + opaque_with(rx.x, z) + opaque_with(uy.x, z),
        cam.fwd.y + opaque_with(rx.y, z) + opaque_with(uy.y, z),
        cam.fwd.z + opaque_with(rx.z, z) + opaque_with(uy.z, z),
    );
    // glam's normalize: d times the reciprocal of its length.
    let len2 = opaque_with(d.x * d.x, z) + opaque_with(d.y * d.y, z) + opaque_with(d.z * d.z, z);
    let dir = d * (1.0 / sqrt(len2));
    rays[j] = Ray(cam.eye, 0.0, dir, inf());
    // A path's pixel is its slot in the tile's image: the pixel itself in a frame of one tile,
    // else its primary ray's place in the tile (render::tiles).
    let pixel = y * cam.width + x;
    let whole = cam.count == cam.width * cam.height;
    paths[j] = Path(vec3<f32>(1.0), select(j, pixel, whole));
    pixels[j] = pixel;
}
