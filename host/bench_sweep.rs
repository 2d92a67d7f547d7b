//! `hart bench` (issue 7): run time against error. Each configuration renders the same frames
//! of one scene on the GPU backend, timed by stage, and its last frame is measured against the
//! f64 watertight oracle: the primary rays' hits (`accuracy::hit_accuracy`) and the image
//! against an oracle-shaded reference (`accuracy::image_error`). The sweep varies one setting
//! at a time around HART's configuration (5:1, primAABB tests, stack 8, async rebuilds, Wald's
//! IST, the robust offset). Output: a table, the Pareto front of frame time against image
//! error, `bench.csv`, `bench.png` (`plot`) and, with `--json`, the rows on stdout.

use hart::accuracy::{hit_accuracy, image_error, HitAccuracy, ImageError, OracleBackend};
use hart::bvh::BuildParams;
use hart::frame::{Rebuild, Scheduler, SchedulerConfig};
use hart::golden::raygen::Offset;
use hart::golden::{gtu, tni, Ist, RayKind, TniConfig, Tree};
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::render::pipeline::{FrameLoop, FrameSource};
use hart::render::{output, shade_materials, Backend, RenderSettings};
use hart::scene::{self, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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

/// One point of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Config {
    pub kt_ki: f32,
    pub prim_aabb: bool,
    pub stack: usize,
    pub rebuild: Rebuild,
    pub ist: Ist,
    pub offset: Offset,
}

impl Config {
    const HART: Config = Config {
        kt_ki: 5.0,
        prim_aabb: true,
        stack: 8,
        rebuild: Rebuild::Async,
        ist: Ist::Wald,
        offset: Offset::Robust,
    };

    /// What differs from HART's configuration, for tables and plot labels.
    pub fn label(&self) -> String {
        let h = Config { ist: self.ist, ..Config::HART };
        let mut parts = Vec::new();
        if self.kt_ki != h.kt_ki {
            parts.push(format!("KT:KI {}", self.kt_ki));
        }
        if !self.prim_aabb {
            parts.push("no primAABB".into());
        }
        if self.stack != h.stack {
            parts.push(format!("stack {}", self.stack));
        }
        if self.rebuild != h.rebuild {
            parts.push(self.rebuild.name().to_string());
        }
        if self.offset != h.offset {
            parts.push(format!("offset {}", self.offset.name()));
        }
        let base = if parts.is_empty() { "HART".to_string() } else { parts.join(", ") };
        format!("{base} ({})", self.ist.name())
    }
}

/// The configurations: HART's, then each axis of issue 7 varied alone (KT:KI 1, 2, 5, 10;
/// primAABB on/off; stack 0, 1, 2, 4, 8; the four rebuild policies; both ISTs; both offsets).
pub fn sweep(ist: Option<Ist>) -> Vec<Config> {
    let ists: Vec<Ist> = ist.map_or(vec![Ist::Wald, Ist::Watertight], |i| vec![i]);
    let mut v = Vec::new();
    for &ist in &ists {
        let h = Config { ist, ..Config::HART };
        v.push(h);
        if ist != ists[0] {
            continue; // the second IST: HART's configuration only (the IST axis)
        }
        v.extend([1.0, 2.0, 10.0].map(|kt_ki| Config { kt_ki, ..h }));
        v.push(Config { prim_aabb: false, ..h });
        v.extend([0, 1, 2, 4].map(|stack| Config { stack, ..h }));
        v.extend([Rebuild::Sync, Rebuild::Refit, Rebuild::Heuristic].map(|rebuild| Config { rebuild, ..h }));
        v.push(Config { offset: Offset::Epsilon, ..h });
    }
    v
}

/// Every combination of the axes instead (640 configurations, 320 with `--ist`): for long runs at
/// a small size.
pub fn full_sweep(ist: Option<Ist>) -> Vec<Config> {
    let ists: Vec<Ist> = ist.map_or(vec![Ist::Wald, Ist::Watertight], |i| vec![i]);
    let mut v = Vec::new();
    for kt_ki in [1.0, 2.0, 5.0, 10.0] {
        for prim_aabb in [true, false] {
            for stack in [0, 1, 2, 4, 8] {
                for rebuild in [Rebuild::Sync, Rebuild::Async, Rebuild::Refit, Rebuild::Heuristic] {
                    for &ist in &ists {
                        for offset in [Offset::Robust, Offset::Epsilon] {
                            v.push(Config { kt_ki, prim_aabb, stack, rebuild, ist, offset });
                        }
                    }
                }
            }
        }
    }
    v
}

/// One configuration's result.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    pub config: Config,
    pub label: String,
    /// Medians over the timed frames, in ms: the whole frame on the host, and its stages. `build_ms`
    /// is the rebuild time inside the frame (`sync`); `worker_build_ms` that of the builds that
    /// arrived from the builder thread (`async`, `heuristic`), which the frame does not wait for.
    pub frame_ms: f64,
    pub build_ms: f64,
    pub worker_build_ms: f64,
    pub gtu_ms: f64,
    pub trace_ms: f64,
    pub shade_ms: f64,
    /// Primary rays of the last frame (golden model, which equals the GPU kernels).
    pub trv_per_ray: f64,
    pub ist_per_ray: f64,
    pub hit_miss: u64,
    pub id_mismatch: u64,
    pub id_mismatch_off_edge: u64,
    pub t_rel_err_max: f64,
    pub t_rel_err_p99: f64,
    /// The last frame against the oracle's image (8-bit sRGB). PSNR is `null` when equal.
    pub rmse: f64,
    pub psnr: Option<f64>,
    pub differing_pixels: u64,
    /// HART's estimated time for the last frame (`hart::model` on the golden model's emulated
    /// unit, caches included, with `hw/hart.toml`'s defaults) and its bottleneck.
    pub hw_frame_ms: f64,
    pub hw_bottleneck: String,
    /// On the Pareto front of frame time (this adapter's) against image error.
    pub pareto: bool,
    /// On the Pareto front of HART's estimated frame time against image error.
    pub pareto_hw: bool,
}

/// Which of the points no other point beats in both coordinates (smaller is better).
pub fn pareto(pts: &[(f64, f64)]) -> Vec<bool> {
    pts.iter()
        .enumerate()
        .map(|(i, &(t, e))| {
            !pts.iter().enumerate().any(|(j, &(t2, e2))| j != i && t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

/// Marks the Pareto fronts of image error against this adapter's frame time and HART's.
pub fn mark_pareto(rows: &mut [Row]) {
    let front = pareto(&rows.iter().map(|r| (r.frame_ms, r.rmse)).collect::<Vec<_>>());
    let front_hw = pareto(&rows.iter().map(|r| (r.hw_frame_ms, r.rmse)).collect::<Vec<_>>());
    for ((r, f), h) in rows.iter_mut().zip(front).zip(front_hw) {
        r.pareto = f;
        r.pareto_hw = h;
    }
}

/// What `measure` found: the median stage times (frame, inline build, GTU, trace, shade, worker
/// build; ms), HART's estimate of the last frame, its accuracy against the oracle and its
/// primary rays' steps.
pub(crate) struct Measured {
    pub ms: [f64; 6],
    pub hw: hart::model::timing::FrameEstimate,
    pub acc: HitAccuracy,
    pub img: ImageError,
    pub trv: f64,
    pub ist: f64,
}

fn settings(a: &Args, c: &Config) -> RenderSettings {
    RenderSettings {
        width: a.width,
        height: a.height,
        depth: a.depth,
        tni: TniConfig { stack_size: c.stack, prim_aabb: c.prim_aabb, ist: c.ist },
        kernel: KernelKind::Fast,
        unit: Default::default(),
        forced: false,
        counters: false,
        offset: c.offset,
        normals: hart::render::Normals::Flat,
        tile_rays: hart::render::MAX_TILE_RAYS,
    }
}

/// Renders `a.frames` frames with configuration `c` on `backend` and measures the last one.
pub(crate) fn measure(
    a: &Args,
    s: &Scene,
    c: &Config,
    backend: &mut dyn Backend,
    reference: &mut Option<hart::render::FrameImage>,
) -> anyhow::Result<Measured> {
    let st = settings(a, c);
    let params = BuildParams { parallel: true, prim_aabb: c.prim_aabb, ..BuildParams::ratio(c.kt_ki) };
    let mut sched = Scheduler::new(SchedulerConfig { policy: c.rebuild, params, heuristic_ratio: 1.2 });
    let tables = shade_materials(s);
    let mut timed: Vec<[f64; 6]> = Vec::new();
    let mut last = None;
    let src = FrameSource { scene: s, tables: &tables, width: a.width, height: a.height, period_s: None };
    let mut frames = FrameLoop::new(a.pipeline);
    let mut t0 = Instant::now();
    for f in 0..a.frames {
        let upcoming: Vec<u32> = (f..a.frames.min(f + 3)).collect();
        let r = frames
            .next(backend, &mut sched, &src, &st, &upcoming, None, &mut |_, _, _| {})
            .map_err(|e| e.error.context(format!("frame {}", e.frame)))?;
        let (plan, img, tris) = (&r.planned.plan, &r.image, &r.planned.tris);
        let input = r.planned.input(&src, None);
        let frame_ms = t0.elapsed().as_secs_f64() * 1e3;
        t0 = Instant::now();
        if f > 0 {
            let (inline, worker) =
                if c.rebuild == Rebuild::Sync { (plan.rebuild_ms, 0.0) } else { (0.0, plan.rebuild_ms) };
            timed.push([frame_ms, inline, img.gtu.ms, img.trace_ms, img.shade_ms, worker]);
        }
        if f + 1 == a.frames {
            // The last frame: its tree on the CPU (the GPU GTU's twin), the primary rays through
            // it, and the reference image (made once: it depends on the frame, not the config).
            let mut bvh = (*plan.topology.bvh).clone();
            let (prims, accs) = gtu::update(&mut bvh, tris);
            let verts = gtu::verts_for(c.ist, tris, &bvh.perm, &accs);
            let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &verts };
            let rays = input.cam.rays();
            let traced: Vec<_> =
                rays.par_iter().map(|r| tni::trace(*r, RayKind::Closest, &tree, &st.tni, &mut ())).collect();
            let hits: Vec<_> = traced.iter().map(|t| t.0).collect();
            let acc = hit_accuracy(&rays, RayKind::Closest, &hits, &bvh.nodes, &bvh.perm, tris);
            let n = traced.len().max(1) as f64;
            let trv = traced.iter().map(|t| t.1.trv_steps as f64).sum::<f64>() / n;
            let ist = traced.iter().map(|t| t.1.ist_steps as f64).sum::<f64>() / n;
            if reference.is_none() {
                let ref_settings = settings(a, &Config::HART);
                *reference = Some(OracleBackend.render(&input, &ref_settings)?);
            }
            let img_err = image_error(img, reference.as_ref().expect("made above"));
            // HART's estimate: the frame again on the golden model's emulated unit (equal to
            // the emulate kernel, and faster here), through the timing model.
            let hw = hart::model::Hw::default();
            let em = RenderSettings { kernel: KernelKind::Emulate, counters: true, unit: hw.unit_config(), ..st };
            let counted = hart::render::cpu::CpuBackend.render(&input, &em)?;
            let g = hart::measure::tables::gtu_counters(s, &plan.topology.bvh, &hw);
            let est = hart::measure::tables::estimate(&hw, &counted, &g);
            last = Some((acc, img_err, trv, ist, est));
        }
    }
    let (acc, img, trv, ist, hw) = last.expect("at least one frame");
    // Medians: a software adapter's frame times have outliers several times the typical one.
    let column = |i: usize| median(timed.iter().map(|t| t[i]).collect());
    Ok(Measured { ms: std::array::from_fn(column), hw, acc, img, trv, ist })
}

/// The median of `v` (0 when empty).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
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
    let pb = ProgressBar::new(configs.len() as u64);
    pb.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed} < {eta}]").unwrap());
    let mut reference = None;
    let mut rows = Vec::new();
    for c in &configs {
        pb.set_message(c.label());
        let m = measure(&a, &s, c, &mut gpu, &mut reference)?;
        rows.push(Row {
            config: *c,
            label: c.label(),
            frame_ms: m.ms[0],
            build_ms: m.ms[1],
            worker_build_ms: m.ms[5],
            gtu_ms: m.ms[2],
            trace_ms: m.ms[3],
            shade_ms: m.ms[4],
            trv_per_ray: m.trv,
            ist_per_ray: m.ist,
            hit_miss: m.acc.hit_miss,
            id_mismatch: m.acc.id_mismatch,
            id_mismatch_off_edge: m.acc.id_mismatch_off_edge,
            t_rel_err_max: m.acc.t_rel_err_max,
            t_rel_err_p99: m.acc.t_rel_err_p99,
            rmse: m.img.rmse,
            psnr: m.img.psnr.is_finite().then_some(m.img.psnr),
            differing_pixels: m.img.differing_pixels,
            hw_frame_ms: 1e3 / m.hw.fps,
            hw_bottleneck: m.hw.bottleneck.to_string(),
            pareto: false,
            pareto_hw: false,
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    mark_pareto(&mut rows);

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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, e: f64) -> Row {
        Row {
            config: Config::HART,
            label: String::new(),
            frame_ms: t,
            build_ms: 0.0,
            worker_build_ms: 0.0,
            gtu_ms: 0.0,
            trace_ms: 0.0,
            shade_ms: 0.0,
            trv_per_ray: 0.0,
            ist_per_ray: 0.0,
            hit_miss: 0,
            id_mismatch: 0,
            id_mismatch_off_edge: 0,
            t_rel_err_max: 0.0,
            t_rel_err_p99: 0.0,
            rmse: e,
            psnr: None,
            differing_pixels: 0,
            hw_frame_ms: t,
            hw_bottleneck: String::new(),
            pareto: false,
            pareto_hw: false,
        }
    }

    #[test]
    fn the_pareto_front_keeps_only_unbeaten_rows() {
        let mut rows = vec![row(1.0, 5.0), row(2.0, 1.0), row(3.0, 1.0), row(2.0, 6.0), row(0.5, 9.0), row(2.0, 1.0)];
        mark_pareto(&mut rows);
        let front: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
        // (3, 1) is beaten by (2, 1) and (2, 6) by (1, 5); two equal rows do not beat each other.
        assert_eq!(front, [true, true, false, false, true, true]);
    }

    #[test]
    fn the_sweep_covers_every_axis_of_issue_7() {
        let all = sweep(None);
        let has = |f: &dyn Fn(&Config) -> bool| all.iter().any(f);
        for k in [1.0, 2.0, 5.0, 10.0] {
            assert!(has(&|c| c.kt_ki == k));
        }
        for s in [0, 1, 2, 4, 8] {
            assert!(has(&|c| c.stack == s));
        }
        for r in [Rebuild::Sync, Rebuild::Async, Rebuild::Refit, Rebuild::Heuristic] {
            assert!(has(&|c| c.rebuild == r));
        }
        assert!(has(&|c| !c.prim_aabb) && has(&|c| c.prim_aabb));
        assert!(has(&|c| c.ist == Ist::Watertight) && has(&|c| c.ist == Ist::Wald));
        assert!(has(&|c| c.offset == Offset::Epsilon) && has(&|c| c.offset == Offset::Robust));
        assert!(sweep(Some(Ist::Watertight)).iter().all(|c| c.ist == Ist::Watertight));
        let full = full_sweep(None);
        assert_eq!(full.len(), 4 * 2 * 5 * 4 * 2 * 2);
        assert!(all.iter().all(|c| full.contains(c)), "the one-axis sweep is part of the full one");
        let labels: std::collections::HashSet<String> = all.iter().map(Config::label).collect();
        assert_eq!(labels.len(), all.len(), "labels tell the configurations apart");
    }
}
