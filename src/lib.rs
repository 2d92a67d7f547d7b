//! hart: an emulator of HART, the hybrid ray-tracing architecture for animated scenes.
//!
//! The hardware units of the paper become wgpu compute kernels (`shaders/`), each with a Rust
//! twin (`golden`) that computes the same thing with the same f32 operations; the CPU side of
//! the hybrid system (the shallow-BVH builder, `bvh`) stays on the CPU. See `DESIGN.md`.

// `!(a < b)` is the idiom that also rejects NaN; validation relies on it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accuracy;
pub mod bvh;
pub mod frame;
pub mod golden;
pub mod gpu;
pub mod model;
pub mod names;
pub mod records;
pub mod render;
pub mod scene;
