// A ray's path through the wavefront and the emitted-ray slot: `Path` and `Emit` of
// src/golden/shade.rs (16 and 48 bytes).

struct Path {
    weight: vec3<f32>,
    pixel: u32,
}

// `Path.pixel` of an `Emit` slot that emits nothing (golden `shade::NO_PIXEL`).
const NO_PIXEL: u32 = 0xffffffffu;

struct Emit {
    ray: Ray,
    path: Path,
}
