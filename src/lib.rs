//! hart: an emulator of HART, the hybrid ray-tracing architecture for animated scenes.
//!
//! The hardware units of the paper become wgpu compute kernels (`shaders/`), each with a Rust
//! twin in [`golden`] that computes the same thing with the same f32 operations; the CPU side
//! of the hybrid system (the shallow-BVH builder, [`bvh`]) stays on the CPU.
//!
//! - [`scene`]: scenes from PLY key frames, OBJ, glTF (morph targets, skinning) and TOML.
//! - [`bvh`]: the binned-SAH builder and its presets; [`records`]: the GTU's leaf records.
//! - [`golden`]: the twins: GTU ([`golden::gtu`]), the T&I unit's traversal FSM
//!   ([`golden::tni`]), its emulated caches ([`golden::unit`]), shading, an f64 oracle.
//! - [`gpu`]: the wgpu kernels: [`gpu::gtu`], [`gpu::tni`] (`fast` and `emulate`),
//!   [`gpu::wavefront`] (a whole frame), [`gpu::plain`] (the benchmark's yardstick).
//! - [`frame`]: the rebuild scheduler and its builder thread; [`render`]: frames on either
//!   backend and their statistics; [`model`]: the hardware timing model.
//!
//! Tracing a batch of rays through HART's tree on the golden model:
//!
//! ```
//! use hart::bvh::{self, BuildParams};
//! use hart::golden::{gtu, wavefront, Ray, RayKind, TniConfig, Tree};
//!
//! // One triangle in the plane z = 0, and a ray from z = 1 straight down onto it.
//! let tris = vec![[glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y]];
//! let mut tree = bvh::build(&tris, &BuildParams::default());
//! let (prims, accs) = gtu::update(&mut tree, &tris);
//! let view = Tree { nodes: &tree.nodes, prims: &prims, tris: &accs, verts: &[] };
//! let ray = Ray { origin: [0.25, 0.25, 1.0], tmin: 0.0, dir: [0.0, 0.0, -1.0], tmax: f32::INFINITY };
//! let (hit, steps) = wavefront::trace_wave(&[ray], RayKind::Closest, &view, &TniConfig::default())[0];
//! assert_eq!(hit.map(|h| h.t), Some(1.0));
//! assert!(steps.ist_steps >= 1);
//! ```
//!
//! `examples/trace.rs` does the same for a glTF scene on the GPU or the CPU.

// `!(a < b)` is the idiom that also rejects NaN; validation relies on it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accuracy;
pub mod bvh;
pub mod cycle;
pub mod frame;
pub mod fuzzing;
pub mod golden;
pub mod gpu;
pub mod measure;
pub mod model;
pub mod names;
pub mod records;
pub mod render;
pub mod scene;
