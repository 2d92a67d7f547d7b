//! The Whitted renderer on the emulator (paper §4.1, DESIGN §1): per frame, a wavefront of
//! generate → trace → shade → compact → trace → …, each T&I wave one ray type. A [`Backend`]
//! renders one frame; the CPU backend ([`cpu::CpuBackend`], the golden model on all threads)
//! and the GPU backend (`gpu::wavefront::GpuBackend`, the kernels) do the same waves with the
//! same arithmetic in the same order, so their images agree except where a GPU's fused
//! multiply-adds move a hit by an ulp. [`frames`] prepares each frame's tree; [`output`] writes
//! PNGs and the `--stats` JSON.

pub mod cpu;
pub mod frames;
pub mod output;

use crate::golden::raygen::Pinhole;
use crate::golden::shade::{ShadeScene, Skips};
use crate::golden::unit::{UnitConfig, UnitReport};
use crate::golden::wavefront::WaveStats;
use crate::golden::TniConfig;
use crate::gpu::tni::KernelKind;

/// The deepest recursion `hart render` accepts.
pub const MAX_DEPTH: u32 = 8;
/// The largest image side.
pub const MAX_SIDE: u32 = 16384;

/// How frames are rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// Reflection bounces after the primary hit (paper: 0 and 2).
    pub depth: u32,
    pub tni: TniConfig,
    pub kernel: KernelKind,
    pub unit: UnitConfig,
    /// The paper's workload: reflection rays from every hit (see `ShadeRules::forced`).
    pub forced: bool,
    /// Per-ray TRV/IST counters (always with `emulate`; with `fast` only when asked).
    pub counters: bool,
}

impl RenderSettings {
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Checks the settings a user gives: the message says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 || self.width > MAX_SIDE || self.height > MAX_SIDE {
            return Err(format!(
                "resolution {}x{} is out of range: each side must be 1..={MAX_SIDE}",
                self.width, self.height
            ));
        }
        if self.depth > MAX_DEPTH {
            return Err(format!("depth {} is over the maximum of {MAX_DEPTH}", self.depth));
        }
        if self.tni.stack_size > 16 {
            return Err(format!("stack size {} is over the maximum of 16", self.tni.stack_size));
        }
        self.unit.validate()
    }
}

/// The ray type of a wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WaveKind {
    Primary,
    Shadow,
    Reflection,
}

/// One traced wave.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WaveReport {
    pub kind: WaveKind,
    /// 0 for primary rays and their shadow rays, b for the b-th reflection and its shadows.
    pub bounce: u32,
    pub rays: u64,
    /// Counter totals, when counters are on.
    pub stats: Option<WaveStats>,
    /// Cache counters, with `emulate`.
    pub caches: Option<UnitReport>,
    pub trace_ms: f64,
}

/// A rendered frame: the linear image and what it took.
#[derive(Clone, Debug)]
pub struct FrameImage {
    pub width: u32,
    pub height: u32,
    /// Linear RGB (w unused), row by row.
    pub linear: Vec<[f32; 4]>,
    pub waves: Vec<WaveReport>,
    pub skips: Skips,
    /// Time in T&I waves, and in ray generation, shading and compaction.
    pub trace_ms: f64,
    pub shade_ms: f64,
}

impl FrameImage {
    /// 8-bit sRGB, row by row.
    pub fn srgb8(&self) -> Vec<u8> {
        use crate::golden::shade::to_srgb8;
        self.linear.iter().flat_map(|c| [to_srgb8(c[0]), to_srgb8(c[1]), to_srgb8(c[2])]).collect()
    }

    pub fn rays(&self) -> u64 {
        self.waves.iter().map(|w| w.rays).sum()
    }

    /// Rays of one kind.
    pub fn rays_of(&self, kind: WaveKind) -> u64 {
        self.waves.iter().filter(|w| w.kind == kind).map(|w| w.rays).sum()
    }

    /// Counter totals over all waves, when counters were on.
    pub fn totals(&self) -> Option<WaveStats> {
        let mut t = WaveStats::default();
        for w in &self.waves {
            t.merge(w.stats.as_ref()?);
        }
        Some(t)
    }

    /// Cache totals over all waves, with `emulate`.
    pub fn caches(&self) -> Option<UnitReport> {
        let mut t = UnitReport::default();
        let mut any = false;
        for w in &self.waves {
            if let Some(c) = &w.caches {
                t.add(c);
                any = true;
            }
        }
        any.then_some(t)
    }
}

/// What a backend needs to render one frame.
#[derive(Clone, Copy)]
pub struct FrameInput<'a> {
    pub shade: ShadeScene<'a>,
    pub cam: Pinhole,
}

/// Renders frames.
pub trait Backend {
    /// What renders, for the summary ("cpu (golden model, 2 threads)", the adapter).
    fn label(&self) -> String;
    fn render(&mut self, frame: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage>;
}

/// Pixels whose 8-bit colours differ between two images of the same size, and the largest
/// channel difference.
pub fn pixel_differences(a: &FrameImage, b: &FrameImage) -> (usize, u8) {
    let (pa, pb) = (a.srgb8(), b.srgb8());
    let mut n = 0;
    let mut max = 0u8;
    for (x, y) in pa.chunks_exact(3).zip(pb.chunks_exact(3)) {
        if x != y {
            n += 1;
            for c in 0..3 {
                max = max.max(x[c].abs_diff(y[c]));
            }
        }
    }
    (n, max)
}
