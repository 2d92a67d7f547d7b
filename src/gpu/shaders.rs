//! The kernels' WGSL sources, compiled into the binary so it runs from any folder, and their
//! composition. WGSL has no includes: a kernel's source is the declarations generated from the
//! Rust types it shares with the host ([`crate::gpu::layout`]), then its shared parts, then its
//! own file. Its `// paged` arrays stay marked: `Kernel::paged` (or `super::pages::expand`)
//! expands them for the pages a scene needs, and [`one_page`] for one.

use super::layout::{declarations, StructLayout, WgslStruct};
use super::tni::{control, counter};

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

/// Every WGSL file, by name: what tests read to check that no file declares again what Rust
/// generates.
pub const FILES: [(&str, &str); 21] = [
    ("canary", CANARY),
    ("smoke", SMOKE),
    ("common_ray", COMMON_RAY),
    ("common_trail", COMMON_TRAIL),
    ("common_records", COMMON_RECORDS),
    ("cache", CACHE),
    ("test_units", TEST_UNITS),
    ("tni", TNI),
    ("plain", PLAIN),
    ("tni_caches", TNI_CACHES),
    ("tni_replay", TNI_REPLAY),
    ("raygen", RAYGEN),
    ("common_path", COMMON_PATH),
    ("shade", SHADE),
    ("compact", COMPACT),
    ("gtu_geometry", GTU_GEOMETRY),
    ("gtu_refit", GTU_REFIT),
    ("blit", BLIT),
    ("skin", SKIN),
    ("wave_stats", WAVE_STATS),
    ("slot_check", SLOT_CHECK),
];

fn of<T: WgslStruct>() -> StructLayout {
    T::LAYOUT
}

/// The structs common_ray.wgsl works on: the ray, the hit record and the tree's records.
pub fn ray_structs() -> Vec<StructLayout> {
    use crate::records::{PrimAabb, TriAccel};
    vec![
        of::<crate::golden::Ray>(),
        of::<super::tni::HitRecord>(),
        of::<crate::bvh::Node>(),
        of::<PrimAabb>(),
        of::<TriAccel>(),
    ]
}

/// The structs common_path.wgsl works on: a ray's path and an emitted ray.
pub fn path_structs() -> Vec<StructLayout> {
    use crate::golden::shade::{Emit, Path};
    vec![of::<Path>(), of::<Emit>()]
}

/// Every struct the host shares with a kernel, for the layout test; its dependencies first.
pub fn shared_structs() -> Vec<StructLayout> {
    let mut all = ray_structs();
    all.extend(path_structs());
    all.extend([
        of::<super::tni::Params>(),
        of::<super::tni::CacheParams>(),
        of::<super::plain::PlainParams>(),
        of::<super::wavefront::ShadeParams>(),
        of::<crate::golden::shade::TriShade>(),
        of::<super::raygen::CameraParams>(),
        of::<super::gtu::GtuParams>(),
        of::<super::gtu::RefitParams>(),
        of::<super::gtu::SkinParams>(),
        of::<super::wavefront::CompactParams>(),
        of::<super::wavefront::StatsParams>(),
        of::<super::slots::CheckParams>(),
        of::<super::canary::CanaryParams>(),
    ]);
    #[cfg(not(target_arch = "wasm32"))]
    all.push(of::<super::display::BlitParams>());
    all
}

/// The generated declarations, then the sources, in order.
fn compose(structs: &[StructLayout], generated: &[String], parts: &[&str]) -> String {
    let mut s = declarations(structs);
    for g in generated {
        s.push('\n');
        s.push_str(g);
    }
    for p in parts {
        s.push('\n');
        s.push_str(p);
    }
    s
}

/// The common_ray.wgsl structs and `extra`.
fn with_rays(extra: &[StructLayout]) -> Vec<StructLayout> {
    let mut v = ray_structs();
    v.extend_from_slice(extra);
    v
}

/// The common_ray.wgsl and common_path.wgsl structs and `extra`.
fn with_paths(extra: &[StructLayout]) -> Vec<StructLayout> {
    let mut v = with_rays(&path_structs());
    v.extend_from_slice(extra);
    v
}

/// The control words' constants and helpers, and the cache counters' constants.
fn tni_words() -> Vec<String> {
    vec![control::wgsl(), control::wgsl_helpers(), counter::wgsl()]
}

/// A composed source with every paged array in one binding: what WGSL tools (naga, the layout
/// tests) read.
pub fn one_page(src: &str) -> String {
    super::pages::expand(src, &super::pages::Paging::ONE).0
}

/// The T&I kernels (the emulated unit replays its caches itself with the waits on).
pub fn tni() -> String {
    compose(
        &with_rays(&[of::<super::tni::Params>()]),
        &tni_words(),
        &[COMMON_RAY, COMMON_RECORDS, COMMON_TRAIL, CACHE, TNI_CACHES, TNI],
    )
}

/// The benchmark's textbook traversal.
pub fn plain() -> String {
    compose(&with_rays(&[of::<super::plain::PlainParams>()]), &[], &[COMMON_RAY, COMMON_RECORDS, PLAIN])
}

/// The emulated unit's caches replayed from its round log.
pub fn tni_caches() -> String {
    compose(&[of::<super::tni::CacheParams>()], &tni_words(), &[CACHE, TNI_CACHES, TNI_REPLAY])
}

/// The ray-generation kernel.
pub fn raygen() -> String {
    compose(&with_paths(&[of::<super::raygen::CameraParams>()]), &[], &[COMMON_RAY, COMMON_PATH, RAYGEN])
}

/// The Whitted shading kernels.
pub fn shade() -> String {
    use crate::golden::shade::TriShade;
    compose(
        &with_paths(&[of::<super::wavefront::ShadeParams>(), of::<TriShade>()]),
        &[],
        &[COMMON_RAY, COMMON_PATH, SHADE],
    )
}

/// Queue compaction.
pub fn compact() -> String {
    compose(&with_paths(&[of::<super::wavefront::CompactParams>()]), &[], &[COMMON_RAY, COMMON_PATH, COMPACT])
}

/// The GTU's interpolation and record stages.
pub fn gtu_geometry() -> String {
    compose(&with_rays(&[of::<super::gtu::GtuParams>()]), &[], &[COMMON_RAY, GTU_GEOMETRY])
}

/// The GTU's refit.
pub fn gtu_refit() -> String {
    compose(&with_rays(&[of::<super::gtu::RefitParams>()]), &[], &[COMMON_RAY, GTU_REFIT])
}

/// Linear-blend skinning before the GTU.
pub fn skin() -> String {
    compose(&[of::<super::gtu::SkinParams>()], &[], &[SKIN])
}

/// Per-wave counter totals.
pub fn wave_stats() -> String {
    compose(&with_rays(&[of::<super::wavefront::StatsParams>()]), &[], &[COMMON_RAY, WAVE_STATS])
}

/// The check of a tree slot's generation word.
pub fn slot_check() -> String {
    compose(&[of::<super::slots::CheckParams>()], &[], &[SLOT_CHECK])
}

/// The loop-cap canary.
pub fn canary() -> String {
    compose(&[of::<super::canary::CanaryParams>()], &[], &[CANARY])
}

/// The window's blit.
#[cfg(not(target_arch = "wasm32"))]
pub fn blit() -> String {
    compose(&[of::<super::display::BlitParams>()], &[], &[BLIT])
}

/// The shader unit tests with everything they exercise, and the tests' own case structs.
pub fn test_units(cases: &[StructLayout]) -> String {
    compose(&with_rays(cases), &[], &[COMMON_RAY, COMMON_TRAIL, CACHE, TEST_UNITS])
}
