//! The Whitted renderer on the emulator (paper §4.1, DESIGN §1): per frame, a wavefront of
//! generate → trace → shade → compact → trace → …, each T&I wave one ray type. A [`Backend`]
//! renders one frame; the CPU backend ([`cpu::CpuBackend`], the golden model on all threads)
//! and the GPU backend (`gpu::wavefront::GpuBackend`, the kernels) run the GTU on the frame's
//! topology and then do the same waves with the same arithmetic in the same order, so their
//! images agree except where a GPU's fused multiply-adds move a hit by an ulp. The scheduler
//! (`crate::frame`) chooses each frame's topology; [`output`] writes PNGs and the `--stats` JSON.

pub mod cpu;
pub mod output;
pub mod pipeline;
pub mod ray_types;
pub mod stats;
pub mod tiles;

pub use tiles::MAX_TILE_RAYS;

use crate::frame::Topology;
use crate::golden::raygen::Pinhole;
use crate::golden::shade::{ShadeMaterial, Skips};
use crate::golden::unit::{UnitConfig, UnitReport};
use crate::golden::wavefront::WaveStats;
use crate::golden::TniConfig;
use crate::scene::Scene;
use glam::Vec3;

/// Which T&I kernel traces on the GPU backend (the CPU backend runs the golden model either way,
/// and its emulated unit for `Emulate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KernelKind {
    /// No caches, no counters, rays fetched dynamically: for speed.
    Fast,
    /// Emulated T&I units with caches and counters, deterministic.
    Emulate,
}

crate::named_enum!(KernelKind { Fast => "fast", Emulate => "emulate" });

/// Which normals shading uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Normals {
    /// Vertex normals interpolated across each triangle (`crate::scene::normals`): smooth
    /// reflections and highlights; what `hart render` and the demo use.
    Smooth,
    /// Each triangle's geometric normal: the workload of the paper's statistics (`hart tables`,
    /// `hart bench`, sweeps).
    #[default]
    Flat,
}

crate::named_enum!(Normals { Smooth => "smooth", Flat => "flat" });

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
    /// How secondary rays leave a surface.
    pub offset: crate::golden::raygen::Offset,
    /// The normals shading uses (they steer reflection rays, so they change the workload).
    pub normals: Normals,
    /// The most primary rays a wavefront traces at once: larger frames go in tiles
    /// ([`tiles`]; default [`MAX_TILE_RAYS`]).
    pub tile_rays: u32,
}

impl RenderSettings {
    /// `width` × `height`, `depth` bounces, on the `fast` kernel without counters, with the
    /// default tree, offset and unit, flat shading: the paper's workload at its fastest.
    pub fn new(width: u32, height: u32, depth: u32) -> RenderSettings {
        RenderSettings {
            width,
            height,
            depth,
            tni: TniConfig::default(),
            kernel: KernelKind::Fast,
            unit: UnitConfig::default(),
            forced: false,
            counters: false,
            offset: Default::default(),
            normals: Normals::Flat,
            tile_rays: MAX_TILE_RAYS,
        }
    }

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
        if self.tile_rays == 0 {
            return Err("--tile-rays 0: a tile needs at least one ray".into());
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WaveKind {
    Primary,
    Shadow,
    Reflection,
}

impl WaveKind {
    /// How the T&I unit traces the wave's rays.
    pub fn ray_kind(self) -> crate::golden::RayKind {
        match self {
            WaveKind::Shadow => crate::golden::RayKind::Shadow,
            _ => crate::golden::RayKind::Closest,
        }
    }
}

/// One traced wave.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// The GTU's update of the frame's tree.
    pub gtu: GtuStats,
    /// Time in T&I waves, and in ray generation, shading and compaction.
    pub trace_ms: f64,
    pub shade_ms: f64,
    /// The device tree slot the frame's stages used (`gpu::slots`); `None` without a device.
    pub slot: Option<u32>,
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

/// What the GTU did for a frame (DESIGN §1; `gpu::gtu::GtuReport` on the GPU).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GtuStats {
    pub ms: f64,
    pub refit_ms: f64,
    pub upload_bytes: u64,
    pub records: u32,
    pub nodes_refit: u32,
    pub levels: u32,
    /// Bytes of tree copied on the device from the tree slot of the frame before (the
    /// pipeline's upload stage, when that slot holds the same topology).
    #[serde(default)]
    pub copied_bytes: u64,
}

/// What a backend needs to render one frame.
#[derive(Clone, Copy)]
pub struct FrameInput<'a> {
    pub scene: &'a Scene,
    pub time: f32,
    /// The frame's triangles in scene order (the CPU's snapshot).
    pub tris: &'a [[Vec3; 3]],
    /// The topology to refit and trace.
    pub topology: &'a Topology,
    pub materials: &'a [ShadeMaterial],
    /// Material of each triangle, scene order.
    pub tri_material: &'a [u32],
    pub light: Option<(Vec3, f32)>,
    pub cam: Pinhole,
}

impl<'a> FrameInput<'a> {
    /// The frame's shading normals, one per vertex in global order (computed for each frame:
    /// they follow the animation).
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        crate::scene::normals::vertex_normals(self.scene, self.time, self.tris)
    }

    /// What a CPU shader's [`SmoothNormals`](crate::golden::shade::SmoothNormals) borrows under
    /// `normals`: the global indices and the vertex normals, or `None` for flat shading.
    pub fn smooth_normals(&self, normals: Normals) -> Option<crate::golden::shade::FrameNormals> {
        (normals == Normals::Smooth).then(|| crate::golden::shade::FrameNormals {
            indices: crate::scene::normals::global_indices(self.scene),
            normals: self.vertex_normals(),
        })
    }

    /// The frame of `scene` at `time` on `topology`, seen by its camera at `w`×`h`.
    pub fn new(
        scene: &'a Scene,
        time: f32,
        tris: &'a [[Vec3; 3]],
        topology: &'a Topology,
        tables: &'a (Vec<ShadeMaterial>, Vec<u32>),
        w: u32,
        h: u32,
    ) -> Self {
        let (eye, target, up, fov) = scene.camera_at(time);
        FrameInput {
            scene,
            time,
            tris,
            topology,
            materials: &tables.0,
            tri_material: &tables.1,
            light: scene.light.map(|l| (Vec3::from(l.position), l.intensity)),
            cam: Pinhole::new(eye, target, up, fov, w, h),
        }
    }
}

/// The scene's materials as the shader reads them, and each triangle's material.
pub fn shade_materials(scene: &Scene) -> (Vec<ShadeMaterial>, Vec<u32>) {
    let mats = scene
        .materials
        .iter()
        .map(|(_, m)| ShadeMaterial { base: m.base_color, reflectivity: m.reflectivity })
        .collect();
    (mats, scene.triangle_materials())
}

/// Renders frames.
pub trait Backend {
    /// What renders, for the summary ("cpu (golden model, 2 threads)", the adapter).
    fn label(&self) -> String;
    fn render(&mut self, frame: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage>;
    /// Fault injection, for the tests of what a run does when its device is lost (`hart render`
    /// calls it at the frame `HART_LOSE_DEVICE_AT_FRAME` names): a GPU backend destroys its
    /// device; a CPU backend has none.
    fn lose_device(&mut self) {}
    /// The bytes of the device buffers it holds: the scene's (tree, records, vertices) and the
    /// frame's (ray queues, image); `None` for a backend without a device.
    fn device_bytes(&self) -> Option<(u64, u64)> {
        None
    }
    /// Fault injection (`HART_FAIL_ALLOCATION_AT_FRAME`): the next frame's GTU stage asks for a
    /// buffer larger than the adapter allows, as a scene too large for the device would.
    fn fail_next_allocation(&mut self) {}

    // The stages of a frame, for the pipelined loop (`pipeline::FrameLoop`, paper Fig. 1):
    // `upload` of frame f + 2, `gtu` of f + 1 and `tni` of f run in one turn, each in its own
    // device tree slot. A backend without a device does all of a frame's work in `tni`.

    /// Three device tree slots and a GTU that does not wait (on), or one slot and the frame's
    /// stages one after the other (off).
    fn set_pipeline(&mut self, _on: bool) {}
    /// The upload stage of a new frame: returns its sequence number, which the later stages take.
    fn upload(&mut self, _f: &FrameInput, _s: &RenderSettings) -> anyhow::Result<u64> {
        Ok(0)
    }
    /// The GTU stage of frame `seq`, submitted without waiting when pipelined.
    fn gtu(&mut self, _seq: u64, _f: &FrameInput, _s: &RenderSettings) -> anyhow::Result<()> {
        Ok(())
    }
    /// The T&I stage of frame `seq`: traces, shades, reads the image back and frees the slot.
    fn tni(&mut self, _seq: u64, f: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
        self.render(f, s)
    }
    /// Frame `seq` will not reach its T&I stage (the loop was reset): its slot is freed.
    fn drop_frame(&mut self, _seq: u64) {}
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
