//! `hart bench`: run time against error (`hart::measure::bench`) on the GPU backend. Output: a
//! table, the Pareto front of frame time against image error, `bench.csv`, `bench.png` (`plot`)
//! and, with `--json`, the rows on stdout.

use hart::golden::Ist;
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::measure::bench::{bench, full_sweep, sweep, BenchSettings, Row};
use hart::render::output;
use hart::scene;
use std::path::PathBuf;
use std::process::ExitCode;

mod plot;

/// What `hart bench` without `--trace` was asked for (flags in `bench::Args`).
pub struct Args {
    pub scene: String,
    /// Where bench.csv and bench.png go.
    pub out: PathBuf,
    pub json: bool,
    pub width: u32,
    pub height: u32,
    /// Frames per configuration; the first (pipeline compilation) is not timed.
    pub frames: u32,
    pub depth: u32,
    /// One IST for every configuration (the sweep then leaves out its IST axis); both if `None`.
    pub ist: Option<Ist>,
    /// Moves the scene this far from the origin along (1, 1, 1).
    pub far: f32,
    /// Every combination of the axes, not one axis at a time.
    pub full: bool,
    /// The frame loop's tree pipeline (`render::pipeline`).
    pub pipeline: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    if a.frames < 2 || a.frames > 10_000 {
        return Ok(crate::usage_error("--frames must be 2..=10000 (the first frame is not timed)"));
    }
    if a.width == 0 || a.height == 0 || a.width > 8192 || a.height > 8192 || a.depth > 8 {
        return Ok(crate::usage_error("resolution must be 1..=8192 and --depth 0..=8"));
    }
    let s = match scene::spec::load(&a.scene).and_then(|s| {
        if a.far != 0.0 {
            s.translated(glam::Vec3::splat(a.far))
        } else {
            Ok(s)
        }
    }) {
        Ok(s) => s,
        Err(e) => return Ok(crate::usage_error(e)),
    };
    if let Err(e) = output::prepare_dir(&a.out) {
        return Ok(crate::usage_error(e));
    }
    let ctx = GpuContext::new()?;
    let adapter = ctx.summary.to_string();
    let mut gpu = GpuBackend::new(ctx)?;
    let configs = if a.full { full_sweep(a.ist) } else { sweep(a.ist) };
    eprintln!(
        "hart bench: {} ({} triangles), {}x{}, depth {}, {} frames per configuration, {} configurations, on {adapter}",
        s.name,
        s.triangle_count(),
        a.width,
        a.height,
        a.depth,
        a.frames,
        configs.len()
    );
    let b = BenchSettings { width: a.width, height: a.height, frames: a.frames, depth: a.depth, pipeline: a.pipeline };
    let rows = bench(&b, &s, &configs, &mut gpu, &mut crate::progress::Bar::new())?;

    let csv = to_csv(&rows)?;
    let png = plot::plot(&rows, &format!("{} {}x{}, {adapter}", s.name, a.width, a.height))
        .map_err(|e| anyhow::anyhow!("bench.png: {e}"))?;
    for (name, bytes) in [("bench.csv", &csv[..]), ("bench.png", &png[..])] {
        if let Err(e) = output::write_atomic(&a.out.join(name), bytes) {
            return Ok(crate::usage_error(e));
        }
    }
    if a.json {
        let v = SweepJson {
            adapter: &adapter,
            scene: &s.name,
            width: a.width,
            height: a.height,
            depth: a.depth,
            frames: a.frames,
            far: a.far,
            rows: &rows,
        };
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&rows);
        println!("wrote {} and {}", a.out.join("bench.csv").display(), a.out.join("bench.png").display());
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(rows: &[Row]) {
    let w = rows.iter().map(|r| r.label.len()).max().unwrap_or(0).max(13) + 2;
    println!(
        "{:<w$} {:>8} {:>8} {:>7} {:>7} {:>7} {:>8} {:>7} {:>7} {:>6} {:>7} {:>8} {:>9} {:>6} {:>6}",
        "configuration",
        "HART ms",
        "frame ms",
        "build",
        "worker",
        "gtu",
        "trace",
        "shade",
        "TRV/ray",
        "miss",
        "id diff",
        "off-edge",
        "t err max",
        "RMSE",
        "PSNR"
    );
    let line = |r: &Row| {
        println!(
            "{:<w$} {:>8.3} {:>8.1} {:>7.1} {:>7.1} {:>7.1} {:>8.1} {:>7.1} {:>7.2} {:>6} {:>7} {:>8} {:>9.1e} {:>6.3} {:>6}",
            format!("{}{}", if r.pareto { "* " } else { "  " }, r.label),
            r.hw_frame_ms,
            r.frame_ms,
            r.build_ms,
            r.worker_build_ms,
            r.gtu_ms,
            r.trace_ms,
            r.shade_ms,
            r.trv_per_ray,
            r.hit_miss,
            r.id_mismatch,
            r.id_mismatch_off_edge,
            r.t_rel_err_max,
            r.rmse,
            r.psnr.map_or("inf".into(), |p| format!("{p:.1}")),
        )
    };
    rows.iter().for_each(line);
    // A Pareto front's rows, fastest first.
    let front = |on: fn(&Row) -> bool, ms: fn(&Row) -> f64| {
        let mut f: Vec<&Row> = rows.iter().filter(|r| on(r)).collect();
        f.sort_by(|a, b| ms(a).total_cmp(&ms(b)));
        f
    };
    println!("\nPareto front (frame time against image RMSE; * above):");
    for r in front(|r| r.pareto, |r| r.frame_ms) {
        println!("  {:<w$} {:>8.1} ms  RMSE {:.3}", r.label, r.frame_ms, r.rmse);
    }
    println!("Pareto front of HART's estimated frame time (hw/hart.toml) against image RMSE:");
    for r in front(|r| r.pareto_hw, |r| r.hw_frame_ms) {
        println!("  {:<w$} {:>8.3} ms ({}-bound)  RMSE {:.3}", r.label, r.hw_frame_ms, r.hw_bottleneck, r.rmse);
    }
    println!(
        "Times: medians over the frames after the first, on this adapter (the emulator's speed, not HART's); \
         `build` is a rebuild inside the frame (sync), `worker` one on the builder thread that the frame did not wait for; \
         `HART ms` is the timing model's estimate for the hardware (last frame). \
         Errors: the last frame's primary rays and image against the f64 watertight oracle; `off-edge` counts \
         disagreements away from every edge."
    );
}

/// `hart bench --json` (the sweep).
#[derive(serde::Serialize)]
struct SweepJson<'a> {
    adapter: &'a str,
    scene: &'a str,
    width: u32,
    height: u32,
    depth: u32,
    frames: u32,
    far: f32,
    rows: &'a [Row],
}

/// One line of bench.csv: a `Row` with its configuration inlined (CSV has no nesting).
#[derive(serde::Serialize)]
struct CsvRow<'a> {
    label: &'a str,
    kt_ki: f32,
    prim_aabb: bool,
    stack: usize,
    rebuild: &'static str,
    ist: &'static str,
    offset: &'static str,
    hw_frame_ms: f64,
    hw_bottleneck: &'a str,
    frame_ms: f64,
    build_ms: f64,
    worker_build_ms: f64,
    gtu_ms: f64,
    trace_ms: f64,
    shade_ms: f64,
    trv_per_ray: f64,
    ist_per_ray: f64,
    hit_miss: u64,
    id_mismatch: u64,
    id_mismatch_off_edge: u64,
    t_rel_err_max: f64,
    t_rel_err_p99: f64,
    rmse: f64,
    /// Empty when the image equals the oracle's (infinite PSNR).
    psnr: Option<f64>,
    differing_pixels: u64,
    pareto: bool,
    pareto_hw: bool,
}

impl<'a> From<&'a Row> for CsvRow<'a> {
    fn from(r: &'a Row) -> Self {
        let c = &r.config;
        CsvRow {
            label: &r.label,
            kt_ki: c.kt_ki,
            prim_aabb: c.prim_aabb,
            stack: c.stack,
            rebuild: c.rebuild.name(),
            ist: c.ist.name(),
            offset: c.offset.name(),
            hw_frame_ms: r.hw_frame_ms,
            hw_bottleneck: &r.hw_bottleneck,
            frame_ms: r.frame_ms,
            build_ms: r.build_ms,
            worker_build_ms: r.worker_build_ms,
            gtu_ms: r.gtu_ms,
            trace_ms: r.trace_ms,
            shade_ms: r.shade_ms,
            trv_per_ray: r.trv_per_ray,
            ist_per_ray: r.ist_per_ray,
            hit_miss: r.hit_miss,
            id_mismatch: r.id_mismatch,
            id_mismatch_off_edge: r.id_mismatch_off_edge,
            t_rel_err_max: r.t_rel_err_max,
            t_rel_err_p99: r.t_rel_err_p99,
            rmse: r.rmse,
            psnr: r.psnr,
            differing_pixels: r.differing_pixels,
            pareto: r.pareto,
            pareto_hw: r.pareto_hw,
        }
    }
}

fn to_csv(rows: &[Row]) -> anyhow::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(CsvRow::from(r))?;
    }
    Ok(w.into_inner()?)
}
