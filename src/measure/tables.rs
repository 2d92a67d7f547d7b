//! The paper's estimated-performance tables (Tables 4, 6, 7 and Fig. 9) from the emulator's
//! counters, timed by the cycle-level simulation (`crate::cycle`) or the timing model's bounds
//! (`crate::model::timing`). The counters come from the golden model of the emulated T&I units
//! (`golden::unit::emulate`), which the GPU `emulate` kernel equals exactly and which is the
//! faster of the two on a software adapter. `hart tables` prints these rows; a library user
//! gets them typed (`examples/table4.rs`).

use super::{Progress, Timing};
use crate::bvh::BuildParams;
use crate::cycle::{self, CycleConfig};
use crate::frame::{Rebuild, Scheduler, SchedulerConfig};
use crate::golden::anatomy::MissAnatomy;
use crate::golden::gtu::refit_lists;
use crate::golden::unit::{emulate, UnitConfig, UnitReport};
use crate::golden::{gtu, raygen::Pinhole, wavefront::trace_wave, Hit, Ray, RayKind, TniConfig, Tree};
use crate::gpu::tni::KernelKind;
use crate::model::timing::{self, GtuCounters, WaveCounters};
use crate::model::{workloads, Hw};
use crate::render::cpu::CpuBackend;
use crate::render::cpu::SHADE_CHUNK;
use crate::render::ray_types::{by_ray_type, RayTypeStats};
use crate::render::stats::FrameTiming;
use crate::render::{shade_materials, FrameInput, RenderSettings};
use crate::scene::Scene;
use glam::Vec3;

/// What Tables 4, 6, 7 and Fig. 9 are measured with, beside the scenes and the hardware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableSettings {
    /// The image size; `None` takes the table's (the paper's: 1920×1200 for Table 4 and Fig. 9,
    /// 1024×768 for Tables 6 and 7).
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Short-stack entries.
    pub stack: usize,
    /// Samples per pixel of Tables 6 and 7's ambient-occlusion and diffuse rays (paper: 32).
    pub spp: u32,
    /// Where the frame rates and utilisation come from.
    pub timing: Timing,
    /// The hardware came from a file: Tables 6 and 7 then take its memory channels as written,
    /// else they give the T&I units all eight (paper §4.4).
    pub hw_file: bool,
}

impl Default for TableSettings {
    fn default() -> Self {
        TableSettings { width: None, height: None, stack: 8, spp: 4, timing: Timing::Cycle, hw_file: false }
    }
}

impl TableSettings {
    /// The image size, with the table's default.
    pub fn size(&self, default: (u32, u32)) -> (u32, u32) {
        (self.width.unwrap_or(default.0), self.height.unwrap_or(default.1))
    }
}

/// Table 4 of the paper: (scene, depth, rays M, BV refit / L1 / L2 / IST hit %, TRV, IST steps,
/// MB per frame, FPS).
type PaperTable4Row = (&'static str, u32, f64, [f64; 4], f64, f64, f64, f64);
const PAPER_TABLE4: [PaperTable4Row; 8] = [
    ("cloth", 0, 3.0, [86.0, 97.0, 95.0, 98.0], 28.8, 1.3, 37.0, 402.0),
    ("cloth", 2, 3.9, [86.0, 95.0, 95.0, 97.0], 33.6, 1.4, 51.3, 264.0),
    ("fairy", 0, 4.6, [85.0, 98.0, 96.0, 99.0], 63.1, 4.3, 63.0, 109.0),
    ("fairy", 2, 11.9, [85.0, 96.0, 94.0, 98.0], 66.5, 5.6, 187.7, 36.0),
    ("dragon", 0, 2.6, [85.0, 98.0, 93.0, 95.0], 28.9, 0.5, 80.0, 312.0),
    ("dragon", 2, 3.3, [85.0, 93.0, 84.0, 85.0], 41.0, 0.8, 166.5, 212.0),
    ("lion", 0, 2.7, [85.0, 92.0, 97.0, 98.0], 54.2, 4.7, 763.3, 46.0),
    ("lion", 2, 3.6, [85.0, 88.0, 94.0, 96.0], 86.4, 8.1, 923.2, 46.0),
];

/// Table 6, Fairy (the one scene the paper and the built-ins share): (ray type, TRV/IST
/// utilisation %, L1/L2/IST hit %, TRV/IST steps, GB/s, Mrays/s).
type PaperTable6Row = (&'static str, [f64; 2], [f64; 3], [f64; 2], f64, f64);
const PAPER_TABLE6_FAIRY: [PaperTable6Row; 3] = [
    ("primary", [73.0, 72.0], [98.0, 93.0, 99.0], [89.7, 8.7], 2.7, 383.0),
    ("ao", [64.0, 80.0], [96.0, 97.0, 99.0], [45.0, 4.3], 2.6, 649.0),
    ("diffuse", [59.0, 81.0], [89.0, 91.0, 94.0], [69.8, 7.2], 21.9, 380.0),
];

/// Table 7, Fairy: (reuse, TRV/IST utilisation %, L1/L2 hit %, Mrays/s).
const PAPER_TABLE7_FAIRY: [(bool, [f64; 2], [f64; 2], f64); 2] =
    [(false, [55.0, 75.0], [87.0, 91.0], 349.0), (true, [59.0, 81.0], [89.0, 91.0], 380.0)];

/// A scene's frame on a tree built for it.
pub struct Frame {
    pub tris: Vec<[Vec3; 3]>,
    pub bvh: crate::bvh::Bvh,
    pub prims: Vec<crate::records::PrimAabb>,
    pub accs: Vec<crate::records::TriAccel>,
    pub topology: crate::frame::Topology,
    pub time: f32,
}

/// The frame at the middle of the animation, on HART's tree (5:1, primAABBs).
fn middle_frame(s: &Scene) -> Frame {
    frame_at(s, 0.5 * s.duration_s, BuildParams { parallel: true, ..BuildParams::default() })
}

/// The frame at `time`, on a tree built for it with `params`.
pub fn frame_at(s: &Scene, time: f32, params: BuildParams) -> Frame {
    let tris = s.triangles_at(time);
    let cfg = SchedulerConfig { policy: Rebuild::Sync, params, heuristic_ratio: 1.2 };
    let plan = Scheduler::new(cfg).frame(0, &tris, &s.signature(time));
    let mut bvh = (*plan.topology.bvh).clone();
    let (prims, accs) = gtu::update(&mut bvh, &tris);
    Frame { tris, bvh, prims, accs, topology: plan.topology, time }
}

/// The GTU's work on a frame: the triangles of moving meshes and the nodes above them.
pub fn gtu_counters(s: &Scene, bvh: &crate::bvh::Bvh, hw: &Hw) -> GtuCounters {
    let moved: Vec<bool> =
        s.meshes.iter().flat_map(|m| std::iter::repeat_n(!m.is_static, m.triangle_count())).collect();
    let lists = refit_lists(bvh, &moved);
    GtuCounters {
        triangles: moved.iter().filter(|&&m| m).count() as u64,
        nodes: lists.iter().map(Vec::len).sum::<usize>() as u64,
        levels: lists.iter().filter(|l| !l.is_empty()).count() as u32,
        refit_cache: Some(crate::model::refit_cache::emulate(bvh, &lists, hw.gtu.units, &hw.refit_cache())),
    }
}

fn counters(hw: &Hw, rays: u64, trv: u64, ist: u64, caches: UnitReport) -> WaveCounters {
    WaveCounters { rays, trv_steps: trv, ist_steps: ist, caches, block_bytes: hw.caches.trv_l1.block_bytes }
}

/// The timing model's estimate of a frame rendered with counters and caches (`emulate`).
pub fn estimate(hw: &Hw, img: &crate::render::FrameImage, g: &GtuCounters) -> timing::FrameEstimate {
    let waves: Vec<WaveCounters> = img
        .waves
        .iter()
        .map(|w| {
            let st = w.stats.unwrap_or_default();
            counters(hw, w.rays, st.trv_steps, st.ist_steps, w.caches.unwrap_or_default())
        })
        .collect();
    timing::frame(hw, &waves, g)
}

/// A rendered frame's time on the hardware of `hw` (`hart render --timing`): the timing model's
/// bounds on the frame's counters, or the cycle-level simulation of the frame's waves as the
/// golden units trace them again; the GTU's share from the timing model on the frame's tree.
/// With `cycle`, also a message when the golden frame's waves differ from `img`'s (an adapter
/// whose arithmetic moves a hit; the cycles are then the golden frame's).
pub fn frame_timing(
    s: &Scene,
    input: &FrameInput,
    settings: &RenderSettings,
    img: &crate::render::FrameImage,
    hw: &Hw,
    t: Timing,
) -> Result<(FrameTiming, Option<String>), String> {
    let g = gtu_counters(s, &input.topology.bvh, hw);
    if t == Timing::Bounds {
        let e = estimate(hw, img, &g);
        let timing = FrameTiming {
            timing: "bounds".into(),
            fps: e.fps,
            bottleneck: e.bottleneck.into(),
            tni_cycles: e.tni_cycles,
            gtu_cycles: e.gtu_cycles,
            trv_utilisation: e.trv_utilisation,
            ist_utilisation: e.ist_utilisation,
            ..Default::default()
        };
        return Ok((timing, None));
    }
    let c = CycleConfig { unit: settings.unit, ..CycleConfig::of(hw) };
    let (golden, sim) = CpuBackend.render_then(input, settings, SHADE_CHUNK, true, |tree, traced| {
        crate::render::cpu::cycle_waves(&traced).map(|waves| cycle::frame(&waves, tree, &settings.tni, &c).1)
    });
    let f = sim.map_err(|e| format!("{}: the cycle-level simulation: {e}", s.name))?;
    let e = cycle::estimate(hw, &f, &g);
    let key = |w: &crate::render::WaveReport| (w.kind, w.bounce, w.rays, w.stats, w.caches);
    let same =
        golden.waves.len() == img.waves.len() && golden.waves.iter().zip(&img.waves).all(|(a, b)| key(a) == key(b));
    let differs = (!same).then(|| {
        "--timing cycle: the golden units' waves differ from the backend's; the cycles are the golden frame's"
            .to_string()
    });
    let timing = FrameTiming {
        timing: "cycle".into(),
        fps: e.fps,
        bottleneck: e.bottleneck.into(),
        tni_cycles: e.tni_cycles as f64,
        gtu_cycles: e.gtu_cycles,
        trv_utilisation: e.trv_utilisation,
        ist_utilisation: e.ist_utilisation,
        trv_stall_shares: stall_shares(&f.total).into_iter().map(|(n, x)| (n.to_string(), x)).collect(),
        waves: f.waves,
    };
    Ok((timing, differs))
}

/// Table 4: each scene's middle frame at reflection depths 0 and 2 on the emulated units, forced
/// reflection as in the paper, timed as `a.timing` says, with the paper's row beside it.
pub fn table4(
    a: &TableSettings,
    scenes: &[Scene],
    hw: &Hw,
    progress: &mut dyn Progress,
) -> Result<Vec<Table4Row>, String> {
    let cycles = (a.timing == Timing::Cycle).then(|| CycleConfig::of(hw));
    let (w, h) = a.size((1920, 1200));
    progress.begin((scenes.len() * 2) as u64);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        for depth in [0u32, 2] {
            progress.step(&format!("{} D={depth}", s.name));
            let settings = RenderSettings {
                width: w,
                height: h,
                depth,
                tni: TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() },
                kernel: KernelKind::Emulate,
                unit: UnitConfig { classify_misses: true, ..hw.unit_config() },
                forced: true,
                counters: true,
                offset: Default::default(),
                normals: crate::render::Normals::Flat,
                tile_rays: crate::render::MAX_TILE_RAYS,
            };
            rows.push(emulated_row(s, &fr, &settings, hw, cycles.as_ref())?);
        }
    }
    Ok(rows)
}

/// One frame on the emulated units (the golden model's, which the `emulate` kernel equals) and
/// its estimate by the timing model, and with `cycles` by the cycle-level simulation of the
/// frame's waves: a Table 4 row, with the paper's values where it has them.
pub fn emulated_row(
    s: &Scene,
    fr: &Frame,
    settings: &RenderSettings,
    hw: &Hw,
    cycles: Option<&CycleConfig>,
) -> Result<Table4Row, String> {
    let (w, h, depth) = (settings.width, settings.height, settings.depth);
    let tables = shade_materials(s);
    let g = gtu_counters(s, &fr.bvh, hw);
    let input = FrameInput::new(s, fr.time, &fr.tris, &fr.topology, &tables, w, h);
    let (img, sim) = CpuBackend.render_then(&input, settings, SHADE_CHUNK, cycles.is_some(), |tree, traced| {
        let c = cycles?;
        Some(crate::render::cpu::cycle_waves(&traced).map(|waves| cycle::frame(&waves, tree, &settings.tni, c).1))
    });
    let sim = sim.transpose().map_err(|e| format!("{}: the cycle-level simulation: {e}", s.name))?;
    let cyc = sim.as_ref().map(|f| CycleRow::of(cycle::estimate(hw, f, &g), f, &img.waves));
    let est = estimate(hw, &img, &g);
    let bounds = BoundsRow { fps: est.fps, trv_utilisation: est.trv_utilisation, ist_utilisation: est.ist_utilisation };
    let (fps, bottleneck, tni_cycles, trv_u, ist_u) = match &cyc {
        Some(c) => (c.est.fps, c.est.bottleneck, c.est.tni_cycles as f64, c.est.trv_utilisation, c.est.ist_utilisation),
        None => (est.fps, est.bottleneck, est.tni_cycles, est.trv_utilisation, est.ist_utilisation),
    };
    let c = img.caches().unwrap_or_default();
    let t = img.totals().unwrap_or_default();
    let paper = PAPER_TABLE4.iter().find(|r| r.0 == s.name && r.1 == depth);
    let area = crate::model::area::area(hw);
    let area_mm2 = area.total_mm2;
    Ok(Table4Row {
        scene: s.name.clone(),
        depth,
        width: w,
        height: h,
        rays_per_frame: img.rays(),
        bv_refit_hit_rate: est.refit_hit_rate,
        l1_hit_rate: c.trv_l1.hit_rate(),
        l2_hit_rate: c.trv_l2.hit_rate(),
        ist_hit_rate: c.ist_l1.hit_rate(),
        trv_steps_per_ray: t.trv_per_ray(),
        ist_steps_per_ray: t.ist_per_ray(),
        traffic_mb_per_frame: est.memory_mb,
        est_fps: fps,
        bottleneck,
        tni_cycles,
        gtu_cycles: est.gtu_cycles,
        trv_utilisation: trv_u,
        ist_utilisation: ist_u,
        timing: if cyc.is_some() { "cycle" } else { "bounds" },
        bounds: cyc.is_some().then_some(bounds),
        cycle: cyc,
        ist_stalls_per_ray: c.ist_stalls as f64 / img.rays().max(1) as f64,
        memory_waits_per_ray: c.memory_waits as f64 / img.rays().max(1) as f64,
        area_mm2,
        fps_per_mm2: fps / area_mm2,
        mrays_per_s_per_mm2: img.rays() as f64 * fps / 1e6 / area_mm2,
        area_out_of_range: area.out_of_range,
        by_ray: by_ray_type(&img.waves),
        paper_rays_per_frame: paper.map(|p| p.2 * 1e6),
        paper_bv_refit_hit_rate: paper.map(|p| p.3[0] / 100.0),
        paper_l1_hit_rate: paper.map(|p| p.3[1] / 100.0),
        paper_l2_hit_rate: paper.map(|p| p.3[2] / 100.0),
        paper_ist_hit_rate: paper.map(|p| p.3[3] / 100.0),
        paper_trv_steps_per_ray: paper.map(|p| p.4),
        paper_ist_steps_per_ray: paper.map(|p| p.5),
        paper_traffic_mb_per_frame: paper.map(|p| p.6),
        paper_est_fps: paper.map(|p| p.7),
    })
}

/// The static-scene experiment's waves on a frame: primary rays, then `spp` AO and diffuse
/// rays per primary hit. AO rays are cut off at a tenth of the scene's bounding-box diagonal.
fn static_waves(a: &TableSettings, s: &Scene, fr: &Frame) -> (Vec<Ray>, Vec<Ray>, Vec<Ray>) {
    let (w, h) = a.size((1024, 768));
    let (eye, target, up, fov) = s.camera_at(fr.time);
    let primary = Pinhole::new(eye, target, up, fov, w, h).rays();
    let tree = Tree { nodes: &fr.bvh.nodes, prims: &fr.prims, tris: &fr.accs, verts: &[] };
    let cfg = TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() };
    let hits: Vec<Option<Hit>> = trace_wave(&primary, RayKind::Closest, &tree, &cfg).into_iter().map(|r| r.0).collect();
    let (lo, hi) = (Vec3::from(fr.bvh.nodes[0].min), Vec3::from(fr.bvh.nodes[0].max));
    let cutoff = 0.1 * (hi - lo).length();
    let ao = workloads::hemisphere_rays(&primary, &hits, &tree, a.spp, cutoff, 1);
    let diffuse = workloads::hemisphere_rays(&primary, &hits, &tree, a.spp, f32::INFINITY, 2);
    (primary, ao, diffuse)
}

/// One wave on the emulated units, with `reuse` on or off; with `cycles`, also simulated cycle
/// by cycle on the same units (whose rays end as the golden unit's do: checked).
fn emulate_wave(
    rays: &[Ray],
    kind: RayKind,
    fr: &Frame,
    a: &TableSettings,
    hw: &Hw,
    reuse: bool,
    cycles: Option<&CycleConfig>,
) -> Result<(WaveCounters, Option<cycle::CycleReport>), String> {
    let tree = Tree { nodes: &fr.bvh.nodes, prims: &fr.prims, tris: &fr.accs, verts: &[] };
    let cfg = TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() };
    let u = UnitConfig { reuse, classify_misses: true, ..hw.unit_config() };
    let (res, rep) = emulate(rays, kind, &tree, &cfg, &u);
    let (trv, ist) = res.iter().fold((0u64, 0u64), |(t, i), (_, s)| (t + s.trv_steps as u64, i + s.ist_steps as u64));
    let sim = match cycles {
        Some(c) => {
            let c = CycleConfig { unit: UnitConfig { reuse, ..c.unit }, ..*c };
            let (sim, _) = cycle::simulate(&cycle::Workload::wave(rays, kind), &tree, &cfg, &c, Vec::new());
            let same = sim.results.iter().zip(&res).all(|(a, b)| a.0 == b.0 && a.1.trv_steps == b.1.trv_steps);
            if !same {
                return Err("the cycle-level simulation's rays differ from the golden unit's".into());
            }
            Some(sim.report)
        }
        None => None,
    };
    Ok((counters(hw, rays.len() as u64, trv, ist, rep), sim))
}

/// The static experiments use all eight memory channels for the T&I units (paper §4.4).
fn static_hw(hw: &Hw, a: &TableSettings) -> Hw {
    let mut h = hw.clone();
    if !a.hw_file {
        h.tni.memory_channels += h.gtu.memory_channels;
    }
    h
}

/// The measured half of a Table 6 or 7 row: one wave through the timing model, and with `sim`
/// its cycle-level simulation, which then gives the utilisation and the rays per second.
fn wave_row(
    hw: &Hw,
    (w, sim): (WaveCounters, Option<cycle::CycleReport>),
    scene: &str,
    ray_type: &'static str,
    spp: u32,
    reuse: Option<bool>,
) -> WaveRow {
    let w = &w;
    let e = timing::wave(hw, w);
    let bounds_mrays = timing::mrays_per_s(hw, std::slice::from_ref(w));
    let bounds = WaveBounds {
        trv_utilisation: e.trv_utilisation,
        ist_utilisation: e.ist_utilisation,
        mrays_per_s: bounds_mrays,
    };
    let (cycles, trv_u, ist_u, mrays) = match &sim {
        Some(c) => {
            let mrays = w.rays as f64 * hw.clock_mhz / c.cycles.max(1) as f64;
            (c.cycles as f64, c.trv_utilisation(), c.ist_utilisation(), mrays)
        }
        None => (e.cycles, e.trv_utilisation, e.ist_utilisation, bounds_mrays),
    };
    let secs = cycles / (hw.clock_mhz * 1e6);
    WaveRow {
        scene: scene.to_string(),
        ray_type,
        spp,
        reuse,
        rays: w.rays,
        trv_utilisation: trv_u,
        ist_utilisation: ist_u,
        l1_hit_rate: w.caches.trv_l1.hit_rate(),
        l2_hit_rate: w.caches.trv_l2.hit_rate(),
        ist_hit_rate: w.caches.ist_l1.hit_rate(),
        ist_stalls_per_ray: w.caches.ist_stalls as f64 / w.rays.max(1) as f64,
        memory_waits_per_ray: w.caches.memory_waits as f64 / w.rays.max(1) as f64,
        reuse_hits: w.caches.reuse_hits,
        misses: w.caches.anatomy,
        caches: w.caches,
        trv_steps_per_ray: w.trv_steps as f64 / w.rays.max(1) as f64,
        ist_steps_per_ray: w.ist_steps as f64 / w.rays.max(1) as f64,
        traffic_gb_per_s: if secs > 0.0 { e.memory_bytes / secs / 1e9 } else { 0.0 },
        est_mrays_per_s: mrays,
        bound: e.bound,
        timing: if sim.is_some() { "cycle" } else { "bounds" },
        bounds: sim.is_some().then_some(bounds),
        cycle: sim.map(|c| WaveCycle { trv_stall_shares: stall_shares(&c), report: c }),
        area: WaveArea::of(hw, mrays),
        paper: PaperWave::default(),
    }
}

/// Table 6: each scene's static waves (primary rays, then `a.spp` ambient-occlusion and diffuse
/// rays per primary hit) on the emulated units with cache-data reuse, with the paper's rows (fairy).
pub fn table6(
    a: &TableSettings,
    scenes: &[Scene],
    hw: &Hw,
    progress: &mut dyn Progress,
) -> Result<Vec<WaveRow>, String> {
    let hw = static_hw(hw, a);
    let cycles = (a.timing == Timing::Cycle).then(|| CycleConfig::of(&hw));
    progress.begin((scenes.len() * 3) as u64);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        let (primary, ao, diffuse) = static_waves(a, s, &fr);
        for (ray_type, rays, kind) in [
            ("primary", &primary, RayKind::Closest),
            ("ao", &ao, RayKind::Shadow),
            ("diffuse", &diffuse, RayKind::Closest),
        ] {
            progress.step(&format!("{} {ray_type}", s.name));
            let w = emulate_wave(rays, kind, &fr, a, &hw, true, cycles.as_ref())
                .map_err(|e| format!("{} {ray_type}: {e}", s.name))?;
            let spp = if ray_type == "primary" { 1 } else { a.spp };
            let mut r = wave_row(&hw, w, &s.name, ray_type, spp, None);
            let paper = (s.name == "fairy").then(|| PAPER_TABLE6_FAIRY.iter().find(|p| p.0 == ray_type)).flatten();
            if let Some(p) = paper {
                r.paper = PaperWave {
                    trv_steps_per_ray: Some(p.3[0]),
                    ist_steps_per_ray: Some(p.3[1]),
                    traffic_gb_per_s: Some(p.4),
                    ..PaperWave::of(p.1, &p.2, p.5)
                };
            }
            rows.push(r);
        }
    }
    Ok(rows)
}

/// Table 7: each scene's diffuse rays with cache-data reuse off and on, with the paper's rows
/// (fairy).
pub fn table7(
    a: &TableSettings,
    scenes: &[Scene],
    hw: &Hw,
    progress: &mut dyn Progress,
) -> Result<Vec<WaveRow>, String> {
    let hw = static_hw(hw, a);
    let cycles = (a.timing == Timing::Cycle).then(|| CycleConfig::of(&hw));
    progress.begin((scenes.len() * 2) as u64);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        let (_, _, diffuse) = static_waves(a, s, &fr);
        for reuse in [false, true] {
            progress.step(&format!("{} reuse {reuse}", s.name));
            let w = emulate_wave(&diffuse, RayKind::Closest, &fr, a, &hw, reuse, cycles.as_ref())
                .map_err(|e| format!("{} diffuse: {e}", s.name))?;
            let mut r = wave_row(&hw, w, &s.name, "diffuse", a.spp, Some(reuse));
            let paper = (s.name == "fairy").then(|| PAPER_TABLE7_FAIRY.iter().find(|p| p.0 == reuse)).flatten();
            if let Some(p) = paper {
                r.paper = PaperWave::of(p.1, &p.2, p.3);
            }
            rows.push(r);
        }
    }
    Ok(rows)
}

/// One row of Table 4: a scene's frame at one reflection depth, and the paper's row.
#[derive(serde::Serialize)]
pub struct Table4Row {
    pub scene: String,
    pub depth: u32,
    pub width: u32,
    pub height: u32,
    pub rays_per_frame: u64,
    pub bv_refit_hit_rate: f64,
    pub l1_hit_rate: f64,
    pub l2_hit_rate: f64,
    pub ist_hit_rate: f64,
    pub trv_steps_per_ray: f64,
    pub ist_steps_per_ray: f64,
    pub traffic_mb_per_frame: f64,
    pub est_fps: f64,
    pub bottleneck: &'static str,
    pub tni_cycles: f64,
    pub gtu_cycles: f64,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    /// Where the frame rate, the T&I cycles and the utilisation come from: `bounds` or `cycle`.
    pub timing: &'static str,
    /// With `cycle`: the timing model's figures, for comparison.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsRow>,
    /// With `cycle`: the simulation's stalls, hit rates and waves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle: Option<CycleRow>,
    /// Rounds a ray waited in its unit's IST queue, per ray.
    pub ist_stalls_per_ray: f64,
    /// Rounds a ray waited for a block from memory, per ray.
    pub memory_waits_per_ray: f64,
    /// The configured GTU and T&I units' area (`model::area`, Table 3's method), and the
    /// estimated frame rate and ray throughput per mm² of it.
    pub area_mm2: f64,
    pub fps_per_mm2: f64,
    pub mrays_per_s_per_mm2: f64,
    /// Caches whose area lies outside the span of the paper's cache points (not defended).
    pub area_out_of_range: Vec<String>,
    /// The same counters per ray type: primary, shadow and reflection rays by bounce.
    pub by_ray: Vec<RayTypeStats>,
    /// The paper's values (`None` for a scene the paper does not have).
    pub paper_rays_per_frame: Option<f64>,
    pub paper_bv_refit_hit_rate: Option<f64>,
    pub paper_l1_hit_rate: Option<f64>,
    pub paper_l2_hit_rate: Option<f64>,
    pub paper_ist_hit_rate: Option<f64>,
    pub paper_trv_steps_per_ray: Option<f64>,
    pub paper_ist_steps_per_ray: Option<f64>,
    pub paper_traffic_mb_per_frame: Option<f64>,
    pub paper_est_fps: Option<f64>,
}

/// The timing model's figures of a row the cycle-level simulation timed.
#[derive(Clone, Copy, serde::Serialize)]
pub struct BoundsRow {
    pub fps: f64,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
}

/// The cycle-level simulation of a frame: its estimate (FPS, utilisation, the TRV pipelines'
/// cycles by cause, its own hit rates) and each wave's report.
#[derive(Clone, serde::Serialize)]
pub struct CycleRow {
    #[serde(flatten)]
    pub est: cycle::CycleEstimate,
    pub secondary_order: cycle::SecondaryOrder,
    /// Each cause's share of the TRV pipelines' cycles.
    pub trv_stall_shares: Vec<(&'static str, f64)>,
    pub waves: Vec<cycle::CycleReport>,
    /// With the `waves` order: the waves of each ray type (`by_ray`'s), their cycles one after
    /// another, busy shares and TRV idle causes.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub by_ray: Vec<CycleByRay>,
}

/// A ray type's waves in the cycle-level simulation.
#[derive(Clone, serde::Serialize)]
pub struct CycleByRay {
    pub ray_type: String,
    pub cycles: u64,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    pub trv_stall_shares: Vec<(&'static str, f64)>,
}

impl CycleRow {
    /// `traced`: the frame's waves, in the order simulated.
    fn of(est: cycle::CycleEstimate, f: &cycle::FrameCycles, traced: &[crate::render::WaveReport]) -> CycleRow {
        // Under the mixed order every wave's cycles are the frame's: no split by ray type.
        let by_ray = match f.order {
            cycle::SecondaryOrder::Waves if f.waves.len() == traced.len() => by_ray_type(traced)
                .iter()
                .map(|t| {
                    let of_type: Vec<cycle::CycleReport> = traced
                        .iter()
                        .zip(&f.waves)
                        .filter(|(w, _)| w.kind == t.ray_type && w.bounce == t.bounce)
                        .map(|(_, c)| *c)
                        .collect();
                    let r = cycle::CycleReport::serial(&of_type);
                    CycleByRay {
                        ray_type: t.label(),
                        cycles: r.cycles,
                        trv_utilisation: r.trv_utilisation(),
                        ist_utilisation: r.ist_utilisation(),
                        trv_stall_shares: stall_shares(&r),
                    }
                })
                .collect(),
            _ => Vec::new(),
        };
        CycleRow {
            est,
            secondary_order: f.order,
            trv_stall_shares: stall_shares(&f.total),
            waves: f.waves.clone(),
            by_ray,
        }
    }
}

/// One row of Table 6 (a ray type) or Table 7 (diffuse rays, reuse off or on).
#[derive(serde::Serialize)]
pub struct WaveRow {
    pub scene: String,
    pub ray_type: &'static str,
    pub spp: u32,
    /// Table 7's setting; Table 6 always reuses (absent from its rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reuse: Option<bool>,
    pub rays: u64,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    pub l1_hit_rate: f64,
    pub l2_hit_rate: f64,
    pub ist_hit_rate: f64,
    /// Rounds a ray waited in its unit's IST queue, per ray.
    pub ist_stalls_per_ray: f64,
    /// Rounds a ray waited for a block from memory, per ray.
    pub memory_waits_per_ray: f64,
    pub reuse_hits: u64,
    /// The misses' classes (`golden::anatomy`) of the TRV L1s, the L2 and the IST L1.
    pub misses: MissAnatomy,
    /// The counters the rates come from (for the text's percentages of accesses).
    #[serde(skip)]
    pub caches: UnitReport,
    pub trv_steps_per_ray: f64,
    pub ist_steps_per_ray: f64,
    pub traffic_gb_per_s: f64,
    pub est_mrays_per_s: f64,
    /// The timing model's limiting resource.
    pub bound: &'static str,
    /// Where the utilisation and the rays per second come from: `bounds` or `cycle`.
    pub timing: &'static str,
    /// With `cycle`: the timing model's figures, for comparison.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<WaveBounds>,
    /// With `cycle`: the wave's simulation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle: Option<WaveCycle>,
    #[serde(flatten)]
    pub area: WaveArea,
    #[serde(flatten)]
    pub paper: PaperWave,
}

/// The timing model's figures of a wave the cycle-level simulation timed.
#[derive(Clone, Copy, serde::Serialize)]
pub struct WaveBounds {
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    pub mrays_per_s: f64,
}

/// A wave's cycle-level simulation: its report (cycles, stalls by cause, its own hit rates,
/// bank conflicts, memory blocks) and each TRV stall cause's share of the pipelines' cycles.
#[derive(Clone, serde::Serialize)]
pub struct WaveCycle {
    pub report: cycle::CycleReport,
    pub trv_stall_shares: Vec<(&'static str, f64)>,
}

/// Each TRV stall cause's share of a simulation's TRV pipeline cycles.
pub fn stall_shares(r: &cycle::CycleReport) -> Vec<(&'static str, f64)> {
    let all = (r.cycles * r.trv_pipes).max(1) as f64;
    r.trv_stalls.named().iter().map(|&(n, c)| (n, c as f64 / all)).collect()
}

/// A static wave's rays per second against the silicon that traces them: the T&I units'
/// area (`model::area`; the GTU does no work for static rays).
#[derive(serde::Serialize)]
pub struct WaveArea {
    pub tni_area_mm2: f64,
    pub mrays_per_s_per_mm2: f64,
    /// Caches whose area lies outside the span of the paper's cache points (not defended).
    pub area_out_of_range: Vec<String>,
}

impl WaveArea {
    fn of(hw: &Hw, mrays_per_s: f64) -> WaveArea {
        let a = crate::model::area::area(hw);
        WaveArea {
            tni_area_mm2: a.tnis_mm2,
            mrays_per_s_per_mm2: mrays_per_s / a.tnis_mm2,
            area_out_of_range: a.out_of_range,
        }
    }
}

/// The paper's figures for a wave row (fairy only; Table 7 has no IST or traffic columns).
#[derive(Default, serde::Serialize)]
pub struct PaperWave {
    #[serde(rename = "paper_trv_utilisation")]
    pub trv_utilisation: Option<f64>,
    #[serde(rename = "paper_ist_utilisation")]
    pub ist_utilisation: Option<f64>,
    #[serde(rename = "paper_l1_hit_rate")]
    pub l1_hit_rate: Option<f64>,
    #[serde(rename = "paper_l2_hit_rate")]
    pub l2_hit_rate: Option<f64>,
    #[serde(rename = "paper_ist_hit_rate")]
    pub ist_hit_rate: Option<f64>,
    #[serde(rename = "paper_trv_steps_per_ray")]
    pub trv_steps_per_ray: Option<f64>,
    #[serde(rename = "paper_ist_steps_per_ray")]
    pub ist_steps_per_ray: Option<f64>,
    #[serde(rename = "paper_traffic_gb_per_s")]
    pub traffic_gb_per_s: Option<f64>,
    #[serde(rename = "paper_est_mrays_per_s")]
    pub est_mrays_per_s: Option<f64>,
}

impl PaperWave {
    /// The figures Tables 6 and 7 share: TRV/IST utilisation and the hit rates in percent (L1,
    /// L2 and, in Table 6, IST), and Mrays/s.
    fn of(utilisation: [f64; 2], hit_pct: &[f64], mrays_per_s: f64) -> PaperWave {
        let rate = |i: usize| hit_pct.get(i).map(|x| x / 100.0);
        PaperWave {
            trv_utilisation: Some(utilisation[0] / 100.0),
            ist_utilisation: Some(utilisation[1] / 100.0),
            l1_hit_rate: rate(0),
            l2_hit_rate: rate(1),
            ist_hit_rate: rate(2),
            est_mrays_per_s: Some(mrays_per_s),
            ..PaperWave::default()
        }
    }
}

/// One bar pair of Fig. 9: the cycles per frame of the BV update and of ray tracing, from
/// the same frame as Table 4's row.
#[derive(serde::Serialize)]
pub struct Fig9Row {
    pub scene: String,
    pub depth: u32,
    /// Cycles per frame of the GTUs (BV update) and of the T&I units (ray tracing); the frame
    /// takes the larger, as the two overlap (paper Fig. 1).
    pub bv_update_cycles: f64,
    pub ray_tracing_cycles: f64,
    pub bottleneck: &'static str,
    pub est_fps: f64,
    pub paper_est_fps: Option<f64>,
}

impl From<&Table4Row> for Fig9Row {
    fn from(r: &Table4Row) -> Self {
        Fig9Row {
            scene: r.scene.clone(),
            depth: r.depth,
            bv_update_cycles: r.gtu_cycles,
            ray_tracing_cycles: r.tni_cycles,
            bottleneck: r.bottleneck,
            est_fps: r.est_fps,
            paper_est_fps: r.paper_est_fps,
        }
    }
}
