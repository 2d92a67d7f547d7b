// Ray generation (a programmable shader of paper §3.1): pinhole primary rays, one per pixel,
// row by row. Twin: `Pinhole::ray` in src/golden/raygen.rs, the same operations in the same
// order (a GPU may fuse the multiply-adds; the test states the bound). Prepended on the host:
// common_ray.wgsl (`Ray`, `inf`).

struct Camera {
    eye: vec3<f32>,
    width: u32,
    fwd: vec3<f32>,
    height: u32,
    // Right and up, scaled by the half extents of the image plane at distance 1.
    right: vec3<f32>,
    pad0: u32,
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
    let d = cam.fwd + cam.right * px + cam.up * py;
    // glam's normalize: d times the reciprocal of its length.
    let dir = d * (1.0 / sqrt(d.x * d.x + d.y * d.y + d.z * d.z));
    rays[i] = Ray(cam.eye, 0.0, dir, inf());
}
