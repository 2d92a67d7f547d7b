// A ray's path through the wavefront and the emitted-ray slot: `Path` and `Emit` of
// src/golden/shade.rs (16 and 48 bytes).

struct Path {
    weight: vec3<f32>,
    pixel: u32,
}

struct Emit {
    ray: Ray,
    path: Path,
}
