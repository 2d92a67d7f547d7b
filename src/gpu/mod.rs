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
pub mod slots;
pub mod tni;
pub mod wavefront;

#[cfg(not(target_arch = "wasm32"))]
pub use context::{choose as choose_adapter, enumerate as enumerate_adapters};
pub use context::{AdapterSummary, GpuContext, GpuError, StageScope};
pub use harness::{buffer_init, check_binding, compile, storage_buffer, validate_wgsl, Binding, Kernel};

/// WGSL sources, compiled into the binary so it runs from any folder.
pub mod shaders {
    pub const CANARY: &str = include_str!("../../shaders/canary.wgsl");
    pub const SMOKE: &str = include_str!("../../shaders/smoke.wgsl");
    pub const COMMON_RAY: &str = include_str!("../../shaders/common_ray.wgsl");
    pub const COMMON_TRAIL: &str = include_str!("../../shaders/common_trail.wgsl");
    pub const COMMON_RECORDS: &str = include_str!("../../shaders/common_records.wgsl");
    pub const CACHE: &str = include_str!("../../shaders/cache.wgsl");
    pub const TEST_UNITS: &str = include_str!("../../shaders/test_units.wgsl");
    pub const TNI: &str = include_str!("../../shaders/tni.wgsl");
    pub const PLAIN: &str = include_str!("../../shaders/plain.wgsl");
    pub const TNI_CACHES: &str = include_str!("../../shaders/tni_caches.wgsl");
    pub const TNI_REPLAY: &str = include_str!("../../shaders/tni_replay.wgsl");
    pub const TNI_CONTROL: &str = include_str!("../../shaders/tni_control.wgsl");
    pub const RAYGEN: &str = include_str!("../../shaders/raygen.wgsl");
    pub const COMMON_PATH: &str = include_str!("../../shaders/common_path.wgsl");
    pub const SHADE: &str = include_str!("../../shaders/shade.wgsl");
    pub const COMPACT: &str = include_str!("../../shaders/compact.wgsl");
    pub const GTU_GEOMETRY: &str = include_str!("../../shaders/gtu_geometry.wgsl");
    pub const GTU_REFIT: &str = include_str!("../../shaders/gtu_refit.wgsl");
    pub const BLIT: &str = include_str!("../../shaders/blit.wgsl");
    pub const SKIN: &str = include_str!("../../shaders/skin.wgsl");
    pub const WAVE_STATS: &str = include_str!("../../shaders/wave_stats.wgsl");
    pub const SLOT_CHECK: &str = include_str!("../../shaders/slot_check.wgsl");

    /// WGSL has no includes: a kernel's source is its shared parts followed by its own file.
    /// Its `// paged` arrays stay marked: `Kernel::paged` (or `super::pages::expand`) expands
    /// them for the pages a scene needs, and [`one_page`] for one.
    pub fn compose(parts: &[&str]) -> String {
        parts.join("\n")
    }

    /// A composed source with every paged array in one binding: what WGSL tools (naga, the
    /// layout tests) read.
    pub fn one_page(src: &str) -> String {
        super::pages::expand(src, &super::pages::Paging::ONE).0
    }

    /// The T&I kernels (the emulated unit replays its caches itself with the waits on).
    pub fn tni() -> String {
        compose(&[COMMON_RAY, COMMON_RECORDS, COMMON_TRAIL, TNI_CONTROL, CACHE, TNI_CACHES, TNI])
    }

    /// The benchmark's textbook traversal.
    pub fn plain() -> String {
        compose(&[COMMON_RAY, COMMON_RECORDS, PLAIN])
    }

    /// The emulated unit's caches replayed from its round log.
    pub fn tni_caches() -> String {
        compose(&[CACHE, TNI_CONTROL, TNI_CACHES, TNI_REPLAY])
    }

    /// The ray-generation kernel.
    pub fn raygen() -> String {
        compose(&[COMMON_RAY, COMMON_PATH, RAYGEN])
    }

    /// The Whitted shading kernels.
    pub fn shade() -> String {
        compose(&[COMMON_RAY, COMMON_PATH, SHADE])
    }

    /// Queue compaction.
    pub fn compact() -> String {
        compose(&[COMMON_RAY, COMMON_PATH, COMPACT])
    }

    /// The GTU's interpolation and record stages.
    pub fn gtu_geometry() -> String {
        compose(&[COMMON_RAY, GTU_GEOMETRY])
    }

    /// The GTU's refit.
    pub fn gtu_refit() -> String {
        compose(&[COMMON_RAY, GTU_REFIT])
    }

    /// Linear-blend skinning before the GTU.
    pub fn skin() -> String {
        SKIN.to_string()
    }

    /// Per-wave counter totals.
    pub fn wave_stats() -> String {
        compose(&[COMMON_RAY, WAVE_STATS])
    }

    /// The shader unit tests with everything they exercise.
    pub fn test_units() -> String {
        compose(&[COMMON_RAY, COMMON_TRAIL, CACHE, TEST_UNITS])
    }
}
