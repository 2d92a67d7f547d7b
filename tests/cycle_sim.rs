//! The cycle-level simulation of the T&I units (`hart::cycle`): every ray ends as the golden
//! model traces it, every pipeline cycle is counted once, the caches see the golden unit's
//! accesses, the cycles are at least the issue bound, and the same input gives the same
//! cycles.

mod common;

use common::Frame;
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::bvh::Node;
use hart::cycle::{self, CycleConfig, CycleReport, MemorySharing, Workload};
use hart::golden::dispatch::Dispatch;
use hart::golden::unit::{emulate, UnitConfig};
use hart::golden::{tni, Ray, RayKind, TniConfig, Tree};
use hart::model::Hw;
use hart::scene::rng::Rng;

/// Each built-in scene's frame with camera rays and random rays (as incoherent as secondary
/// rays).
fn workloads() -> Vec<(String, Frame, Vec<Ray>, Vec<Ray>)> {
    common::scene_workloads(96, 60, 3000)
}

/// Every cycle of every pipeline is busy or charged to one cause; utilisation at most 1.
fn check_accounting(what: &str, r: &CycleReport) {
    assert_eq!(r.trv_busy + r.trv_stalls.total(), r.cycles * r.trv_pipes, "{what}: TRV cycles {r:?}");
    assert_eq!(r.ist_busy + r.ist_stalls.total(), r.cycles * r.ist_pipes, "{what}: IST cycles {r:?}");
    assert!(r.trv_utilisation() <= 1.0 && r.ist_utilisation() <= 1.0, "{what}");
}

/// The invariants of one simulation against the golden model on the same rays: each ray's hit
/// and counters are `golden::tni::trace`'s; the TRV L1 sees the golden unit's accesses (the same
/// passes, the same reuse); a busy TRV cycle is a TRV pass and a busy IST cycle an IST step;
/// the cycles are at least the issue bound.
fn check_against_golden(what: &str, rays: &[Ray], kind: RayKind, tree: &Tree, cfg: &CycleConfig) -> CycleReport {
    let tcfg = TniConfig::default();
    let (sim, _) = cycle::simulate(&Workload::wave(rays, kind), tree, &tcfg, cfg, Vec::new());
    let r = sim.report;
    check_accounting(what, &r);
    for u in &sim.units {
        check_accounting(what, u);
    }
    for (i, ray) in rays.iter().enumerate() {
        assert!(sim.results[i] == tni::trace(*ray, kind, tree, &tcfg, &mut ()), "{what}: ray {i}");
    }
    let (_, golden) = emulate(rays, kind, tree, &tcfg, &cfg.unit);
    assert_eq!(r.caches.trv_l1.accesses(), golden.trv_l1.accesses(), "{what}: TRV L1 accesses");
    assert_eq!(r.caches.reuse_hits, golden.reuse_hits, "{what}: reuse hits");
    assert_eq!(r.caches.ist_l1.accesses(), golden.ist_l1.accesses(), "{what}: IST L1 accesses");
    assert!(r.caches.l1_in_flight <= r.caches.trv_l1.hits && r.caches.ist_in_flight <= r.caches.ist_l1.hits, "{what}");
    let (trv, ist) =
        sim.results.iter().fold((0u64, 0u64), |(t, i), (_, s)| (t + s.trv_steps as u64, i + s.ist_steps as u64));
    assert_eq!((r.trv_steps, r.ist_steps, r.rays), (trv, ist, rays.len() as u64), "{what}");
    if cfg.unit.two_pass {
        assert_eq!(r.trv_busy, trv, "{what}: one busy TRV cycle per ray-box test");
    }
    assert_eq!(r.ist_busy, ist, "{what}: one busy IST cycle per ray-triangle test");
    // The issue bounds of the analytical model: steps over pipelines.
    assert!(r.cycles * r.trv_pipes >= r.trv_busy && r.cycles * r.ist_pipes >= ist, "{what}");
    assert!(r.cycles as f64 >= cycle_issue_bound(&r), "{what}");
    r
}

fn cycle_issue_bound(r: &CycleReport) -> f64 {
    (r.trv_busy as f64 / r.trv_pipes as f64).max(r.ist_busy as f64 / r.ist_pipes as f64)
}

/// On every built-in scene, camera and random rays, every dispatcher, shared and split
/// channels, with and without accumulation buffers: the invariants hold, and the same input
/// gives the same cycles.
#[test]
fn every_ray_ends_as_the_golden_model_traces_it_on_every_scene() {
    let hw = Hw::default();
    for (name, f, camera, random) in workloads() {
        for (rays, kind, which) in [(&camera, RayKind::Closest, "camera"), (&random, RayKind::Shadow, "random")] {
            for dispatch in Dispatch::ALL {
                for memory in [MemorySharing::Split, MemorySharing::Shared] {
                    for accumulate in [true, false] {
                        let base = CycleConfig::of(&hw);
                        let cfg =
                            CycleConfig { memory, unit: UnitConfig { dispatch, accumulate, ..base.unit }, ..base };
                        let what = format!("{name}, {which} rays, {dispatch:?}, {memory:?}, accumulate {accumulate}");
                        let a = check_against_golden(&what, rays, kind, &f.tree(), &cfg);
                        let (again, _) = cycle::simulate(
                            &Workload::wave(rays, kind),
                            &f.tree(),
                            &TniConfig::default(),
                            &cfg,
                            Vec::new(),
                        );
                        assert_eq!(a, again.report, "{what}: a second run differs");
                    }
                }
            }
        }
    }
}

/// Random hardware files (units, TRV units, slots, caches, banks, latencies, bandwidth, node
/// passes, reuse, the IST queue, the dispatcher rate): the invariants hold on every one.
#[test]
fn random_hardware_files_keep_the_invariants() {
    let s = hart::scene::spec::load("fairy").unwrap();
    let f = Frame::of(&s, 0.5 * s.duration_s, &BuildParams::default());
    let (lo, hi) = f.bounds();
    let camera = common::camera_rays(&s, 0.5 * s.duration_s, 48, 30);
    let random = common::random_rays(lo, hi, 800, 3);
    let mut rng = Rng::new(41);
    let mut pick = |xs: &[u32]| xs[(rng.next_u64() % xs.len() as u64) as usize];
    for case in 0..40 {
        let mut hw = Hw::default();
        hw.tni.units = pick(&[1, 2, 3, 6]);
        hw.tni.trv_per_unit = pick(&[1, 2, 4, 16]);
        hw.tni.slots_per_trv = pick(&[1, 4, 8, 32]);
        hw.tni.accumulation_buffer = 32;
        hw.tni.ist_per_unit = pick(&[1, 2]);
        hw.tni.ist_queue = pick(&[0, 1]) == 1;
        hw.tni.node_passes = pick(&[1, 2]);
        hw.tni.accumulation = pick(&[0, 1]) == 1;
        hw.tni.rd_rays_per_cycle = pick(&[1, 4]);
        hw.tni.l2_latency = pick(&[1, 3, 10]) as f64;
        hw.tni.memory_channels = pick(&[1, 2, 6, 8]);
        hw.tni.dispatch = Dispatch::ALL[pick(&[0, 1, 2]) as usize].name().into();
        hw.memory.latency_ns = pick(&[2, 100, 400]) as f64;
        hw.memory.channel_gb_per_s = pick(&[1, 8, 64]) as f64;
        hw.memory.sharing = ["split", "shared"][pick(&[0, 1]) as usize].into();
        hw.caches.trv_l1.size_bytes = pick(&[1024, 16384]);
        hw.caches.trv_l1.ways = pick(&[1, 2, 4]);
        hw.caches.trv_l2.size_bytes = pick(&[8192, 524288]);
        hw.caches.l2_banks = pick(&[1, 8]);
        hw.caches.reuse = pick(&[0, 1]) == 1;
        hw.validate().unwrap_or_else(|e| panic!("case {case}: {e}"));
        let cfg = CycleConfig::of(&hw);
        let what = format!("case {case}: {hw:?}");
        check_against_golden(&what, &camera, RayKind::Closest, &f.tree(), &cfg);
        check_against_golden(&what, &random, RayKind::Shadow, &f.tree(), &cfg);
    }
}

/// One ray through a root and two leaves of one triangle each, on one TRV unit of one slot,
/// cold caches, one L2 bank, one 16 B/cycle channel: every cycle counted by hand. The nodes
/// are at bytes 32 and 64 (blocks 0 and 1), the primAABB at 4096 (block 64), the triAccel at
/// 8192 (block 128); every access misses to memory: a request made in cycle c arrives in
/// c + 4 (the block's transfer) + 50 (the latency).
#[test]
fn a_single_ray_follows_the_schedule_counted_by_hand() {
    let tris = vec![
        [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.1), Vec3::new(0.0, 1.0, 0.2)],
        [Vec3::new(3.0, 0.0, 0.0), Vec3::new(4.0, 0.0, 0.1), Vec3::new(3.0, 1.0, 0.2)],
    ];
    let (prims, accs) = hart::golden::gtu::geometry(&tris, &[0, 1]);
    let leaf = |i: usize| Node { min: prims[i].min, max: prims[i].max, link: i as u32, meta: 1 };
    let (l, r) = (leaf(0), leaf(1));
    let root = Node { min: [0.0, 0.0, 0.0], max: [4.0, 1.0, 0.2], link: 1, meta: 0 };
    let nodes = [root, l, r];
    let tree = Tree { nodes: &nodes, prims: &prims, tris: &accs, verts: &[] };
    let ray = Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, -1.0), 0.0, f32::INFINITY);
    let mut hw = Hw::default();
    (hw.tni.units, hw.tni.trv_per_unit, hw.tni.slots_per_trv) = (1, 1, 1);
    hw.caches.l2_banks = 1;
    hw.tni.memory_channels = 1;
    hw.memory.sharing = "shared".into();
    let cfg = CycleConfig { unit: UnitConfig { chunk: 1, ..CycleConfig::of(&hw).unit }, ..CycleConfig::of(&hw) };
    assert_eq!(
        (cfg.trv_pipeline, cfg.ist_pipeline, cfg.l1_latency, cfg.l2_latency, cfg.memory_latency),
        (9, 37, 1, 3, 50)
    );
    assert_eq!(cfg.channel_bytes_per_cycle, 16.0);
    let (sim, _) =
        cycle::simulate(&Workload::wave(&[ray], RayKind::Closest), &tree, &TniConfig::default(), &cfg, Vec::new());
    let r = sim.report;
    // c0: the RD deals the ray. c1: LCHD misses block 0 (a bubble); c2: the L2 bank misses and
    // asks memory after its 3 cycles: request at 5, transfer 5..9, arrival 59. c59: LCHD's test
    // (busy), out of the pipeline at 68. c68: RCHD misses block 1; bank at 69, request at 72,
    // arrival 126; test at 126, out at 135. c135: PRIM misses block 64; bank at 136, request at
    // 139, arrival 193; test at 193, out at 202. c202: the IST misses block 128, request at 203,
    // arrival 257; test at 257, out at 257 + 37 = 294: the ray returns in cycle 294.
    assert_eq!(r.cycles, 295, "{r:?}");
    assert_eq!((r.trv_busy, r.ist_busy), (3, 1));
    let s = r.trv_stalls;
    // c0 has no ray yet (dispatch); from c1 the RD has no ray left, so every idle cycle is drain.
    assert_eq!((s.dispatch, s.l1_miss, s.drain), (1, 3, 295 - 1 - 3 - 3), "{s:?}");
    assert_eq!((r.ist_stalls.idle, r.ist_stalls.l1_miss, r.ist_stalls.drain), (1, 1, 295 - 1 - 1 - 1));
    assert_eq!((r.caches.trv_l1.misses, r.caches.trv_l2.misses, r.caches.ist_l1.misses, r.memory_blocks), (3, 3, 1, 4));
    assert_eq!(r.channel_wait_cycles, 0.0);
    let (hit, stats) = sim.results[0];
    assert_eq!((hit.map(|h| h.id), stats.trv_steps, stats.ist_steps), (Some(0), 3, 1));
}

/// A frame of every built-in scene with two forced reflections and their shadow rays, traced
/// by the renderer and simulated in both secondary orders: every wave's rays end as the
/// renderer's golden model traced them (in the mixed order too, where a ray's children enter
/// when it returns), the frame's counts are the waves' sums, and the accounting holds.
#[test]
fn both_secondary_orders_end_every_ray_of_a_frame_as_the_renderer_traced_it() {
    use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
    use hart::render::cpu::{CpuBackend, SHADE_CHUNK};
    for name in hart::scene::spec::builtin_names() {
        let scene = hart::scene::spec::load(name).unwrap();
        let s = hart::render::RenderSettings { forced: true, ..common::render_settings(64, 40, 2) };
        let cfg = SchedulerConfig { policy: Rebuild::Sync, params: BuildParams::default(), heuristic_ratio: 1.2 };
        let time = frame_time(3);
        let tris = scene.triangles_at(time);
        let plan = Scheduler::new(cfg).frame(3, &tris, &scene.signature(time));
        let tables = hart::render::shade_materials(&scene);
        let input = hart::render::FrameInput::new(&scene, time, &tris, &plan.topology, &tables, s.width, s.height);
        let hw = Hw::default();
        let (img, checked) = CpuBackend.render_then(&input, &s, SHADE_CHUNK, true, |tree, traced| {
            let waves = hart::render::cpu::cycle_waves(&traced).unwrap();
            assert!(waves.len() >= 3, "{name}: a frame with reflections has at least three waves");
            let mut totals = Vec::new();
            for order in [cycle::SecondaryOrder::Waves, cycle::SecondaryOrder::Mixed] {
                let c = CycleConfig { order, ..CycleConfig::of(&hw) };
                let (hits, f) = cycle::frame(&waves, tree, &s.tni, &c);
                check_accounting(name, &f.total);
                for (w, (wr, h)) in waves.iter().zip(&hits).enumerate() {
                    assert_eq!(h.len(), wr.rays.len(), "{name} {order:?} wave {w}");
                    for (i, ray) in wr.rays.iter().enumerate() {
                        let g = tni::trace(*ray, wr.kind, tree, &s.tni, &mut ());
                        assert!(h[i] == g, "{name} {order:?} wave {w} ray {i}");
                    }
                    assert_eq!(f.waves[w].rays, wr.rays.len() as u64, "{name} {order:?} wave {w}");
                }
                let rays: u64 = f.waves.iter().map(|w| w.rays).sum();
                let l1: u64 = f.waves.iter().map(|w| w.caches.trv_l1.accesses()).sum();
                assert_eq!((rays, l1), (f.total.rays, f.total.caches.trv_l1.accesses()), "{name} {order:?}");
                totals.push(f.total);
            }
            // The same passes and the same reuse in either order: the same L1 accesses.
            assert_eq!(totals[0].caches.trv_l1.accesses(), totals[1].caches.trv_l1.accesses(), "{name}");
            totals[0].rays
        });
        assert_eq!(checked, img.rays(), "{name}: the simulation saw every ray the frame traced");
    }
}
