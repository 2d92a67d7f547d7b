//! Traversal throughput (`hart bench --trace`): every kernel on each scene's primary, shadow and
//! reflection rays of its middle frame, on the same rays in one run on one adapter — the `plain`
//! yardstick (a textbook traversal on a 1:1 tree, `shaders/plain.wgsl`), the `fast` and `emulate`
//! kernels, their twins on all threads (the golden model's wave and its emulated units) and the
//! cycle-level simulation of the same units.

use super::Progress;
use crate::bvh::{build, BuildParams};
use crate::golden::{gtu, raygen, unit, unit::UnitConfig, wavefront, Ray, RayKind, TniConfig, Tree};
use crate::gpu::plain::Plain;
use crate::gpu::tni::{GpuTree, KernelKind, Tni};
use crate::gpu::{GpuContext, GpuError};
use crate::model::Hw;
use crate::scene::Scene;
use rayon::prelude::*;
use web_time::Instant;

/// What `bench --trace` measures, in the order of its rows: the yardstick first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceKernel {
    Plain,
    Tni(KernelKind),
    /// `fast`'s twin: the golden model's wave.
    Golden,
    /// `emulate`'s twin: the golden model's emulated units (`golden::unit::emulate`), the same
    /// rounds, caches and counters, what the CPU backend runs for `--kernel emulate`.
    GoldenEmulate,
    /// The cycle-level simulation of the emulated units (`crate::cycle::simulate`).
    GoldenCycle,
}

impl TraceKernel {
    pub const ALL: [TraceKernel; 6] = [
        TraceKernel::Plain,
        TraceKernel::Tni(KernelKind::Fast),
        TraceKernel::Tni(KernelKind::Emulate),
        TraceKernel::Golden,
        TraceKernel::GoldenEmulate,
        TraceKernel::GoldenCycle,
    ];

    pub fn name(self) -> &'static str {
        match self {
            TraceKernel::Plain => "plain",
            TraceKernel::Tni(k) => k.name(),
            TraceKernel::Golden => "golden",
            TraceKernel::GoldenEmulate => "golden-emulate",
            TraceKernel::GoldenCycle => "golden-cycle",
        }
    }

    /// Runs on the CPU: no pipeline to compile before the timed runs.
    pub fn on_cpu(self) -> bool {
        matches!(self, TraceKernel::Golden | TraceKernel::GoldenEmulate | TraceKernel::GoldenCycle)
    }
}

/// What the benchmark runs with.
#[derive(Clone, Debug)]
pub struct TraceSettings {
    pub width: u32,
    pub height: u32,
    /// Short-stack entries.
    pub stack: usize,
    /// Emulated T&I units (the emulate kernel's workgroups), of the units `hw` describes.
    pub units: u32,
    /// Runs per measurement; the fastest counts (a shared or software adapter's times have
    /// outliers well above the typical run).
    pub repeat: u32,
    pub hw: Hw,
    /// The kernels, in the rows' order.
    pub kernels: Vec<TraceKernel>,
}

/// One kernel on one wave: the fastest of `repeat` runs.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TraceRow {
    pub scene: String,
    pub ray_type: &'static str,
    pub kernel: &'static str,
    pub rays: usize,
    /// The steps a ray takes on this kernel's tree (the golden model's count, which the kernels
    /// equal): ray-box tests and ray-triangle tests.
    pub trv_steps_per_ray: f64,
    pub ist_steps_per_ray: f64,
    /// The kernel's dispatches until every ray is done (for the twins the whole wave).
    pub ms: f64,
    pub mrays_per_s: f64,
    /// With ray upload and hit readback.
    pub end_to_end_ms: f64,
    pub mrays_per_s_end_to_end: f64,
}

/// Every kernel of `s` on every scene's waves; each wave must fit one wave of `ctx`
/// (`gpu::tni::max_wave_rays`).
pub fn trace(
    ctx: &GpuContext,
    scenes: &[Scene],
    s: &TraceSettings,
    progress: &mut dyn Progress,
) -> Result<Vec<TraceRow>, GpuError> {
    let (mut tni, plain) = (Tni::new(ctx)?, Plain::new(ctx)?);
    let ucfg = UnitConfig { units: s.units, ..s.hw.unit_config() };
    let ccfg = crate::cycle::CycleConfig { unit: ucfg, ..crate::cycle::CycleConfig::of(&s.hw) };
    let cfg = TniConfig { stack_size: s.stack, prim_aabb: true, ..Default::default() };
    let mut runner = Runner { ctx, tni: &mut tni, plain: &plain, cfg, ucfg, ccfg };
    progress.begin((scenes.len() * 3 * s.kernels.len()) as u64);
    let mut rows = Vec::new();
    for scene in scenes {
        rows.extend(trace_scene(&mut runner, scene, s, progress)?);
    }
    Ok(rows)
}

/// One scene's rows: its middle frame's primary rays, and the shadow and reflection rays of
/// their hits, each on every kernel.
fn trace_scene(
    runner: &mut Runner,
    scene: &Scene,
    s: &TraceSettings,
    progress: &mut dyn Progress,
) -> Result<Vec<TraceRow>, GpuError> {
    let (ctx, cfg) = (runner.ctx, runner.cfg);
    let t = 0.5 * scene.duration_s;
    let tris = scene.triangles_at(t);
    let (bvh, prims, accs) = records(&tris, BuildParams::default());
    let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &[] };
    let gtree = runner.tni.upload(ctx, &tree)?;
    // The yardstick's own tree: 1:1, no primAABB tests, as a textbook builder makes it.
    let (bvh1, prims1, accs1) = records(&tris, BuildParams::ratio(1.0));
    let plain_view = Tree { nodes: &bvh1.nodes, prims: &prims1, tris: &accs1, verts: &[] };
    let plain_tree = runner.tni.upload(ctx, &plain_view)?;
    let trees = Trees { golden: &tree, gpu: &gtree, plain: &plain_tree };
    let (eye, target, up, fov) = scene.camera_at(t);
    let primary = raygen::Pinhole::new(eye, target, up, fov, s.width, s.height).rays();
    let hits = wavefront::trace_wave(&primary, RayKind::Closest, &tree, &cfg);
    let light = scene.light.map(|l| glam::Vec3::from(l.position));
    let (shadow, reflection) = wavefront::secondary(&primary, &hits, &tree, light);
    let mut rows = Vec::new();
    for (ray_type, kind, rays) in [
        ("primary", RayKind::Closest, &primary),
        ("shadow", RayKind::Shadow, &shadow),
        ("reflection", RayKind::Closest, &reflection),
    ] {
        if rays.is_empty() {
            continue;
        }
        // Steps per ray on each tree: why a wave costs what it costs.
        let hart_steps = per_ray(wavefront::trace_wave(rays, kind, &tree, &cfg));
        let plain_steps = per_ray(rays.par_iter().map(|r| crate::golden::plain::trace(r, kind, &plain_view)).collect());
        for &kernel in &s.kernels {
            progress.step(&format!("{} {ray_type} {}", scene.name, kernel.name()));
            let (trv_steps_per_ray, ist_steps_per_ray) =
                if kernel == TraceKernel::Plain { plain_steps } else { hart_steps };
            // Warm-up on a few rays: compiles the pipeline.
            if !kernel.on_cpu() {
                runner.run(kernel, &rays[..rays.len().min(4096)], kind, &trees)?;
            }
            let (mut ms, mut e2e_ms) = (f64::MAX, f64::MAX);
            for _ in 0..s.repeat {
                let t0 = Instant::now();
                ms = ms.min(runner.run(kernel, rays, kind, &trees)?);
                e2e_ms = e2e_ms.min(t0.elapsed().as_secs_f64() * 1e3);
            }
            rows.push(TraceRow {
                scene: scene.name.clone(),
                ray_type,
                kernel: kernel.name(),
                rays: rays.len(),
                trv_steps_per_ray,
                ist_steps_per_ray,
                ms,
                mrays_per_s: rays.len() as f64 / ms / 1e3,
                end_to_end_ms: e2e_ms,
                mrays_per_s_end_to_end: rays.len() as f64 / e2e_ms / 1e3,
            });
        }
    }
    Ok(rows)
}

/// The trees one scene's rays are traced on: the golden model's view of HART's tree, the same
/// tree on the device, and the yardstick's 1:1 tree on the device.
struct Trees<'t> {
    golden: &'t Tree<'t>,
    gpu: &'t GpuTree,
    plain: &'t GpuTree,
}

/// The device, the kernels and the configurations every timed run uses.
struct Runner<'a> {
    ctx: &'a GpuContext,
    tni: &'a mut Tni,
    plain: &'a Plain,
    cfg: TniConfig,
    ucfg: UnitConfig,
    ccfg: crate::cycle::CycleConfig,
}

impl Runner<'_> {
    /// One run of `kernel` on `rays`: the kernel's time in ms (the twins' whole wave).
    fn run(&mut self, kernel: TraceKernel, rays: &[Ray], kind: RayKind, t: &Trees) -> Result<f64, GpuError> {
        let (ctx, cfg, ucfg) = (self.ctx, &self.cfg, &self.ucfg);
        let t0 = Instant::now();
        Ok(match kernel {
            TraceKernel::Plain => self.plain.trace(ctx, t.plain, rays, kind)?.gpu_ms,
            TraceKernel::Tni(k) => self.tni.trace(ctx, t.gpu, rays, kind, cfg, k, ucfg, false)?.gpu_ms,
            TraceKernel::Golden => {
                let _ = wavefront::trace_wave(rays, kind, t.golden, cfg);
                t0.elapsed().as_secs_f64() * 1e3
            }
            TraceKernel::GoldenEmulate => {
                let _ = unit::emulate(rays, kind, t.golden, cfg, ucfg);
                t0.elapsed().as_secs_f64() * 1e3
            }
            TraceKernel::GoldenCycle => {
                let work = crate::cycle::Workload::wave(rays, kind);
                let _ = crate::cycle::simulate(&work, t.golden, cfg, &self.ccfg, Vec::new());
                t0.elapsed().as_secs_f64() * 1e3
            }
        })
    }
}

/// A tree built with `params` (in parallel) over `tris`, refitted, with its records.
fn records(
    tris: &[[glam::Vec3; 3]],
    params: BuildParams,
) -> (crate::bvh::Bvh, Vec<crate::records::PrimAabb>, Vec<crate::records::TriAccel>) {
    let mut bvh = build(tris, &BuildParams { parallel: true, ..params });
    let (prims, accs) = gtu::update(&mut bvh, tris);
    (bvh, prims, accs)
}

/// TRV and IST steps per ray of a wave's results.
fn per_ray(results: Vec<(Option<crate::golden::Hit>, crate::golden::RayStats)>) -> (f64, f64) {
    let mut w = wavefront::WaveStats::default();
    results.iter().for_each(|(h, st)| w.add(st, h.is_some()));
    (w.trv_per_ray(), w.ist_per_ray())
}
