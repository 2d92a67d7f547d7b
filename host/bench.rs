//! `hart bench`: without `--trace`, the time-against-error sweep (`bench_sweep`); with it,
//! traversal throughput (Mrays/s) of the `fast` and `emulate` kernels, of their twins on all
//! threads (the golden model's wave, and its emulated units: `golden-emulate`), of the
//! cycle-level simulation of the same units (`golden-cycle`, `hart::cycle`) and of the
//! `plain` yardstick (a textbook traversal on a 1:1 tree, `shaders/plain.wgsl`), per scene and
//! ray type, on the same rays in one run on one adapter.

use hart::bvh::{build, BuildParams};
use hart::golden::{gtu, raygen, unit, unit::UnitConfig, wavefront, RayKind, TniConfig, Tree};
use hart::gpu::plain::Plain;
use hart::gpu::tni::{GpuTree, KernelKind, Tni};
use hart::gpu::GpuContext;
use hart::scene;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart bench --scene cloth --width 480 --height 300      time against error, bench.csv and bench.png in bench/
  hart bench --ist watertight --far 1e5                  the sweep 1e5 from the origin, watertight IST only
  hart bench --trace --scene fairy --json                Mrays/s per kernel and ray type
  hart bench --trace --scene cloth --kernels plain,fast  the yardstick and the fast kernel only
  hart bench --fps --frames 16                           frames per second, tree pipeline off and on")]
pub struct Args {
    /// Trace throughput per kernel instead of the time-against-error sweep.
    #[arg(long)]
    trace: bool,
    /// One scene (name or file). The sweep: cloth by default; --trace: all four built-ins.
    #[arg(long)]
    scene: Option<String>,
    #[arg(long)]
    json: bool,
    /// Default 960 for the sweep, 1920 for --trace.
    #[arg(long)]
    width: Option<u32>,
    /// Default 600 for the sweep, 1200 for --trace.
    #[arg(long)]
    height: Option<u32>,
    /// --trace: short-stack entries.
    #[arg(long, default_value_t = 8)]
    stack: usize,
    /// --trace: emulated T&I units (GPU workgroups of the emulate kernel).
    #[arg(long, default_value_t = 6)]
    units: u32,
    /// --trace: the hardware file the emulate row's units follow (default: the paper's,
    /// `hw/hart.toml`); `--units` still sets the unit count.
    #[arg(long)]
    hw: Option<String>,
    /// --trace: the kernels to run, in the table's order (plain, fast, emulate, golden,
    /// golden-emulate, golden-cycle); all by default.
    #[arg(long, value_delimiter = ',', value_parser = ["plain", "fast", "emulate", "golden", "golden-emulate", "golden-cycle"])]
    kernels: Vec<String>,
    /// --trace: runs per measurement; the fastest counts (a shared or software adapter's times
    /// have outliers well above the typical run).
    #[arg(long, default_value_t = 3)]
    repeat: u32,
    /// The sweep: where bench.csv and bench.png go.
    #[arg(long, default_value = "bench")]
    out: std::path::PathBuf,
    /// The sweep: frames per configuration (the first is not timed).
    #[arg(long, default_value_t = 16)]
    frames: u32,
    /// The sweep: reflection bounces.
    #[arg(long, default_value_t = 2)]
    depth: u32,
    /// The sweep: one IST for every configuration (both by default).
    #[arg(long, value_parser = crate::named::<hart::golden::Ist>())]
    ist: Option<hart::golden::Ist>,
    /// The sweep: move the scene (geometry, camera, light) by this much along (1, 1, 1), to see
    /// what distance from the origin does to each configuration's accuracy.
    #[arg(long, default_value_t = 0.0)]
    far: f32,
    /// The sweep: every combination of the axes (640 configurations; about 8 s each at the
    /// default size here) instead of one axis at a time.
    #[arg(long)]
    full: bool,
    /// Frames per second with the tree pipeline off and on, side by side (fps.json, fps.png in
    /// --out), on every built-in scene or --scene.
    #[arg(long, conflicts_with = "trace")]
    fps: bool,
    /// The sweep's frame loop: triple-buffered tree slots, the next frame's GTU ahead (as
    /// `hart render --pipeline`).
    #[arg(long, default_value = "on", value_parser = crate::on_off(), action = clap::ArgAction::Set)]
    pipeline: bool,
}

/// What `bench --trace` measures, in the order of its rows: the yardstick first.
#[derive(Clone, Copy, PartialEq)]
enum TraceKernel {
    Plain,
    Tni(KernelKind),
    /// `fast`'s twin: the golden model's wave.
    Golden,
    /// `emulate`'s twin: the golden model's emulated units (`golden::unit::emulate`), the same
    /// rounds, caches and counters, what the CPU backend runs for `--kernel emulate`.
    GoldenEmulate,
    /// The cycle-level simulation of the emulated units (`hart::cycle::simulate`).
    GoldenCycle,
}

const KERNELS: [TraceKernel; 6] = [
    TraceKernel::Plain,
    TraceKernel::Tni(KernelKind::Fast),
    TraceKernel::Tni(KernelKind::Emulate),
    TraceKernel::Golden,
    TraceKernel::GoldenEmulate,
    TraceKernel::GoldenCycle,
];

impl TraceKernel {
    fn name(self) -> &'static str {
        match self {
            TraceKernel::Plain => "plain",
            TraceKernel::Tni(k) => k.name(),
            TraceKernel::Golden => "golden",
            TraceKernel::GoldenEmulate => "golden-emulate",
            TraceKernel::GoldenCycle => "golden-cycle",
        }
    }

    /// Runs on the CPU: no pipeline to compile before the timed runs.
    fn on_cpu(self) -> bool {
        matches!(self, TraceKernel::Golden | TraceKernel::GoldenEmulate | TraceKernel::GoldenCycle)
    }
}

/// `hart bench --trace --json`.
#[derive(serde::Serialize)]
struct TraceJson {
    adapter: String,
    width: u32,
    height: u32,
    stack: usize,
    repeat: u32,
    rows: Vec<TraceRow>,
}

/// One kernel on one wave: the fastest of `repeat` runs.
#[derive(serde::Serialize)]
struct TraceRow {
    scene: String,
    ray_type: &'static str,
    kernel: &'static str,
    rays: usize,
    /// The steps a ray takes on this kernel's tree (the golden model's count, which the kernels
    /// equal): ray-box tests and ray-triangle tests.
    trv_steps_per_ray: f64,
    ist_steps_per_ray: f64,
    /// The kernel's dispatches until every ray is done.
    ms: f64,
    mrays_per_s: f64,
    /// With ray upload and hit readback.
    end_to_end_ms: f64,
    mrays_per_s_end_to_end: f64,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    if a.fps {
        return crate::bench_fps::run(crate::bench_fps::Args {
            scenes: match a.scene {
                Some(s) => vec![s],
                None => scene::spec::builtin_names().map(String::from).collect(),
            },
            width: a.width.unwrap_or(960),
            height: a.height.unwrap_or(600),
            depth: a.depth,
            frames: a.frames,
            repeat: a.repeat,
            out: a.out,
            json: a.json,
        });
    }
    if !a.trace {
        return crate::bench_sweep::run(crate::bench_sweep::Args {
            scene: a.scene.unwrap_or_else(|| "cloth".into()),
            out: a.out,
            json: a.json,
            width: a.width.unwrap_or(960),
            height: a.height.unwrap_or(600),
            frames: a.frames,
            depth: a.depth,
            ist: a.ist,
            far: a.far,
            full: a.full,
            pipeline: a.pipeline,
        });
    }
    trace(a)
}

/// `hart bench --trace`: every kernel on each scene's primary, shadow and reflection rays.
fn trace(a: Args) -> anyhow::Result<ExitCode> {
    let (width, height) = (a.width.unwrap_or(1920), a.height.unwrap_or(1200));
    if width == 0 || height == 0 || width > 8192 || height > 8192 || a.stack > 16 || !(1..=100).contains(&a.repeat) {
        return Ok(crate::usage_error("resolution must be 1..=8192, --stack 0..=16 and --repeat 1..=100"));
    }
    let all = || scene::spec::builtin_names().map(String::from).collect();
    let names: Vec<String> = a.scene.clone().map_or_else(all, |s| vec![s]);
    let kernels: Vec<TraceKernel> =
        KERNELS.into_iter().filter(|k| a.kernels.is_empty() || a.kernels.iter().any(|n| n == k.name())).collect();
    let ctx = GpuContext::new()?;
    // Each ray type is traced as one wave, its hit records in one binding.
    let max = hart::gpu::tni::max_wave_rays(&ctx);
    if width as u64 * height as u64 > max {
        return Ok(crate::usage_error(format!(
            "--width {width} --height {height}: {} primary rays exceed the {max} one wave may hold on {} \
             (bench --trace traces each ray type as one wave)",
            width as u64 * height as u64,
            ctx.summary.name
        )));
    }
    let (mut tni, plain) = (Tni::new(&ctx)?, Plain::new(&ctx)?);
    let hw = match a.hw.as_ref().map(|p| hart::model::Hw::load(p)).transpose() {
        Ok(hw) => hw.unwrap_or_default(),
        Err(e) => return Ok(crate::usage_error(e)),
    };
    let ucfg = UnitConfig { units: a.units, ..hw.unit_config() };
    let ccfg = hart::cycle::CycleConfig { unit: ucfg, ..hart::cycle::CycleConfig::of(&hw) };
    let cfg = TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() };
    let mut rows = Vec::new();
    let mut runner = Runner { ctx: &ctx, tni: &mut tni, plain: &plain, cfg, ucfg, ccfg };
    let pb = ProgressBar::new((names.len() * 3 * kernels.len()) as u64);
    pb.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap());
    for name in &names {
        let s = match scene::spec::load(name) {
            Ok(s) => s,
            Err(e) => return Ok(crate::usage_error(e)),
        };
        let t = 0.5 * s.duration_s;
        let tris = s.triangles_at(t);
        let (bvh, prims, accs) = records(&tris, BuildParams::default());
        let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &[] };
        let gtree = runner.tni.upload(&ctx, &tree)?;
        // The yardstick's own tree: 1:1, no primAABB tests, as a textbook builder makes it.
        let (bvh1, prims1, accs1) = records(&tris, BuildParams::ratio(1.0));
        let plain_view = Tree { nodes: &bvh1.nodes, prims: &prims1, tris: &accs1, verts: &[] };
        let plain_tree = runner.tni.upload(&ctx, &plain_view)?;
        let (eye, target, up, fov) = s.camera_at(t);
        let primary = raygen::Pinhole::new(eye, target, up, fov, width, height).rays();
        let hits = wavefront::trace_wave(&primary, RayKind::Closest, &tree, &cfg);
        let (shadow, reflection) =
            wavefront::secondary(&primary, &hits, &tree, s.light.map(|l| glam::Vec3::from(l.position)));
        for (ray_type, kind, rays) in [
            ("primary", RayKind::Closest, &primary),
            ("shadow", RayKind::Shadow, &shadow),
            ("reflection", RayKind::Closest, &reflection),
        ] {
            if rays.is_empty() {
                pb.inc(kernels.len() as u64);
                continue;
            }
            // Steps per ray on each tree: why a wave costs what it costs.
            let hart_steps = per_ray(wavefront::trace_wave(rays, kind, &tree, &cfg));
            let plain_steps =
                per_ray(rays.par_iter().map(|r| hart::golden::plain::trace(r, kind, &plain_view)).collect());
            for &kernel in &kernels {
                pb.set_message(format!("{} {ray_type} {}", s.name, kernel.name()));
                let (trv_steps_per_ray, ist_steps_per_ray) =
                    if kernel == TraceKernel::Plain { plain_steps } else { hart_steps };
                let mut run = |rays: &[hart::golden::Ray]| -> anyhow::Result<f64> {
                    let trees = Trees { golden: &tree, gpu: &gtree, plain: &plain_tree };
                    runner.run(kernel, rays, kind, &trees)
                };
                // Warm-up on a few rays: compiles the pipeline.
                if !kernel.on_cpu() {
                    run(&rays[..rays.len().min(4096)])?;
                }
                let (mut ms, mut e2e_ms) = (f64::MAX, f64::MAX);
                for _ in 0..a.repeat {
                    let t0 = Instant::now();
                    ms = ms.min(run(rays)?);
                    e2e_ms = e2e_ms.min(t0.elapsed().as_secs_f64() * 1e3);
                }
                rows.push(TraceRow {
                    scene: s.name.clone(),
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
                pb.inc(1);
            }
        }
    }
    pb.finish_and_clear();
    if a.json {
        let v = TraceJson { adapter: ctx.summary.to_string(), width, height, stack: a.stack, repeat: a.repeat, rows };
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_trace(&ctx, &rows, a.repeat);
    }
    Ok(ExitCode::SUCCESS)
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
    ccfg: hart::cycle::CycleConfig,
}

impl Runner<'_> {
    /// One run of `kernel` on `rays`: the kernel's time in ms (the twins' whole wave).
    fn run(
        &mut self,
        kernel: TraceKernel,
        rays: &[hart::golden::Ray],
        kind: RayKind,
        t: &Trees,
    ) -> anyhow::Result<f64> {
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
                let work = hart::cycle::Workload::wave(rays, kind);
                let _ = hart::cycle::simulate(&work, t.golden, cfg, &self.ccfg, Vec::new());
                t0.elapsed().as_secs_f64() * 1e3
            }
        })
    }
}

/// A tree built with `params` (in parallel) over `tris`, refitted, with its records.
fn records(
    tris: &[[glam::Vec3; 3]],
    params: BuildParams,
) -> (hart::bvh::Bvh, Vec<hart::records::PrimAabb>, Vec<hart::records::TriAccel>) {
    let mut bvh = build(tris, &BuildParams { parallel: true, ..params });
    let (prims, accs) = gtu::update(&mut bvh, tris);
    (bvh, prims, accs)
}

/// TRV and IST steps per ray of a wave's results.
fn per_ray(results: Vec<(Option<hart::golden::Hit>, hart::golden::RayStats)>) -> (f64, f64) {
    let mut w = wavefront::WaveStats::default();
    results.iter().for_each(|(h, st)| w.add(st, h.is_some()));
    (w.trv_per_ray(), w.ist_per_ray())
}

/// The trace benchmark's table.
fn print_trace(ctx: &GpuContext, rows: &[TraceRow], repeat: u32) {
    println!("adapter: {}", ctx.summary);
    println!(
        "{:<7} {:<10} {:<14} {:>9} {:>12} {:>10} {:>12} {:>16}",
        "scene", "rays", "kernel", "rays", "TRV/IST/ray", "ms", "Mrays/s", "end-to-end Mr/s"
    );
    for r in rows {
        println!(
            "{:<7} {:<10} {:<14} {:>9} {:>12} {:>10.1} {:>12.2} {:>16.2}",
            r.scene,
            r.ray_type,
            r.kernel,
            r.rays,
            format!("{:.1}/{:.2}", r.trv_steps_per_ray, r.ist_steps_per_ray),
            r.ms,
            r.mrays_per_s,
            r.mrays_per_s_end_to_end,
        );
    }
    println!(
        "Mrays/s: the kernel's dispatches until every ray is done; end-to-end adds ray upload and hit readback. \
             Fastest of {} runs.",
        repeat
    );
}
