//! The wgpu side of the emulator: adapter choice, device creation and the kernel harness that
//! every GPU unit (and every shader test) runs through.

pub mod canary;
mod context;
// The window's display waits for the device: native only.
#[cfg(not(target_arch = "wasm32"))]
pub mod display;
pub mod gtu;
mod harness;
pub mod layout;
pub mod pages;
pub mod plain;
pub mod raygen;
pub mod record_texture;
pub mod shaders;
pub mod slots;
pub mod tni;
pub mod wavefront;

#[cfg(not(target_arch = "wasm32"))]
pub use context::{choose as choose_adapter, enumerate as enumerate_adapters};
pub use context::{AdapterSummary, GpuContext, GpuError, StageScope};
pub use harness::{buffer_init, check_binding, compile, storage_buffer, validate_wgsl, Binding, Dispatches, Kernel};
