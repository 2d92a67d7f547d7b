// Ray generation (a programmable shader of paper §3.1): pinhole primary rays, one per pixel,
// row by row. Twin: `Pinhole::ray` in src/golden/raygen.rs, the same operations in the same
// order, every product that feeds an add kept from FMA contraction (`opaque_with` and the
// uniform `zero`), so the two agree bit for bit. Prepended on the host: common_ray.wgsl
// (`Ray`, `inf`, `opaque_with`).

struct Camera {
    eye: vec3<f32>,
    width: u32,
    fwd: vec3<f32>,
    height: u32,
    // Right and up, scaled by the half extents of the image plane at distance 1.
    right: vec3<f32>,
    // Always 0 (`opaque_with`).
    zero: u32,
    up: vec3<f32>,
    pad1: u32,
}

@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var<storage, read_write> rays: array<Ray>;

@compute @workgroup_size(64)
fn raygen(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= cam.width * cam.height) {
        return;
    }
    let x = i % cam.width;
    let y = i / cam.width;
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
    rays[i] = Ray(cam.eye, 0.0, dir, inf());
}
