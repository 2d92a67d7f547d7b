//! `hart bench`: without `--trace`, the time-against-error sweep (`bench_sweep`); with it,
//! traversal throughput (Mrays/s) of the `fast` and `emulate` kernels, of their twins on all
//! threads (the golden model's wave, and its emulated units: `golden-emulate`), of the
//! cycle-level simulation of the same units (`golden-cycle`, `hart::cycle`) and of the
//! `plain` yardstick (a textbook traversal on a 1:1 tree, `shaders/plain.wgsl`), per scene and
//! ray type, on the same rays in one run on one adapter.

use hart::gpu::GpuContext;
use hart::measure::trace::{TraceKernel, TraceRow, TraceSettings};
use hart::scene;
use std::process::ExitCode;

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
    let kernels: Vec<TraceKernel> = TraceKernel::ALL
        .into_iter()
        .filter(|k| a.kernels.is_empty() || a.kernels.iter().any(|n| n == k.name()))
        .collect();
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
    let hw = match a.hw.as_ref().map(|p| hart::model::Hw::load(p)).transpose() {
        Ok(hw) => hw.unwrap_or_default(),
        Err(e) => return Ok(crate::usage_error(e)),
    };
    let mut scenes = Vec::new();
    for name in &names {
        match scene::spec::load(name) {
            Ok(s) => scenes.push(s),
            Err(e) => return Ok(crate::usage_error(e)),
        }
    }
    let settings = TraceSettings { width, height, stack: a.stack, units: a.units, repeat: a.repeat, hw, kernels };
    let rows = hart::measure::trace::trace(&ctx, &scenes, &settings, &mut crate::progress::Bar::new())?;
    if a.json {
        let v = TraceJson { adapter: ctx.summary.to_string(), width, height, stack: a.stack, repeat: a.repeat, rows };
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_trace(&ctx, &rows, a.repeat);
    }
    Ok(ExitCode::SUCCESS)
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
