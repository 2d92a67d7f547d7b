//! The golden model: Rust twins of the hardware units, the specification the GPU kernels are
//! tested against (DESIGN §1). Each computes with the same f32 operations in the same order as
//! its kernel.

pub mod anatomy;
pub mod cache;
pub mod dispatch;
pub mod gtu;
pub mod ist;
pub mod oracle;
pub mod plain;
pub mod ray;
pub mod raygen;
pub mod reference;
pub mod shade;
/// The skinning pass's twin lives with the scene data it evaluates (`scene::skin`).
pub use crate::scene::skin;
pub mod tni;
pub mod trail;
pub mod unit;
pub mod wavefront;

pub use ray::{Hit, Ray, RayKind};
pub use tni::{Fetch, FetchUnit, Ist, RayStats, TniConfig, Tree};
