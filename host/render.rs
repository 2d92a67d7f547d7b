//! `hart render` (DESIGN §9): renders an animated scene on the emulator, writes PNG frames and
//! optionally the `--stats` JSON, and ends with a summary table.

use crate::interrupt::{fault_at, Interrupt, Signal};
use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig, FPS};
use hart::golden::raygen::Offset;
use hart::golden::unit::UnitConfig;
use hart::golden::{Ist, TniConfig};
use hart::gpu::slots::Stage;
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::render::cpu::CpuBackend;
use hart::render::pipeline::{FrameLoop, FrameSource, StageHook};
use hart::render::stats::{FrameStats, StatsConfig, StatsFile, StatsRecord, StatsSummary};
use hart::render::{output, pixel_differences, shade_materials, Backend, Normals, RenderSettings};
use hart::scene::{self, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendKind {
    /// A hardware GPU when there is one; on a software adapter (lavapipe) whichever of it and
    /// the CPU traces faster in a start-up probe; the CPU without an adapter.
    Auto,
    /// Any wgpu adapter (lavapipe included).
    Gpu,
    /// The golden model on all threads.
    Cpu,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart render                                            drape, 16 frames at 1920x1200 into out/
  hart render --scene tests/data/gltf/Fox.glb --frames 30 --width 640 --height 400 --stats fox.json
  hart render --kernel emulate --stats s.json --resume   continue a killed render with cache statistics")]
pub struct Args {
    /// A built-in scene, a scene .toml, a .ply file or a PLY key-frame pattern.
    #[arg(long, default_value = hart::scene::spec::DEFAULT_SCENE)]
    scene: String,
    /// `N` for frames 0..N, or `A..B` for frames A to B − 1 of the animation (file names and
    /// statistics keep the global numbers, so a long animation splits across jobs).
    #[arg(long, default_value = "16", value_parser = FrameRange::parse)]
    frames: FrameRange,
    #[arg(long, default_value_t = 1920)]
    width: u32,
    #[arg(long, default_value_t = 1200)]
    height: u32,
    /// Reflection bounces after the primary hit (0..=8; paper: 0 and 2).
    #[arg(long, default_value_t = 2)]
    depth: u32,
    /// The builder's cost ratio KT:KI, as `5` or `5:1` (HART: 5:1; baseline 1:1).
    #[arg(long, default_value = "5:1")]
    kt_ki: String,
    /// No ray-primAABB tests: leaves go straight to the IST (the 1:1 baseline).
    #[arg(long)]
    no_prim_aabb: bool,
    /// Short-stack entries (0..=16; paper: 8).
    #[arg(long, default_value_t = 8)]
    stack: usize,
    /// The IST's ray-triangle test: Wald's (the paper's) or watertight (Woop et al. 2013; the
    /// GTU then also writes the vertex records it reads).
    #[arg(long, default_value_t = Ist::Wald, value_parser = crate::named::<Ist>())]
    ist: Ist,
    /// How shadow and reflection rays leave the surface: robust (a few ulps of the point,
    /// Wächter-Binder) or a fixed epsilon of 1e-4.
    #[arg(long, default_value_t = Offset::Robust, value_parser = crate::named::<Offset>())]
    offset: Offset,
    /// When the tree's topology is rebuilt (async: on the builder thread, the newest finished
    /// topology refitted to each frame).
    #[arg(long, default_value_t = Rebuild::Async, value_parser = crate::named::<Rebuild>())]
    rebuild: Rebuild,
    /// `--rebuild heuristic`: rebuild when the refitted tree's SAH cost exceeds its cost at build
    /// time by this ratio.
    #[arg(long, default_value_t = 1.2)]
    rebuild_ratio: f64,
    #[arg(long, default_value_t = KernelKind::Fast, value_parser = crate::named::<KernelKind>())]
    kernel: KernelKind,
    #[arg(long, value_enum, default_value_t = BackendKind::Auto)]
    backend: BackendKind,
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Per-frame statistics as JSON (DESIGN §9); turns the counters on. The file is replaced
    /// (atomically) after every frame, so a killed render keeps the frames it finished.
    #[arg(long)]
    stats: Option<PathBuf>,
    /// Continue a killed render from its first missing frame: the `--stats` file says which
    /// frames are done, and its settings must equal this command's.
    #[arg(long, requires = "stats")]
    resume: bool,
    /// The paper's workload: a reflection ray from every hit, reflective or not (the image is the
    /// same; only the ray counts change).
    #[arg(long)]
    force_reflection: bool,
    /// Render every frame on the other backend too and count the pixels that differ.
    #[arg(long)]
    cross_check: bool,
    /// A glTF scene's animation, by name or index (default: the first).
    #[arg(long)]
    animation: Option<String>,
    /// Put the scene on a ground plane that catches its shadows (two more triangles; the
    /// paper's workloads are measured without it).
    #[arg(long)]
    ground: bool,
    /// Shading normals: smooth (vertex normals interpolated; from the file where a glTF has
    /// them) or flat (each triangle's own, as `hart tables` and `hart bench` measure the paper's
    /// workloads). They steer reflection rays, so the ray counts differ a little.
    #[arg(long, default_value_t = Normals::Smooth, value_parser = crate::named::<Normals>())]
    normals: Normals,
    /// Emulated T&I units (workgroups of the emulate kernel).
    #[arg(long, default_value_t = 6)]
    units: u32,
    /// With `--kernel emulate`: each frame's rate, utilisation and stalls on HART's hardware
    /// (`hw/hart.toml`, with `--units`), from the cycle-level simulation of the T&I units
    /// (`cycle`: the golden units trace the frame once more for it) or the timing model's
    /// bounds (`bounds`); each frame's `timing` in the `--stats` file, and a line of the summary.
    #[arg(long, value_enum)]
    timing: Option<hart::measure::Timing>,
    /// Triple-buffered tree slots on the device (paper Fig. 1): frame f + 1's GTU is submitted
    /// before frame f is traced (on), or each frame's stages run one after the other (off).
    #[arg(long, default_value = "on", value_parser = crate::on_off(), action = clap::ArgAction::Set)]
    pipeline: bool,
    /// The most primary rays one wavefront traces: a frame of more pixels is traced in tiles of
    /// its ray order (the image and the per-ray counters do not change; emulate's caches see
    /// each tile as a sequence of its own). A GPU refuses tiles its bindings cannot hold.
    #[arg(long, default_value_t = hart::render::MAX_TILE_RAYS)]
    tile_rays: u32,
    /// Append a CSV line per frame to this file: the frame, the process's resident memory and
    /// the backend's device buffers, in bytes (for soak runs: `tools/soak.sh`).
    #[arg(long)]
    memory_log: Option<PathBuf>,
}

/// The frames a render makes: `start..end`, end exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    pub start: u32,
    pub end: u32,
}

impl FrameRange {
    /// The most frames one animation has.
    const MAX: u32 = 100_000;

    /// `N` (frames 0..N) or `A..B`.
    pub fn parse(s: &str) -> Result<FrameRange, String> {
        let num = |x: &str| x.trim().parse::<u32>().map_err(|_| format!("--frames {s:?}: expected N or A..B"));
        let r = match s.split_once("..") {
            Some((a, b)) => FrameRange { start: num(a)?, end: num(b)? },
            None => FrameRange { start: 0, end: num(s)? },
        };
        if r.start >= r.end || r.end > Self::MAX {
            return Err(format!("--frames {s:?}: the range must be non-empty and end at most at {}", Self::MAX));
        }
        Ok(r)
    }

    pub fn len(&self) -> u32 {
        self.end - self.start
    }
}

impl std::fmt::Display for FrameRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.start == 0 {
            write!(f, "{}", self.end)
        } else {
            write!(f, "{}..{}", self.start, self.end)
        }
    }
}

/// Parses `5`, `5:1` or `2.5:1` into KT (with KI = 1).
pub fn parse_ratio(s: &str) -> Result<f32, String> {
    let (kt, ki) = s.split_once(':').unwrap_or((s, "1"));
    let p = |x: &str| x.trim().parse::<f32>().ok().filter(|v| v.is_finite() && *v > 0.0);
    match (p(kt), p(ki)) {
        (Some(a), Some(b)) => Ok(a / b),
        _ => Err(format!("--kt-ki {s:?}: expected a positive ratio such as 5:1")),
    }
}

fn gpu_backend() -> anyhow::Result<GpuBackend> {
    Ok(GpuBackend::new(GpuContext::new()?)?)
}

/// The steps of `hart render`: check the arguments and load the scene, open the backends,
/// render the frames, report them.
pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let interrupt = Interrupt::install()?;
    let job = match Job::check(&a) {
        Ok(j) => j,
        Err(e) => return Ok(crate::usage_error(e)),
    };
    let (mut backend, mut other) = match open_backends(&a, &job.settings)? {
        Ok(b) => b,
        Err(e) => return Ok(crate::usage_error(e)),
    };
    eprintln!(
        "hart render: {} ({} triangles), {}x{}, depth {}, frames {}, kernel {:?}, on {}",
        job.scene.name,
        job.scene.triangle_count(),
        a.width,
        a.height,
        a.depth,
        a.frames,
        a.kernel,
        backend.label()
    );
    let config = stats_config(&a, &job, backend.label());
    let done = match &a.stats {
        Some(p) if a.resume => match Done::read(p, &config) {
            Ok(d) => d,
            Err(e) => return Ok(crate::usage_error(e)),
        },
        _ => Done::default(),
    };
    if done.frames.len() as u32 >= a.frames.len() {
        println!("nothing to resume: frames {} are done ({})", a.frames, a.out.display());
        return Ok(ExitCode::SUCCESS);
    }
    if a.resume {
        eprintln!("hart render: resuming at frame {}", a.frames.start + done.frames.len() as u32);
    }
    let Rendered { rows, diffs, summary, stopped } =
        render_frames(&a, &job, &mut backend, &mut other, &config, done, &interrupt)?;
    print_summary(&rows, &summary, a.kernel == KernelKind::Emulate, &diffs);
    println!("{}", memory_line(backend.as_ref()));
    if let Some(sig) = stopped {
        eprintln!("hart render: stopped by {}: {}", sig.name(), kept(&a, rows.len()));
        return Ok(sig.exit_code());
    }
    println!("wrote {} frames to {}", a.frames.len(), a.out.display());
    if let Some(p) = &a.stats {
        println!("wrote statistics to {}", p.display());
    }
    if diffs.iter().any(|d| d.0 * 1000 > job.settings.pixels()) {
        eprintln!("hart: the backends differ on more than 0.1% of the pixels of some frame");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// What a stopped render kept: its finished frames (each with its PNG and, with `--stats`, its
/// record) and how to go on.
fn kept(a: &Args, frames: usize) -> String {
    let first = a.frames.start;
    let frames = frames as u32;
    let what = match frames {
        0 => "no frame finished".to_string(),
        1 => format!("frame {first} is whole in {}", a.out.display()),
        _ => format!("frames {first} to {} are whole in {}", first + frames - 1, a.out.display()),
    };
    match &a.stats {
        Some(p) => format!("{what}, their statistics in {}; the same command with --resume continues", p.display()),
        None => format!("{what} (without --stats, --resume cannot continue: the whole range renders again)"),
    }
}

/// The frames a render made: their statistics (the resumed ones' first), this run's
/// cross-check differences, the summary, and the signal that stopped it early, if one did.
struct Rendered {
    rows: Vec<FrameStats>,
    diffs: Vec<(usize, u8)>,
    summary: StatsSummary,
    stopped: Option<Signal>,
}

/// A render's checked settings and its loaded scene.
struct Job {
    kt: f32,
    settings: RenderSettings,
    scene: Scene,
}

impl Job {
    /// Checks every argument, loads the scene and prepares the output folders; an error is the
    /// usage message.
    fn check(a: &Args) -> Result<Job, String> {
        let kt = parse_ratio(&a.kt_ki)?;
        let settings = RenderSettings {
            width: a.width,
            height: a.height,
            depth: a.depth,
            tni: TniConfig { stack_size: a.stack, prim_aabb: !a.no_prim_aabb, ist: a.ist },
            kernel: a.kernel,
            unit: UnitConfig { units: a.units, ..Default::default() },
            forced: a.force_reflection,
            counters: a.kernel == KernelKind::Emulate || a.stats.is_some(),
            offset: a.offset,
            normals: a.normals,
            tile_rays: a.tile_rays,
        };
        settings.validate().map_err(|e| e.to_string())?;
        if a.timing.is_some() && a.kernel != KernelKind::Emulate {
            return Err("--timing needs --kernel emulate: it times the emulated units' counters".into());
        }
        if a.rebuild_ratio.is_nan() || a.rebuild_ratio < 1.0 {
            return Err(format!("--rebuild-ratio {} must be at least 1", a.rebuild_ratio));
        }
        let scene = scene::spec::load_with(&a.scene, a.animation.as_deref()).map_err(|e| e.to_string())?;
        let scene = if a.ground { scene.with_ground() } else { scene };
        output::prepare_dir(&a.out).map_err(|e| e.to_string())?;
        if let Some(p) = &a.stats {
            let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
            output::prepare_dir(dir).map_err(|e| e.to_string())?;
        }
        Ok(Job { kt, settings, scene })
    }
}

/// The backend that renders, and with `--cross-check` the other one. The outer error is a
/// failure (a kernel that does not build); the inner one a usage message (an adapter whose
/// bindings hold less than a tile).
#[allow(clippy::type_complexity)]
fn open_backends(
    a: &Args,
    settings: &RenderSettings,
) -> anyhow::Result<Result<(Box<dyn Backend>, Option<Box<dyn Backend>>), String>> {
    let gpu = match a.backend {
        BackendKind::Cpu => None,
        BackendKind::Gpu => Some(gpu_backend()?),
        // Only a missing (or refused) adapter falls back; a kernel that fails to build is an
        // error.
        BackendKind::Auto => match GpuContext::new() {
            Ok(ctx) if ctx.summary.is_software() => {
                let p = crate::probe::run(&ctx, settings)?;
                let (cpu, gpu) = (p.cpu_mrays, p.gpu_mrays);
                let why = format!(
                    "a start-up probe traced {cpu:.1} Mrays/s on the CPU ({} threads) and {gpu:.1} on {}",
                    rayon::current_num_threads(),
                    ctx.summary.name
                );
                if p.cpu_is_faster() {
                    eprintln!("hart: backend cpu: {why}; --backend gpu forces the GPU");
                    None
                } else {
                    eprintln!("hart: backend gpu: {why}");
                    Some(GpuBackend::new(ctx)?)
                }
            }
            Ok(ctx) => {
                eprintln!("hart: backend gpu: {}", ctx.summary.name);
                Some(GpuBackend::new(ctx)?)
            }
            Err(e) => {
                // The error says what to install.
                eprintln!("hart: backend cpu: {e:#}");
                None
            }
        },
    };
    if let Some(Err(e)) = gpu.as_ref().map(|b| b.check_tiles(settings)) {
        return Ok(Err(e.to_string()));
    }
    let is_gpu = gpu.is_some();
    let backend: Box<dyn Backend> = match gpu {
        Some(b) => Box::new(b),
        None => Box::new(CpuBackend),
    };
    let other: Option<Box<dyn Backend>> = if !a.cross_check {
        None
    } else if is_gpu {
        Some(Box::new(CpuBackend))
    } else {
        Some(Box::new(gpu_backend()?))
    };
    Ok(Ok((backend, other)))
}

/// The frames a killed render finished, from its `--stats` file, and the time they took.
#[derive(Default)]
struct Done {
    frames: Vec<FrameStats>,
    wall_s: f64,
}

impl Done {
    /// Reads a `--stats` file to resume: its settings must equal `config`, its frames must be
    /// the range's first ones in order.
    fn read(p: &std::path::Path, config: &StatsConfig) -> Result<Done, String> {
        let what = p.display();
        let old = StatsRecord::read(p).map_err(|e| format!("--resume: {e}"))?;
        if old.config != *config {
            let fields = old.config_differences(config);
            return Err(format!("--resume: {what} was made with other settings: {}", fields.join("; ")));
        }
        let first = config.first_frame;
        if let Some((i, f)) = old.frames.iter().enumerate().find(|(i, f)| f.frame != first + *i as u32) {
            return Err(format!("--resume: {what}: record {i} is of frame {}, not {}", f.frame, first + i as u32));
        }
        Ok(Done { frames: old.frames, wall_s: old.wall_s })
    }
}

/// Renders the frames from the first one not `done` (rebuilds as the policy says, the frame,
/// the cross-check), writes each frame's PNG and then, with `--stats`, the statistics of every
/// frame so far, until the last frame or a stopping signal. A file that cannot be written (a
/// full disk) is an error: the frames before it are kept, each with its PNG and record.
/// What one turn of the frame loop needs besides the loop, the backend and the scheduler.
struct Turn<'a> {
    a: &'a Args,
    job: &'a Job,
    src: &'a FrameSource<'a>,
    upcoming: &'a [u32],
    pb: &'a ProgressBar,
}

impl Turn<'_> {
    /// The turn's frame (`upcoming[0]`) and the messages it adds. Under `--backend auto` a
    /// device fault moves the render onto the CPU backend (the loop dropped the frames it had
    /// staged on the lost device), which a message says; `gpu` stops, keeping the finished frames.
    fn next(
        &self,
        frames: &mut FrameLoop,
        backend: &mut Box<dyn Backend>,
        sched: &mut Scheduler,
        hook: &mut StageHook,
    ) -> anyhow::Result<(hart::render::pipeline::Rendered, Vec<String>)> {
        let (a, s) = (self.a, &self.job.settings);
        match frames.next(backend.as_mut(), sched, self.src, s, self.upcoming, None, hook) {
            Ok(r) => Ok((r, Vec::new())),
            Err(e) if a.backend == BackendKind::Auto && is_device_fault(&e.error) => {
                let m = format!("frame {}: {:#}; continuing on the CPU backend", e.frame, e.error);
                self.pb.suspend(|| eprintln!("hart: {m}"));
                *backend = Box::new(CpuBackend);
                let r = frames
                    .next(backend.as_mut(), sched, self.src, s, self.upcoming, None, hook)
                    .map_err(|e| e.error)?;
                Ok((r, vec![m]))
            }
            Err(e) => Err(e.error.context(format!(
                "frame {}: the frame's GTU, tracing and shading on {} ({} frames finished{})",
                e.frame,
                backend.label(),
                e.frame - a.frames.start,
                if a.stats.is_some() { ", their statistics written" } else { "" }
            ))),
        }
    }
}

fn render_frames(
    a: &Args,
    job: &Job,
    backend: &mut Box<dyn Backend>,
    other: &mut Option<Box<dyn Backend>>,
    config: &StatsConfig,
    done: Done,
    interrupt: &Interrupt,
) -> anyhow::Result<Rendered> {
    let s = &job.scene;
    let tables = shade_materials(s);
    let start = a.frames.start + done.frames.len() as u32;
    let mut sched = scheduler_at(a, job, start);
    let pb = ProgressBar::new(a.frames.len() as u64);
    pb.set_style(ProgressStyle::with_template("{bar:30} frame {pos}/{len} {msg} [{elapsed} < {eta}]").unwrap());
    pb.set_position((start - a.frames.start) as u64);
    let mut rows = done.frames;
    let mut diffs = Vec::new();
    // Fault injection for the tests (tests/device_fault.rs, tests/interrupts.rs).
    let (lose_at, fail_alloc_at) = (fault_at("HART_LOSE_DEVICE_AT_FRAME"), fault_at("HART_FAIL_ALLOCATION_AT_FRAME"));
    let (stall_at, fail_write_at) = (fault_at("HART_STALL_AT_FRAME"), fault_at("HART_FAIL_WRITE_AT_FRAME"));
    let mut memory_log = match &a.memory_log {
        Some(p) => Some(crate::memory::MemoryLog::open(p, a.resume)?),
        None => None,
    };
    let mut stopped = None;
    let t_run = Instant::now();
    // The wall time of the whole render, the killed runs' included.
    let wall_s = || done.wall_s + t_run.elapsed().as_secs_f64();
    let src = FrameSource { scene: s, tables: &tables, width: a.width, height: a.height, period_s: None };
    let mut frames = FrameLoop::new(a.pipeline);
    // `--timing`: HART's hardware file with the render's units.
    let timing_hw =
        hart::model::Hw { tni: hart::model::TniHw { units: a.units, ..Default::default() }, ..Default::default() };
    let mut hook = |stage: Stage, frame: u32, b: &mut dyn Backend| {
        // A device lost at the start of frame f's turn; an allocation that fails in frame f's GTU.
        if stage == Stage::Tni && lose_at == Some(frame) {
            b.lose_device();
        }
        if stage == Stage::Gtu && fail_alloc_at == Some(frame) {
            b.fail_next_allocation();
        }
    };
    let mut t0 = Instant::now();
    for f in start..a.frames.end {
        if stall_at == Some(f) {
            crate::interrupt::stall(interrupt);
        }
        if let Some(sig) = interrupt.stopped() {
            stopped = Some(sig);
            break;
        }
        let upcoming: Vec<u32> = (f..a.frames.end.min(f + 3)).collect();
        let turn = Turn { a, job, src: &src, upcoming: &upcoming, pb: &pb };
        let (r, messages) = turn.next(&mut frames, backend, &mut sched, &mut hook)?;
        let (plan, img) = (&r.planned.plan, &r.image);
        for m in &plan.messages {
            pb.suspend(|| eprintln!("hart: {m}"));
        }
        let diff = match other.as_mut() {
            Some(o) => Some(pixel_differences(img, &o.render(&r.planned.input(&src, None), &job.settings)?)),
            None => None,
        };
        diffs.extend(diff);
        let written = match fail_write_at == Some(f) {
            true => Err(format!(
                "cannot write {}: {} (HART_FAIL_WRITE_AT_FRAME)",
                output::png_path(&a.out, f).display(),
                no_space()
            )),
            false => output::write_png(&a.out, f, img),
        };
        if let Err(e) = written {
            pb.finish_and_clear();
            anyhow::bail!("{e}; {}", kept(a, rows.len()));
        }
        // A frame's time: from the previous frame's end to its own (pipelined, its GTU ran
        // during the previous frame's turn).
        let frame_ms = t0.elapsed().as_secs_f64() * 1e3;
        t0 = Instant::now();
        let mut row = FrameStats::of(f, r.planned.time, plan, img, frame_ms, diff);
        row.tree_slot = r.slot;
        row.messages.extend(messages);
        if let Some(t) = a.timing {
            let input = r.planned.input(&src, None);
            let (timing, differs) = hart::measure::tables::frame_timing(s, &input, &job.settings, img, &timing_hw, t)
                .map_err(anyhow::Error::msg)?;
            row.messages.extend(differs);
            row.timing = Some(timing);
        }
        rows.push(row);
        if let Some(p) = &a.stats {
            // After the frame's PNG: a frame with a record always has its picture.
            let summary = StatsSummary::of(&rows, wall_s());
            if let Err(e) = (StatsFile { config, summary: &summary, frames: &rows }).write(p) {
                // The file still holds the frames before this one: their PNGs are what is kept.
                let _ = std::fs::remove_file(output::png_path(&a.out, f));
                pb.finish_and_clear();
                anyhow::bail!("{e}; {}", kept(a, rows.len() - 1));
            }
        }
        if let Some(log) = &mut memory_log {
            log.frame(f, backend.as_ref())?;
        }
        pb.set_message(format!("{:.0} ms", frame_ms));
        pb.inc(1);
        // A signal during the last frame stops nothing: every frame is done.
        if let Some(sig) = interrupt.stopped().filter(|_| f + 1 < a.frames.end) {
            stopped = Some(sig);
            break;
        }
    }
    pb.finish_and_clear();
    let summary = StatsSummary::of(&rows, wall_s());
    Ok(Rendered { rows, diffs, summary, stopped })
}

/// The frame scheduler in its state at frame `start`: the frames before it scheduled again,
/// without rendering, so that a range or a resumed render rebuilds where a whole render does
/// (an async builder's timing is not reproducible, so it starts afresh).
fn scheduler_at(a: &Args, job: &Job, start: u32) -> Scheduler {
    let s = &job.scene;
    let params = BuildParams { parallel: true, prim_aabb: !a.no_prim_aabb, ..BuildParams::ratio(job.kt) };
    let mut sched = Scheduler::new(SchedulerConfig { policy: a.rebuild, params, heuristic_ratio: a.rebuild_ratio });
    if a.rebuild != Rebuild::Async {
        for f in 0..start {
            let time = frame_time(f);
            sched.frame(f, &s.triangles_at(time), &s.signature(time));
        }
    }
    sched
}

/// The error a full disk gives (`HART_FAIL_WRITE_AT_FRAME` fakes one).
fn no_space() -> std::io::Error {
    #[cfg(unix)]
    return std::io::Error::from_raw_os_error(libc::ENOSPC);
    #[cfg(not(unix))]
    return std::io::Error::from(std::io::ErrorKind::StorageFull);
}

/// The memory a render took: the backend's device buffers, and the process's peak resident
/// memory (Linux; on a software adapter the device buffers are part of it).
fn memory_line(backend: &dyn Backend) -> String {
    let text = hart::gpu::pages::size_text;
    let mut parts = Vec::new();
    if let Some((scene, rays)) = backend.device_bytes() {
        parts.push(format!(
            "device buffers {} (scene {}, rays and image {})",
            text(scene + rays),
            text(scene),
            text(rays)
        ));
    }
    if let Some(peak) = crate::memory::status_bytes("VmHWM:") {
        parts.push(format!("peak resident memory {}", text(peak)));
    }
    if parts.is_empty() {
        "Memory: not known on this system.".into()
    } else {
        format!("Memory: {}.", parts.join("; "))
    }
}

/// Whether a backend's error is a fault of its device (lost, or out of memory), which `auto`
/// survives on the CPU; other errors (a kernel's validation) are bugs, reported as such.
fn is_device_fault(e: &anyhow::Error) -> bool {
    use hart::gpu::GpuError;
    matches!(e.downcast_ref::<GpuError>(), Some(GpuError::DeviceLost { .. } | GpuError::OutOfMemory { .. }))
}

/// The `config` section of the `--stats` file: every setting the frames were made with.
fn stats_config(a: &Args, job: &Job, backend: String) -> StatsConfig {
    StatsConfig {
        scene: job.scene.name.clone(),
        triangles: job.scene.triangle_count(),
        first_frame: a.frames.start,
        frames: a.frames.len(),
        fps: FPS,
        width: a.width,
        height: a.height,
        depth: a.depth,
        kt_ki: job.kt,
        prim_aabb: !a.no_prim_aabb,
        stack: a.stack,
        ist: a.ist,
        offset: a.offset,
        rebuild: a.rebuild,
        rebuild_ratio: a.rebuild_ratio,
        kernel: a.kernel,
        backend,
        force_reflection: a.force_reflection,
        units: a.units,
        ground: a.ground,
        normals: a.normals,
        pipeline: a.pipeline,
        tile_rays: job.settings.tile_rays,
        timing: a.timing.map(|t| t.name().to_string()),
    }
}

fn print_summary(rows: &[FrameStats], m: &StatsSummary, emulate: bool, diffs: &[(usize, u8)]) {
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
    print!("{:>5} {:>10} {:>8} {:>8}", "frame", "rays", "TRV/ray", "IST/ray");
    if emulate {
        print!(" {:>6} {:>6} {:>6}", "L1", "L2", "IST");
    }
    println!(
        " {:>5} {:>9} {:>8} {:>9} {:>9} {:>9} {:>7}",
        "age", "rebuild", "gtu", "trace", "shade", "frame ms", "fps"
    );
    let line =
        |label: String, rays: f64, trv: Option<f64>, ist: Option<f64>, hr: Option<[f64; 3]>, ms: [f64; 5], age: f64| {
            print!("{label:>5} {rays:>10.0} {:>8} {:>8}", opt(trv, 2), opt(ist, 2));
            if emulate {
                let h = |i: usize| hr.map_or("-".into(), |h| format!("{:.1}%", h[i] * 100.0));
                print!(" {:>6} {:>6} {:>6}", h(0), h(1), h(2));
            }
            println!(
                " {age:>5.1} {:>9.1} {:>8.1} {:>9.1} {:>9.1} {:>9.1} {:>7.2}",
                ms[0],
                ms[1],
                ms[2],
                ms[3],
                ms[4],
                1e3 / ms[4]
            );
        };
    for r in rows {
        let age = r.bvh_age_frames as f64;
        line(
            r.frame.to_string(),
            r.rays as f64,
            r.trv_steps_per_ray,
            r.ist_steps_per_ray,
            r.hit_rates(),
            r.stage_ms(),
            age,
        );
    }
    let age = rows.iter().map(|r| r.bvh_age_frames as f64).sum::<f64>() / rows.len().max(1) as f64;
    line("mean".into(), m.rays_per_frame, m.trv_steps_per_ray, m.ist_steps_per_ray, m.hit_rates(), m.stage_ms(), age);
    if emulate {
        println!("By ray type, all frames (the emulated units' caches):");
        crate::tables_print::print_by_ray(
            &hart::render::ray_types::by_ray_type(rows.iter().flat_map(|r| &r.waves)),
            "  ",
        );
    }
    print_timing(rows);
    println!(
        "{} frames in {:.1} s. Skipped: {} shadow rays facing away from the light, {} without a light, \
         {} of zero weight; {} reflection rays from non-reflective surfaces, {} at the depth limit.",
        m.frames,
        m.wall_s,
        m.skipped.shadow_facing,
        m.skipped.shadow_no_light,
        m.skipped.shadow_zero_weight,
        m.skipped.reflection_not_reflective,
        m.skipped.reflection_depth
    );
    if rows.first().is_some_and(|r| r.trv_steps_per_ray.is_none()) {
        println!("Counters off (kernel fast without --stats): TRV/IST steps not counted.");
    }
    if !diffs.is_empty() {
        let total: usize = diffs.iter().map(|d| d.0).sum();
        let max = diffs.iter().map(|d| d.1).max().unwrap_or(0);
        println!(
            "Cross-check against the other backend: {total} pixels differ over {} frames (largest channel difference {max})",
            diffs.len()
        );
    }
}

/// `--timing`: the frames' rate on the hardware (frames over their summed times), the units'
/// busy shares and the TRV pipelines' idle causes, weighted by each frame's T&I cycles.
fn print_timing(rows: &[FrameStats]) {
    let timed: Vec<&hart::render::stats::FrameTiming> = rows.iter().filter_map(|r| r.timing.as_ref()).collect();
    let Some(first) = timed.first() else { return };
    let n = timed.len() as f64;
    let fps = n / timed.iter().map(|t| 1.0 / t.fps).sum::<f64>();
    let cycles: f64 = timed.iter().map(|t| t.tni_cycles).sum();
    let weighted = |x: &dyn Fn(&hart::render::stats::FrameTiming) -> f64| {
        timed.iter().map(|t| x(t) * t.tni_cycles).sum::<f64>() / cycles.max(1.0)
    };
    let (trv, ist) = (weighted(&|t| t.trv_utilisation), weighted(&|t| t.ist_utilisation));
    let gtu_bound = timed.iter().filter(|t| t.bottleneck == "gtu").count();
    print!(
        "On the hardware ({}): {fps:.0} FPS, T&I {:.2} Mcycles a frame ({gtu_bound} of {} frames GTU-bound), TRV/IST busy {:.0}/{:.0}%",
        first.timing,
        cycles / n / 1e6,
        timed.len(),
        trv * 100.0,
        ist * 100.0
    );
    // Every frame lists the same causes in the same order (`TrvStalls::named`).
    let mut idle: Vec<(String, f64)> = first
        .trv_stall_shares
        .iter()
        .enumerate()
        .map(|(i, (name, _))| (name.clone(), weighted(&|t| t.trv_stall_shares[i].1)))
        .filter(|(_, x)| *x >= 0.005)
        .collect();
    idle.sort_by(|a, b| b.1.total_cmp(&a.1));
    let idle: Vec<String> = idle.iter().map(|(name, x)| format!("{name} {:.0}%", x * 100.0)).collect();
    if !idle.is_empty() {
        print!("; TRV idle: {}", idle.join(", "));
    }
    println!();
}
