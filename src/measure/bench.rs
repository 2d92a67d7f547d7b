//! Run time against error (`hart bench`): each configuration renders the same frames of one
//! scene on a backend, timed by stage, and its last frame is measured against the f64
//! watertight oracle: the primary rays' hits (`accuracy::hit_accuracy`) and the image against
//! an oracle-shaded reference (`accuracy::image_error`), with HART's estimated time for it. The
//! sweep varies one setting at a time around HART's configuration (5:1, primAABB tests, stack
//! 8, async rebuilds, Wald's IST, the robust offset), or every combination.

use super::Progress;
use crate::accuracy::{hit_accuracy, image_error, HitAccuracy, ImageError, OracleBackend};
use crate::bvh::BuildParams;
use crate::frame::{Rebuild, Scheduler, SchedulerConfig};
use crate::golden::raygen::Offset;
use crate::golden::{gtu, tni, Ist, RayKind, TniConfig, Tree};
use crate::gpu::tni::KernelKind;
use crate::render::pipeline::{FrameLoop, FrameSource};
use crate::render::{shade_materials, Backend, RenderSettings};
use crate::scene::Scene;
use rayon::prelude::*;
use web_time::Instant;

/// What every configuration renders: the image, the frames (the first, which compiles the
/// pipelines, is not timed), the reflection depth and the frame loop's tree pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BenchSettings {
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub depth: u32,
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
    /// HART's configuration.
    pub const HART: Config = Config {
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

/// The configurations: HART's, then each axis varied alone (KT:KI 1, 2, 5, 10;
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
    /// HART's estimated time for the last frame (`crate::model` on the golden model's emulated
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
pub struct Measured {
    pub ms: [f64; 6],
    pub hw: crate::model::timing::FrameEstimate,
    pub acc: HitAccuracy,
    pub img: ImageError,
    pub trv: f64,
    pub ist: f64,
}

fn settings(a: &BenchSettings, c: &Config) -> RenderSettings {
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
        normals: crate::render::Normals::Flat,
        tile_rays: crate::render::MAX_TILE_RAYS,
    }
}

/// Renders `a.frames` frames with configuration `c` on `backend` and measures the last one.
pub fn measure(
    a: &BenchSettings,
    s: &Scene,
    c: &Config,
    backend: &mut dyn Backend,
    reference: &mut Option<crate::render::FrameImage>,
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
            let hw = crate::model::Hw::default();
            let em = RenderSettings { kernel: KernelKind::Emulate, counters: true, unit: hw.unit_config(), ..st };
            let counted = crate::render::cpu::CpuBackend.render(&input, &em)?;
            let g = super::tables::gtu_counters(s, &plan.topology.bvh, &hw);
            let est = super::tables::estimate(&hw, &counted, &g);
            last = Some((acc, img_err, trv, ist, est));
        }
    }
    let (acc, img, trv, ist, hw) = last.expect("at least one frame");
    // Medians: a software adapter's frame times have outliers several times the typical one.
    let column = |i: usize| median(timed.iter().map(|t| t[i]).collect());
    Ok(Measured { ms: std::array::from_fn(column), hw, acc, img, trv, ist })
}

/// The median of `v` (0 when empty).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Every configuration of `configs` on `backend` (`sweep` or `full_sweep`), its Pareto fronts
/// marked.
pub fn bench(
    a: &BenchSettings,
    s: &Scene,
    configs: &[Config],
    backend: &mut dyn Backend,
    progress: &mut dyn Progress,
) -> anyhow::Result<Vec<Row>> {
    progress.begin(configs.len() as u64);
    let mut reference = None;
    let mut rows = Vec::new();
    for c in configs {
        progress.step(&c.label());
        let m = measure(a, s, c, backend, &mut reference)?;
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
    }
    mark_pareto(&mut rows);
    Ok(rows)
}

/// What `fps` renders: the image, the reflection depth, the frames of a run (the first
/// [`WARM_UP`] not timed) and the runs of each setting (the fastest counts).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FpsSettings {
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub frames: u32,
    pub repeat: u32,
}

/// Frames at the start of a run that are not timed: the first compiles the kernels, and the
/// pipeline's first three frames give each tree slot its first, full GTU pass.
pub const WARM_UP: u32 = 3;

/// One scene with the pipeline off or on: the fastest of the repeats (by median frame time).
#[derive(Clone, serde::Serialize)]
pub struct FpsRow {
    pub scene: String,
    pub pipeline: bool,
    pub frames: u32,
    /// The median time from one frame's image to the next.
    pub frame_ms: f64,
    pub fps: f64,
    /// Medians of the frames' GTU stage and of their T&I stage (tracing and shading); pipelined,
    /// the GTU's is the time from its submit until the device was seen to finish it.
    pub gtu_ms: f64,
    pub tni_ms: f64,
}

/// One run of `a.frames` frames of `scene` through the frame loop.
fn run_once(backend: &mut dyn Backend, scene: &Scene, a: &FpsSettings, pipeline: bool) -> anyhow::Result<FpsRow> {
    let settings = RenderSettings::new(a.width, a.height, a.depth);
    let params = BuildParams { parallel: true, ..BuildParams::default() };
    // Refit only: the frames' work is the GTU's and the T&I's, not the builder thread's.
    let mut sched = Scheduler::new(SchedulerConfig { policy: Rebuild::Refit, params, heuristic_ratio: 1.2 });
    let tables = shade_materials(scene);
    let src = FrameSource { scene, tables: &tables, width: a.width, height: a.height, period_s: None };
    let mut frames = FrameLoop::new(pipeline);
    let (mut frame_ms, mut gtu_ms, mut tni_ms) = (Vec::new(), Vec::new(), Vec::new());
    let mut t0 = Instant::now();
    for f in 0..a.frames {
        let upcoming: Vec<u32> = (f..a.frames.min(f + 3)).collect();
        let r = frames
            .next(backend, &mut sched, &src, &settings, &upcoming, None, &mut |_, _, _| {})
            .map_err(|e| e.error.context(format!("{}: frame {}", scene.name, e.frame)))?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        t0 = Instant::now();
        if f >= WARM_UP {
            frame_ms.push(ms);
            gtu_ms.push(r.image.gtu.ms);
            tni_ms.push(r.image.trace_ms + r.image.shade_ms);
        }
    }
    let frame_ms = median(frame_ms);
    Ok(FpsRow {
        scene: scene.name.clone(),
        pipeline,
        frames: a.frames - WARM_UP,
        frame_ms,
        fps: 1e3 / frame_ms,
        gtu_ms: median(gtu_ms),
        tni_ms: median(tni_ms),
    })
}

/// Frames per second with the frame loop's tree pipeline off and on (paper Fig. 1,
/// `render::pipeline`), alternated so that a drift of the machine's speed falls on both: per
/// scene the off row, then the on row, each the fastest of `a.repeat` runs. The sequential
/// row's GTU and T&I times give the two bounds of the timing model's overlap assumption (a frame
/// costs max(GTU, T&I) when they overlap, their sum when they do not).
pub fn fps(
    a: &FpsSettings,
    scenes: &[Scene],
    backend: &mut dyn Backend,
    progress: &mut dyn Progress,
) -> anyhow::Result<Vec<FpsRow>> {
    progress.begin((scenes.len() as u32 * 2 * a.repeat) as u64);
    let mut rows: Vec<FpsRow> = Vec::new();
    for s in scenes {
        let mut best: [Option<FpsRow>; 2] = [None, None];
        for _ in 0..a.repeat {
            for (i, pipeline) in [false, true].into_iter().enumerate() {
                progress.step(&format!("{} pipeline {}", s.name, if pipeline { "on" } else { "off" }));
                let r = run_once(backend, s, a, pipeline)?;
                if best[i].as_ref().is_none_or(|b| r.frame_ms < b.frame_ms) {
                    best[i] = Some(r);
                }
            }
        }
        rows.extend(best.into_iter().flatten());
    }
    Ok(rows)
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
    fn the_sweep_covers_every_axis() {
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
