//! `hart tables --table 4|6|7`: the paper's estimated-performance tables from the emulator's
//! counters and the timing model (`hart::model`). The counters come from the golden model of
//! the emulated T&I units (`golden::unit::emulate`), which the GPU `emulate` kernel equals
//! exactly and which is the faster of the two on a software adapter.

use crate::tables::Args;
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::frame::{Rebuild, Scheduler, SchedulerConfig};
use hart::golden::gtu::refit_lists;
use hart::golden::unit::{emulate, UnitConfig, UnitReport};
use hart::golden::{gtu, raygen::Pinhole, wavefront::trace_wave, Hit, Ray, RayKind, TniConfig, Tree};
use hart::gpu::tni::KernelKind;
use hart::model::timing::{self, GtuCounters, WaveCounters};
use hart::model::{workloads, Hw};
use hart::render::cpu::CpuBackend;
use hart::render::{shade_materials, Backend, FrameInput, RenderSettings};
use hart::scene::Scene;
use serde_json::{json, Value};

/// Table 4 of the paper: (scene, depth, rays M, BV refit / L1 / L2 / IST hit %, TRV, IST steps,
/// MB per frame, FPS).
type Table4Row = (&'static str, u32, f64, [f64; 4], f64, f64, f64, f64);
const PAPER_TABLE4: [Table4Row; 8] = [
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
type Table6Row = (&'static str, [f64; 2], [f64; 3], [f64; 2], f64, f64);
const PAPER_TABLE6_FAIRY: [Table6Row; 3] = [
    ("primary", [73.0, 72.0], [98.0, 93.0, 99.0], [89.7, 8.7], 2.7, 383.0),
    ("ao", [64.0, 80.0], [96.0, 97.0, 99.0], [45.0, 4.3], 2.6, 649.0),
    ("diffuse", [59.0, 81.0], [89.0, 91.0, 94.0], [69.8, 7.2], 21.9, 380.0),
];

/// Table 7, Fairy: (reuse, TRV/IST utilisation %, L1/L2 hit %, Mrays/s).
const PAPER_TABLE7_FAIRY: [(bool, [f64; 2], [f64; 2], f64); 2] =
    [(false, [55.0, 75.0], [87.0, 91.0], 349.0), (true, [59.0, 81.0], [89.0, 91.0], 380.0)];

/// A scene's frame at the middle of its animation, on a tree built for it.
struct Frame {
    tris: Vec<[Vec3; 3]>,
    bvh: hart::bvh::Bvh,
    prims: Vec<hart::records::PrimAabb>,
    accs: Vec<hart::records::TriAccel>,
    topology: hart::frame::Topology,
    time: f32,
}

fn middle_frame(s: &Scene) -> Frame {
    let time = 0.5 * s.duration_s;
    let tris = s.triangles_at(time);
    let cfg = SchedulerConfig {
        policy: Rebuild::Sync,
        params: BuildParams { parallel: true, ..BuildParams::default() },
        heuristic_ratio: 1.2,
    };
    let plan = Scheduler::new(cfg).frame(0, &tris, &s.signature(time));
    let mut bvh = (*plan.topology.bvh).clone();
    let (prims, accs) = gtu::update(&mut bvh, &tris);
    Frame { tris, bvh, prims, accs, topology: plan.topology, time }
}

/// The GTU's work on a frame: the triangles of moving meshes and the nodes above them.
pub(crate) fn gtu_counters(s: &Scene, bvh: &hart::bvh::Bvh) -> GtuCounters {
    let moved: Vec<bool> =
        s.meshes.iter().flat_map(|m| std::iter::repeat_n(!m.is_static, m.triangle_count())).collect();
    let lists = refit_lists(bvh, &moved);
    GtuCounters {
        triangles: moved.iter().filter(|&&m| m).count() as u64,
        nodes: lists.iter().map(Vec::len).sum::<usize>() as u64,
        levels: lists.iter().filter(|l| !l.is_empty()).count() as u32,
    }
}

fn counters(hw: &Hw, rays: u64, trv: u64, ist: u64, caches: UnitReport) -> WaveCounters {
    WaveCounters { rays, trv_steps: trv, ist_steps: ist, caches, block_bytes: hw.caches.trv_l1.block_bytes }
}

/// The timing model's estimate of a frame rendered with counters and caches (`emulate`).
pub(crate) fn estimate(hw: &Hw, img: &hart::render::FrameImage, g: &GtuCounters) -> timing::FrameEstimate {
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

pub fn table4(a: &Args, scenes: &[Scene], hw: &Hw) -> anyhow::Result<Vec<Value>> {
    let (w, h) = a.size((1920, 1200));
    let pb = crate::tables::progress_bar(scenes.len() * 2);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        let tables = shade_materials(s);
        let g = gtu_counters(s, &fr.bvh);
        for depth in [0u32, 2] {
            pb.set_message(format!("{} D={depth}", s.name));
            let settings = RenderSettings {
                width: w,
                height: h,
                depth,
                tni: TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() },
                kernel: KernelKind::Emulate,
                unit: hw.unit_config(),
                forced: true,
                counters: true,
                offset: Default::default(),
            };
            let input = FrameInput::new(s, fr.time, &fr.tris, &fr.topology, &tables, w, h);
            let img = CpuBackend.render(&input, &settings)?;
            let est = estimate(hw, &img, &g);
            let c = img.caches().unwrap_or_default();
            let t = img.totals().unwrap_or_default();
            let paper = PAPER_TABLE4.iter().find(|r| r.0 == s.name && r.1 == depth);
            rows.push(json!({
                "scene": s.name,
                "depth": depth,
                "width": w,
                "height": h,
                "rays_per_frame": img.rays(),
                "bv_refit_hit_rate": est.refit_hit_rate,
                "l1_hit_rate": c.trv_l1.hit_rate(),
                "l2_hit_rate": c.trv_l2.hit_rate(),
                "ist_hit_rate": c.ist_l1.hit_rate(),
                "trv_steps_per_ray": t.trv_per_ray(),
                "ist_steps_per_ray": t.ist_per_ray(),
                "traffic_mb_per_frame": est.memory_mb,
                "est_fps": est.fps,
                "bottleneck": est.bottleneck,
                "tni_cycles": est.tni_cycles,
                "gtu_cycles": est.gtu_cycles,
                "trv_utilisation": est.trv_utilisation,
                "ist_utilisation": est.ist_utilisation,
                "paper_rays_per_frame": paper.map(|p| p.2 * 1e6),
                "paper_bv_refit_hit_rate": paper.map(|p| p.3[0] / 100.0),
                "paper_l1_hit_rate": paper.map(|p| p.3[1] / 100.0),
                "paper_l2_hit_rate": paper.map(|p| p.3[2] / 100.0),
                "paper_ist_hit_rate": paper.map(|p| p.3[3] / 100.0),
                "paper_trv_steps_per_ray": paper.map(|p| p.4),
                "paper_ist_steps_per_ray": paper.map(|p| p.5),
                "paper_traffic_mb_per_frame": paper.map(|p| p.6),
                "paper_est_fps": paper.map(|p| p.7),
            }));
            pb.inc(1);
        }
    }
    pb.finish_and_clear();
    Ok(rows)
}

/// The static-scene experiment's waves on a frame: primary rays, then `spp` AO and diffuse
/// rays per primary hit. AO rays are cut off at a tenth of the scene's bounding-box diagonal.
fn static_waves(a: &Args, s: &Scene, fr: &Frame) -> (Vec<Ray>, Vec<Ray>, Vec<Ray>) {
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

/// One wave on the emulated units, with `reuse` on or off.
fn emulate_wave(rays: &[Ray], kind: RayKind, fr: &Frame, a: &Args, hw: &Hw, reuse: bool) -> WaveCounters {
    let tree = Tree { nodes: &fr.bvh.nodes, prims: &fr.prims, tris: &fr.accs, verts: &[] };
    let cfg = TniConfig { stack_size: a.stack, prim_aabb: true, ..Default::default() };
    let u = UnitConfig { reuse, ..hw.unit_config() };
    let (res, rep) = emulate(rays, kind, &tree, &cfg, &u);
    let (trv, ist) = res.iter().fold((0u64, 0u64), |(t, i), (_, s)| (t + s.trv_steps as u64, i + s.ist_steps as u64));
    counters(hw, rays.len() as u64, trv, ist, rep)
}

/// The static experiments use all eight memory channels for the T&I units (paper §4.4).
fn static_hw(hw: &Hw, a: &Args) -> Hw {
    let mut h = hw.clone();
    if a.hw.is_none() {
        h.tni.memory_channels += h.gtu.memory_channels;
    }
    h
}

fn wave_row(hw: &Hw, w: &WaveCounters) -> Value {
    let e = timing::wave(hw, w);
    let secs = e.cycles / (hw.clock_mhz * 1e6);
    json!({
        "rays": w.rays,
        "trv_utilisation": e.trv_utilisation,
        "ist_utilisation": e.ist_utilisation,
        "l1_hit_rate": w.caches.trv_l1.hit_rate(),
        "l2_hit_rate": w.caches.trv_l2.hit_rate(),
        "ist_hit_rate": w.caches.ist_l1.hit_rate(),
        "reuse_hits": w.caches.reuse_hits,
        "trv_steps_per_ray": w.trv_steps as f64 / w.rays.max(1) as f64,
        "ist_steps_per_ray": w.ist_steps as f64 / w.rays.max(1) as f64,
        "traffic_gb_per_s": if secs > 0.0 { e.memory_bytes / secs / 1e9 } else { 0.0 },
        "est_mrays_per_s": timing::mrays_per_s(hw, std::slice::from_ref(w)),
        "bound": e.bound,
    })
}

pub fn table6(a: &Args, scenes: &[Scene], hw: &Hw) -> anyhow::Result<Vec<Value>> {
    let hw = static_hw(hw, a);
    let pb = crate::tables::progress_bar(scenes.len() * 3);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        let (primary, ao, diffuse) = static_waves(a, s, &fr);
        for (ray_type, rays, kind) in [
            ("primary", &primary, RayKind::Closest),
            ("ao", &ao, RayKind::Shadow),
            ("diffuse", &diffuse, RayKind::Closest),
        ] {
            pb.set_message(format!("{} {ray_type}", s.name));
            let w = emulate_wave(rays, kind, &fr, a, &hw, true);
            let mut r = wave_row(&hw, &w);
            let paper = (s.name == "fairy").then(|| PAPER_TABLE6_FAIRY.iter().find(|p| p.0 == ray_type)).flatten();
            r["scene"] = json!(s.name);
            r["ray_type"] = json!(ray_type);
            r["spp"] = json!(if ray_type == "primary" { 1 } else { a.spp });
            r["paper_trv_utilisation"] = json!(paper.map(|p| p.1[0] / 100.0));
            r["paper_ist_utilisation"] = json!(paper.map(|p| p.1[1] / 100.0));
            r["paper_l1_hit_rate"] = json!(paper.map(|p| p.2[0] / 100.0));
            r["paper_l2_hit_rate"] = json!(paper.map(|p| p.2[1] / 100.0));
            r["paper_ist_hit_rate"] = json!(paper.map(|p| p.2[2] / 100.0));
            r["paper_trv_steps_per_ray"] = json!(paper.map(|p| p.3[0]));
            r["paper_ist_steps_per_ray"] = json!(paper.map(|p| p.3[1]));
            r["paper_traffic_gb_per_s"] = json!(paper.map(|p| p.4));
            r["paper_est_mrays_per_s"] = json!(paper.map(|p| p.5));
            rows.push(r);
            pb.inc(1);
        }
    }
    pb.finish_and_clear();
    Ok(rows)
}

pub fn table7(a: &Args, scenes: &[Scene], hw: &Hw) -> anyhow::Result<Vec<Value>> {
    let hw = static_hw(hw, a);
    let pb = crate::tables::progress_bar(scenes.len() * 2);
    let mut rows = Vec::new();
    for s in scenes {
        let fr = middle_frame(s);
        let (_, _, diffuse) = static_waves(a, s, &fr);
        for reuse in [false, true] {
            pb.set_message(format!("{} reuse {reuse}", s.name));
            let w = emulate_wave(&diffuse, RayKind::Closest, &fr, a, &hw, reuse);
            let mut r = wave_row(&hw, &w);
            let paper = (s.name == "fairy").then(|| PAPER_TABLE7_FAIRY.iter().find(|p| p.0 == reuse)).flatten();
            r["scene"] = json!(s.name);
            r["ray_type"] = json!("diffuse");
            r["reuse"] = json!(reuse);
            r["spp"] = json!(a.spp);
            r["paper_trv_utilisation"] = json!(paper.map(|p| p.1[0] / 100.0));
            r["paper_ist_utilisation"] = json!(paper.map(|p| p.1[1] / 100.0));
            r["paper_l1_hit_rate"] = json!(paper.map(|p| p.2[0] / 100.0));
            r["paper_l2_hit_rate"] = json!(paper.map(|p| p.2[1] / 100.0));
            r["paper_est_mrays_per_s"] = json!(paper.map(|p| p.3));
            rows.push(r);
            pb.inc(1);
        }
    }
    pb.finish_and_clear();
    Ok(rows)
}

pub fn print_rows(table: u32, rows: &[Value]) {
    let f = |r: &Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    let p = |r: &Value, k: &str| r[k].as_f64().map_or("-".to_string(), |x| format!("{:.0}", x * 100.0));
    let n = |r: &Value, k: &str, d: usize| r[k].as_f64().map_or("-".to_string(), |x| format!("{x:.d$}"));
    match table {
        4 => {
            println!(
                "{:<7} {:>2} | {:>6} {:>15} {:>11} {:>8} {:>6} {:>8} | paper: {:>6} {:>15} {:>11} {:>8} {:>6}",
                "scene",
                "D",
                "Mrays",
                "refit/L1/L2/IST",
                "TRV/IST",
                "MB/frame",
                "FPS",
                "limit",
                "Mrays",
                "refit/L1/L2/IST",
                "TRV/IST",
                "MB/frame",
                "FPS"
            );
            for r in rows {
                println!(
                    "{:<7} {:>2} | {:>6.2} {:>15} {:>11} {:>8.1} {:>6.0} {:>8} | {:>13} {:>15} {:>11} {:>8} {:>6}",
                    r["scene"].as_str().unwrap_or(""),
                    r["depth"],
                    f(r, "rays_per_frame") / 1e6,
                    format!(
                        "{}/{}/{}/{}",
                        p(r, "bv_refit_hit_rate"),
                        p(r, "l1_hit_rate"),
                        p(r, "l2_hit_rate"),
                        p(r, "ist_hit_rate")
                    ),
                    format!("{:.1}/{:.2}", f(r, "trv_steps_per_ray"), f(r, "ist_steps_per_ray")),
                    f(r, "traffic_mb_per_frame"),
                    f(r, "est_fps"),
                    r["bottleneck"].as_str().unwrap_or(""),
                    r["paper_rays_per_frame"].as_f64().map_or("-".into(), |x| format!("{:.1}", x / 1e6)),
                    format!(
                        "{}/{}/{}/{}",
                        p(r, "paper_bv_refit_hit_rate"),
                        p(r, "paper_l1_hit_rate"),
                        p(r, "paper_l2_hit_rate"),
                        p(r, "paper_ist_hit_rate")
                    ),
                    format!("{}/{}", n(r, "paper_trv_steps_per_ray", 1), n(r, "paper_ist_steps_per_ray", 1)),
                    n(r, "paper_traffic_mb_per_frame", 1),
                    n(r, "paper_est_fps", 0),
                );
            }
            println!("Estimated on the timing model (hw/hart.toml): 6 T&I units, 4 GTUs, 500 MHz; frames overlap GTU and T&I work.");
        }
        _ => {
            println!(
                "{:<7} {:<8} {:>6} | {:>7} {:>10} {:>11} {:>6} {:>8} {:>12} | paper: {:>7} {:>10} {:>11} {:>8}",
                "scene",
                "rays",
                "reuse",
                "TRV/IST",
                "L1/L2/IST",
                "steps",
                "GB/s",
                "Mrays/s",
                "limit",
                "TRV/IST",
                "L1/L2/IST",
                "steps",
                "Mrays/s"
            );
            for r in rows {
                println!(
                    "{:<7} {:<8} {:>6} | {:>7} {:>10} {:>11} {:>6.1} {:>8.0} {:>12} | {:>14} {:>10} {:>11} {:>8}",
                    r["scene"].as_str().unwrap_or(""),
                    r["ray_type"].as_str().unwrap_or(""),
                    r["reuse"].as_bool().map_or("on".to_string(), |b| if b { "on".into() } else { "off".into() }),
                    format!("{}/{}", p(r, "trv_utilisation"), p(r, "ist_utilisation")),
                    format!("{}/{}/{}", p(r, "l1_hit_rate"), p(r, "l2_hit_rate"), p(r, "ist_hit_rate")),
                    format!("{:.1}/{:.1}", f(r, "trv_steps_per_ray"), f(r, "ist_steps_per_ray")),
                    f(r, "traffic_gb_per_s"),
                    f(r, "est_mrays_per_s"),
                    r["bound"].as_str().unwrap_or(""),
                    format!("{}/{}", p(r, "paper_trv_utilisation"), p(r, "paper_ist_utilisation")),
                    format!(
                        "{}/{}/{}",
                        p(r, "paper_l1_hit_rate"),
                        p(r, "paper_l2_hit_rate"),
                        p(r, "paper_ist_hit_rate")
                    ),
                    format!("{}/{}", n(r, "paper_trv_steps_per_ray", 1), n(r, "paper_ist_steps_per_ray", 1)),
                    n(r, "paper_est_mrays_per_s", 0),
                );
            }
            println!("Estimated on the timing model with 8 memory channels (paper §4.4). Paper values exist for fairy only (its other scenes are not built in).");
        }
    }
}
