//! The wgpu side of the emulator: adapter choice, device creation and the kernel harness that
//! every GPU unit (and every shader test) runs through.

pub mod canary;
mod context;
mod harness;

pub use context::{choose as choose_adapter, enumerate as enumerate_adapters, AdapterSummary, GpuContext, GpuError};
pub use harness::{Binding, Kernel};

/// WGSL sources, compiled into the binary so it runs from any folder.
pub mod shaders {
    pub const CANARY: &str = include_str!("../../shaders/canary.wgsl");
    pub const SMOKE: &str = include_str!("../../shaders/smoke.wgsl");
}
