// A ray's path through the wavefront and the emitted-ray slot: `Path` and `Emit` of
// src/golden/shade.rs (16 and 48 bytes).

// `Path` is declared from Rust (`golden::shade::Path`, see gpu::layout).

// `Path.pixel` of an `Emit` slot that emits nothing (golden `shade::NO_PIXEL`).
const NO_PIXEL: u32 = 0xffffffffu;

// `Emit` is declared from Rust (`golden::shade::Emit`, see gpu::layout).
