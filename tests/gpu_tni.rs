//! The T&I unit on the GPU against its twins, on every built-in scene (reduced image sizes),
//! stacks 0, 1, 2 and 8, primary, shadow and reflection rays, Wald's IST with and without
//! primAABB tests and the watertight IST, cache-data reuse on and off:
//! - `emulate` and `fast` (counting) give each ray the golden model's hit (triangle, t,
//!   barycentrics) and TRV/IST counters;
//! - the emulated caches' counters equal those of the CPU twin of the unit (`unit::emulate`).
//!
//! On llvmpipe all of it is bit for bit; on another GPU a t may move within
//! `common::OTHER_GPU_T_ULPS` (see there why).

mod common;

use common::{assert_rays_equal, camera_rays, Frame};
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::golden::{tni, unit, wavefront, Hit, Ist, Ray, RayKind, RayStats, TniConfig};
use hart::gpu::tni::{KernelKind, Tni};
use hart::scene;

/// Primary rays, and shadow and reflection rays from their hits.
fn waves(s: &scene::Scene, f: &Frame, t: f32) -> Vec<(&'static str, RayKind, Vec<Ray>)> {
    let primary = camera_rays(s, t, 96, 60);
    let light = Vec3::from(s.light.unwrap().position);
    let hits = wavefront::trace_wave(&primary, RayKind::Closest, &f.tree(), &TniConfig::default());
    let (shadow, refl) = wavefront::secondary(&primary, &hits, &f.tree(), Some(light));
    vec![
        ("primary", RayKind::Closest, primary),
        ("shadow", RayKind::Shadow, shadow),
        ("reflection", RayKind::Closest, refl),
    ]
}

/// For each of `names`: the scene's middle frame built and uploaded, then `body` on each of its
/// waves, with the scene's name, its tree on both sides, the wave's name, ray type and rays.
fn for_each_wave<'n>(
    ctx: &hart::gpu::GpuContext,
    g: &mut Tni,
    names: impl IntoIterator<Item = &'n str>,
    mut body: impl FnMut(&mut Tni, &str, &tni::Tree, &hart::gpu::tni::GpuTree, &'static str, RayKind, &[Ray]),
) {
    for name in names {
        let s = scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let f = Frame::of(&s, t, &BuildParams { parallel: true, ..BuildParams::default() });
        let tree = f.tree();
        let gtree = g.upload(ctx, &tree).unwrap();
        for (wave, kind, rays) in waves(&s, &f, t) {
            body(g, name, &tree, &gtree, wave, kind, &rays);
        }
    }
}

/// Every scene, wave and stack size with `ist`, with and without primAABB tests: emulate and
/// fast against the golden model, and the caches against the unit's twin.
fn kernels_equal_their_twins(ist: Ist) {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut tni_gpu = Tni::new(&ctx).unwrap();
    let mut compared = 0usize;
    // Hits per wave type over all scenes: each must have some, or nothing was compared.
    let mut hits: std::collections::BTreeMap<&str, usize> = Default::default();
    for_each_wave(&ctx, &mut tni_gpu, scene::spec::builtin_names(), |g, name, tree, gtree, wave, kind, rays| {
        for stack_size in [0, 1, 2, 8] {
            // The accumulation buffers' waits on at the paper's stack of 8 (a dispatch a round),
            // off at 0, 1 and 2 (128 rounds a dispatch): both paths on every scene and wave.
            let memory_rounds = (stack_size == 8) as u32;
            let ucfg = unit::UnitConfig { units: 3, memory_rounds, ..Default::default() };
            for prim_aabb in [true, false] {
                let cfg = TniConfig { stack_size, prim_aabb, ist };
                let what = format!(
                    "{name} {wave} {ist:?} stack {stack_size} primAABB {prim_aabb} memory {memory_rounds} rounds"
                );
                let golden: Vec<(Option<Hit>, RayStats)> =
                    rays.iter().map(|r| tni::trace(*r, kind, tree, &cfg, &mut ())).collect();
                *hits.entry(wave).or_default() += golden.iter().filter(|(h, _)| h.is_some()).count();
                let mut trace = |k| g.trace(&ctx, gtree, rays, kind, &cfg, k, &ucfg, true).unwrap();
                let em = trace(KernelKind::Emulate);
                let fast = trace(KernelKind::Fast);
                let all = assert_rays_equal(&format!("{what} (emulate)"), exact, &golden, &em.results(), true);
                assert_rays_equal(&format!("{what} (fast)"), exact, &golden, &fast.results(), true);
                let (_, twin) = unit::emulate(rays, kind, tree, &cfg, &ucfg);
                let caches = em.caches.unwrap();
                if exact || all {
                    assert_eq!(caches, twin, "{what}: cache counters differ from the twin");
                }
                assert!(caches.trv_l1.accesses() > 0 && caches.rounds > 0, "{what}: {caches:?}");
                compared += rays.len();
            }
        }
    });
    eprintln!("{ist:?}: {compared} rays compared, hits per wave type {hits:?} (exact: {exact})");
    assert!(hits.len() == 3 && hits.values().all(|&n| n > 0), "{hits:?}");
}

#[test]
fn wald_kernels_equal_their_twins() {
    kernels_equal_their_twins(Ist::Wald);
}

#[test]
fn watertight_kernels_equal_their_twins() {
    kernels_equal_their_twins(Ist::Watertight);
}

/// `emulate` on the GPU and its twin on the same rays: each ray's hit and counters equal, and the
/// caches' counters (rounds and IST stalls among them) equal where the hits are. Returns the
/// twin's rays and counters.
#[allow(clippy::too_many_arguments)]
fn emulate_equals_twin(
    ctx: &hart::gpu::GpuContext,
    g: &mut Tni,
    gtree: &hart::gpu::tni::GpuTree,
    tree: &tni::Tree,
    rays: &[Ray],
    kind: RayKind,
    cfg: &TniConfig,
    ucfg: &unit::UnitConfig,
    what: &str,
) -> (Vec<(Option<Hit>, RayStats)>, unit::UnitReport) {
    let exact = common::exact(ctx);
    let em = g.trace(ctx, gtree, rays, kind, cfg, KernelKind::Emulate, ucfg, true).unwrap();
    let (twin_rays, twin) = unit::emulate(rays, kind, tree, cfg, ucfg);
    let all = assert_rays_equal(what, exact, &twin_rays, &em.results(), true);
    if exact || all {
        assert_eq!(em.caches.unwrap(), twin, "{what}: cache counters");
    }
    (twin_rays, twin)
}

/// Without cache-data reuse: every scene and wave, both ISTs, at the paper's stack; the caches
/// equal the twin's with reuse off, and reuse's hits are gone.
#[test]
fn caches_without_reuse_equal_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    for_each_wave(&ctx, &mut g, scene::spec::builtin_names(), |g, name, tree, gtree, wave, kind, rays| {
        for ist in [Ist::Wald, Ist::Watertight] {
            let cfg = TniConfig { ist, ..Default::default() };
            // The accumulation buffers' waits with Wald's IST (a dispatch a round), none with
            // the watertight one.
            let memory_rounds = if ist == Ist::Wald { 1 } else { 0 };
            let ucfg = unit::UnitConfig { units: 3, reuse: false, memory_rounds, ..Default::default() };
            let what = format!("{name} {wave} {ist:?} without reuse");
            let (_, caches) = emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what);
            assert_eq!(caches.reuse_hits, 0, "{what}");
        }
    });
}

/// One TRV pass per inner node (`node_passes = 1`) and Fig. 6's two: the GPU equals the twin in
/// both; the rays' hits and step counts are the same in both (the passes change when a child is
/// tested, not what); the second pass reads the block the first fetched, so with two passes
/// the L1 sees an access more per inner node and the reuse scheme serves most of them.
#[test]
fn one_and_two_passes_per_inner_node_equal_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    for_each_wave(&ctx, &mut g, ["cloth", "dragon"], |g, name, tree, gtree, wave, kind, rays| {
        let cfg = TniConfig::default();
        let [(one, c1), (two, c2)] = [false, true].map(|two_pass| {
            // The accumulation buffers' waits with the paper's two passes only.
            let ucfg = unit::UnitConfig { units: 3, two_pass, memory_rounds: two_pass as u32, ..Default::default() };
            let what = format!("{name} {wave}, two passes {two_pass}");
            emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what)
        });
        assert!(one == two, "{name} {wave}: hits and steps differ between one and two passes");
        let nodes: u64 = one.iter().map(|(_, st)| st.node_fetches as u64).sum();
        let accesses = |c: &unit::UnitReport| c.trv_l1.hits + c.trv_l1.misses;
        assert_eq!(accesses(&c2), accesses(&c1) + nodes, "{name} {wave}: one more L1 access per inner node");
        assert!(
            c2.reuse_hits >= c1.reuse_hits + nodes * 9 / 10,
            "{name} {wave}: {} reuse hits against {} ({nodes} inner nodes)",
            c2.reuse_hits,
            c1.reuse_hits
        );
        assert!(c2.rounds > c1.rounds, "{name} {wave}: rounds");
    });
}

/// The IST queue (§3.4: the 16 TRV units share one IST) off, at the paper's 32 passes a round
/// and at one: the GPU equals the twin in each, stalls included; the rays' hits and steps are the
/// same in all three (the queue changes when a triangle is tested, not what); off, nothing
/// stalls; an IST that serves one request a round stalls more and takes more rounds.
#[test]
fn the_ist_queue_on_and_off_equals_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    for_each_wave(&ctx, &mut g, ["cloth", "fairy"], |g, name, tree, gtree, wave, kind, rays| {
        for prim_aabb in [true, false] {
            let cfg = TniConfig { prim_aabb, ..TniConfig::default() };
            let [(off, c_off), (_, c_32), (one, c_one)] = [0, 32, 1].map(|ist_per_round| {
                // The accumulation buffers' waits at the paper's 32 only.
                let memory_rounds = (ist_per_round == 32) as u32;
                let ucfg = unit::UnitConfig { units: 3, ist_per_round, memory_rounds, ..Default::default() };
                let what = format!("{name} {wave}, primAABB {prim_aabb}, {ist_per_round} IST passes a round");
                emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what)
            });
            assert!(off == one, "{name} {wave}: hits and steps differ with the queue");
            assert_eq!(c_off.ist_stalls, 0, "{name} {wave}: stalls without a queue");
            assert!(c_one.ist_stalls > c_32.ist_stalls, "{name} {wave}: {c_one:?} against {c_32:?}");
            assert!(c_one.rounds > c_off.rounds, "{name} {wave}: rounds");
        }
    });
}

/// The ray dispatcher's three policies (`golden::dispatch`) on every built-in scene's waves,
/// with and without the accumulation buffers' waits, and on a unit of other shapes (the TRV
/// units' sequences and the rotating start must survive the dispatches a wave is split into):
/// the GPU equals the twin in each; the rays' hits and steps are the same under all three (the
/// dispatcher changes where and when a ray is traced, not what it finds).
#[test]
fn every_dispatcher_equals_the_twin() {
    use hart::golden::dispatch::Dispatch;
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    for_each_wave(&ctx, &mut g, scene::spec::builtin_names(), |g, name, tree, gtree, wave, kind, rays| {
        let cfg = TniConfig::default();
        let mut seen = Vec::new();
        for dispatch in Dispatch::ALL {
            for memory_rounds in [0, 1] {
                let ucfg = unit::UnitConfig { units: 3, dispatch, memory_rounds, ..Default::default() };
                let what = format!("{name} {wave}, {}, memory_rounds {memory_rounds}", dispatch.name());
                seen.push(emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what));
            }
        }
        for (r, _) in &seen[1..] {
            assert!(*r == seen[0].0, "{name} {wave}: hits and steps differ between dispatchers");
        }
        // The policies differ: which rays share an L1 changes its hits.
        let l1 = |i: usize| seen[i].1.trv_l1;
        assert!(l1(0) != l1(2) && l1(0) != l1(4) && l1(2) != l1(4), "{name} {wave}: the L1 does not see the policy");
    });
    let s = scene::spec::load("fairy").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let tree = f.tree();
    let rays = camera_rays(&s, 1.0, 96, 60);
    let gt = g.upload(&ctx, &tree).unwrap();
    for dispatch in Dispatch::ALL {
        for ucfg in [
            unit::UnitConfig { units: 2, trv_units: 12, slots: 8, dispatch, ..Default::default() },
            unit::UnitConfig { units: 1, trv_units: 3, slots: 8, chunk: 5, dispatch, ..Default::default() },
        ] {
            let what = format!("{} units of {} x {}, {}", ucfg.units, ucfg.trv_units, ucfg.slots, dispatch.name());
            emulate_equals_twin(&ctx, &mut g, &gt, &tree, &rays, RayKind::Closest, &TniConfig::default(), &ucfg, &what);
        }
    }
}

/// Warm caches (`[caches] warm`): a frame's waves traced one after another on one `Tni` equal the
/// twin's `emulate_in` on one `FrameCaches`, wave by wave, with and without the waits; the first
/// wave equals a cold one, and a later wave differs from its cold self (it starts with the
/// blocks the waves before it left). `new_frame` empties the caches again.
#[test]
fn warm_caches_carry_over_a_frames_waves_as_in_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut g = Tni::new(&ctx).unwrap();
    let cfg = TniConfig::default();
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let f = Frame::of(&s, t, &BuildParams { parallel: true, ..BuildParams::default() });
        let tree = f.tree();
        let gtree = g.upload(&ctx, &tree).unwrap();
        let waves = waves(&s, &f, t);
        for memory_rounds in [0, 1] {
            let ucfg = unit::UnitConfig { units: 3, memory_rounds, warm_caches: true, ..Default::default() };
            let cold = unit::UnitConfig { warm_caches: false, ..ucfg };
            let mut frame = unit::FrameCaches::default();
            g.new_frame();
            let mut warmed = 0;
            for (i, (wave, kind, rays)) in waves.iter().enumerate() {
                let what = format!("{name} {wave}, memory_rounds {memory_rounds}, warm");
                let em = g.trace(&ctx, &gtree, rays, *kind, &cfg, KernelKind::Emulate, &ucfg, true).unwrap();
                let (twin_rays, twin) = unit::emulate_in(&mut frame, rays, *kind, &tree, &cfg, &ucfg);
                let all = assert_rays_equal(&what, exact, &twin_rays, &em.results(), true);
                if exact || all {
                    assert_eq!(em.caches.unwrap(), twin, "{what}: cache counters");
                }
                let (_, c) = unit::emulate(rays, *kind, &tree, &cfg, &cold);
                if i == 0 {
                    assert_eq!(twin, c, "{what}: the first wave starts cold");
                } else {
                    warmed += (twin != c) as u32;
                }
            }
            assert!(warmed > 0, "{name}: no later wave met a warm cache");
        }
    }
}

/// The ray accumulation buffers (§3.4, §4.2) on every built-in scene: a block from memory
/// arriving 1 (the paper's hardware) and 3 rounds after the next, with the buffers and without
/// them (a miss stalls its TRV pipeline). The GPU equals the twin in each (hits, steps, cache
/// counters, rounds, waits); the rays' hits and steps are those of the twin without waits
/// (waiting changes when a ray makes its passes, not which); longer waits take more rounds and
/// more waits, a stalled pipeline more than a buffered one.
#[test]
fn the_accumulation_buffers_on_and_off_equal_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    for_each_wave(&ctx, &mut g, scene::spec::builtin_names(), |g, name, tree, gtree, wave, kind, rays| {
        let cfg = TniConfig::default();
        let ideal = unit::UnitConfig { units: 3, memory_rounds: 0, ..Default::default() };
        let (ideal_rays, c0) = unit::emulate(rays, kind, tree, &cfg, &ideal);
        let [(r1, c1), (r3, c3), (stalled, c_stall)] =
            [(1, true), (3, true), (1, false)].map(|(memory_rounds, accumulate)| {
                let ucfg = unit::UnitConfig { memory_rounds, accumulate, ..ideal };
                let what = format!("{name} {wave}, memory {memory_rounds} rounds, accumulation {accumulate}");
                emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what)
            });
        for r in [&r1, &r3, &stalled] {
            assert!(*r == ideal_rays, "{name} {wave}: hits and steps differ with waits");
        }
        assert!(c0.rounds < c1.rounds && c1.rounds < c3.rounds, "{name} {wave}: rounds {c0:?} {c1:?} {c3:?}");
        assert!(c_stall.rounds > c1.rounds, "{name} {wave}: stalled {c_stall:?} against buffered {c1:?}");
        assert_eq!(c0.memory_waits, 0, "{name} {wave}: waits without a memory latency");
        assert!(0 < c1.memory_waits && c1.memory_waits < c3.memory_waits, "{name} {wave}: waits {c1:?} {c3:?}");
        assert!(c_stall.memory_waits > c1.memory_waits, "{name} {wave}: a stalled pipeline's waits");
    });
}

/// Every mechanism of the paper's unit off at once, on every built-in scene: one pass per inner
/// node, no IST queue, no waits for memory, no cache-data reuse. With the main comparison above
/// (all of them on), each is on and off on every scene; the GPU equals the twin here too.
#[test]
fn every_mechanism_off_equals_the_twin() {
    let Some(ctx) = common::gpu() else { return };
    let mut g = Tni::new(&ctx).unwrap();
    let ucfg = unit::UnitConfig {
        units: 3,
        two_pass: false,
        ist_per_round: 0,
        memory_rounds: 0,
        reuse: false,
        ..Default::default()
    };
    for_each_wave(&ctx, &mut g, scene::spec::builtin_names(), |g, name, tree, gtree, wave, kind, rays| {
        let cfg = TniConfig::default();
        let what = format!("{name} {wave}, every mechanism off");
        let (_, c) = emulate_equals_twin(&ctx, g, gtree, tree, rays, kind, &cfg, &ucfg, &what);
        assert!(c.ist_stalls == 0 && c.memory_waits == 0 && c.reuse_hits == 0, "{what}: {c:?}");
    });
}

/// Unit shapes other than the paper's: the cache replay's invocations for the TRV L1s, the IST
/// lanes and the L2 banks then share SIMD batches in other ways (12 TRV units: IST lanes 12-19
/// beside L1 lanes 8-11; one TRV unit: every role in one batch; 64 TRV units: 9 batches), and
/// 32-byte blocks make every fetch span two. With the waits (the default) `trace_emulate`
/// replays the caches with these invocations of its own; a unit of 8 slots, too few for that,
/// runs without waits (`replay_caches`). Per-ray counters and cache counters still equal the
/// twin's exactly.
#[test]
fn other_unit_shapes_equal_the_twin() {
    use hart::golden::cache::CacheConfig;
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("dragon").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let tree = f.tree();
    let rays = camera_rays(&s, 1.0, 96, 60);
    let mut g = Tni::new(&ctx).unwrap();
    let gt = g.upload(&ctx, &tree).unwrap();
    let cfg = TniConfig::default();
    let small = |c: CacheConfig| CacheConfig { size_bytes: c.size_bytes / 8, block_bytes: 32, ..c };
    let mut spis = Vec::new();
    for ucfg in [
        unit::UnitConfig { units: 2, trv_units: 12, slots: 8, l2_banks: 4, ..Default::default() },
        unit::UnitConfig {
            units: 2,
            trv_units: 1,
            slots: 96,
            l2_banks: 16,
            trv_l1: small(CacheConfig::TRV_L1),
            trv_l2: small(CacheConfig::TRV_L2),
            ist_l1: small(CacheConfig::IST_L1),
            ..Default::default()
        },
        unit::UnitConfig { units: 1, trv_units: 64, slots: 8, ..Default::default() },
        // With the waits, two slots an invocation (a fourth of the slots is fewer than the
        // caches' 12 invocations), and one (half of them is fewer than 10).
        unit::UnitConfig { units: 2, trv_units: 4, slots: 8, ..Default::default() },
        unit::UnitConfig { units: 2, trv_units: 2, slots: 8, ..Default::default() },
        // Fewer slots than the caches' invocations with the waits: only without them.
        unit::UnitConfig { units: 2, trv_units: 2, slots: 4, memory_rounds: 0, ..Default::default() },
    ] {
        let what = format!("{} units of {} x {}", ucfg.units, ucfg.trv_units, ucfg.slots);
        spis.push(hart::gpu::tni::slots_per_invocation(&ucfg, g.limits.max_invocations));
        let em = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true).unwrap();
        let (twin, report) = unit::emulate(&rays, RayKind::Closest, &tree, &cfg, &ucfg);
        for (i, (_, stats)) in twin.iter().enumerate() {
            assert_eq!(em.records[i].stats(), *stats, "{what}: ray {i}");
        }
        assert!(report.trv_l2.accesses() > 0 && report.ist_l1.accesses() > 0, "{what}: {report:?}");
        assert_eq!(em.caches.unwrap(), report, "{what}: cache counters");
    }
    // Every way trace_emulate lays slots on invocations is among the shapes.
    assert_eq!(spis, [4, 4, 4, 2, 1, 1]);
}

/// On an adapter whose workgroups hold 256 invocations (WebGPU's limit, the browser build), the
/// paper's unit of 16 × 32 slots runs without the waits at two slots an invocation, and a unit
/// that cannot fit (in an adapter's narrower workgroups) is refused with a message: counters equal the twin's as with one slot each.
#[test]
fn webgpu_workgroups_play_two_slots_an_invocation() {
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("fairy").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let tree = f.tree();
    let rays = camera_rays(&s, 1.0, 64, 40);
    let mut g = Tni::new(&ctx).unwrap();
    g.limits.max_invocations = 256;
    let gt = g.upload(&ctx, &tree).unwrap();
    let ucfg = unit::UnitConfig { units: 2, memory_rounds: 0, ..Default::default() };
    assert_eq!(hart::gpu::tni::slots_per_invocation(&ucfg, 256), 2);
    let cfg = TniConfig::default();
    let (_, c) = emulate_equals_twin(&ctx, &mut g, &gt, &tree, &rays, RayKind::Closest, &cfg, &ucfg, "fairy, 256");
    assert!(c.trv_l1.accesses() > 0);
    // An adapter of 64 invocations a workgroup cannot hold 512 slots at 4 an invocation.
    g.limits.max_invocations = 64;
    let e = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true).err();
    let e = e.expect("16 x 32 slots in 64 invocations").to_string();
    assert!(e.contains("at most 64 invocations"), "{e}");
}

/// With the adapter's timestamp queries, a wave's device time is measured: more than nothing,
/// and no more than the host's clock around the same dispatches and readbacks, which brackets it.
#[test]
fn timestamps_time_the_waves_within_the_hosts_clock() {
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("dragon").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let rays = camera_rays(&s, 1.0, 160, 100);
    let mut g = Tni::new(&ctx).unwrap();
    let gt = g.upload(&ctx, &f.tree()).unwrap();
    let (cfg, ucfg) = (TniConfig::default(), unit::UnitConfig::default());
    for kernel in [KernelKind::Fast, KernelKind::Emulate] {
        g.new_frame();
        let out = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, kernel, &ucfg, true).unwrap();
        let timed = ctx.device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        match g.frame_device_ms() {
            Some(d) => {
                assert!(d > 0.0 && d <= out.gpu_ms, "{kernel:?}: {d} ms on the device, {} ms", out.gpu_ms);
                println!("{kernel:?}: {d:.2} ms on the device, {:.2} ms on the host's clock", out.gpu_ms);
            }
            None => assert!(!timed, "{kernel:?}: the adapter has timestamps, the wave no device time"),
        }
    }
}

#[test]
fn counters_are_deterministic_across_runs() {
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("dragon").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let rays = camera_rays(&s, 1.0, 64, 40);
    let mut g = Tni::new(&ctx).unwrap();
    let gt = g.upload(&ctx, &f.tree()).unwrap();
    let ucfg = unit::UnitConfig::default();
    let cfg = TniConfig::default();
    let a = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true).unwrap();
    let b = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true).unwrap();
    assert_eq!(a.records, b.records);
    assert_eq!(a.caches, b.caches);
    // Without cache-data reuse the L1 hit rate drops, and every reuse hit disappears.
    let no_reuse = unit::UnitConfig { reuse: false, ..ucfg };
    let c = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Emulate, &no_reuse, true).unwrap();
    let (with, without) = (a.caches.unwrap(), c.caches.unwrap());
    assert_eq!(without.reuse_hits, 0);
    assert!(with.reuse_hits > 0 && with.trv_l1.hit_rate() > without.trv_l1.hit_rate());
    assert_eq!(with.trv_l1.accesses(), without.trv_l1.accesses());
}

#[test]
fn bad_unit_configurations_are_errors() {
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("cloth").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let mut g = Tni::new(&ctx).unwrap();
    let gt = g.upload(&ctx, &f.tree()).unwrap();
    let rays = camera_rays(&s, 1.0, 8, 8);
    for bad in [
        unit::UnitConfig { slots: 64, ..Default::default() }, // 1024 slots
        unit::UnitConfig { trv_units: 65, slots: 4, ..Default::default() }, // more TRV L1s than the replay has lists for
        unit::UnitConfig { l2_banks: 32, ..Default::default() },
        // With the waits the unit's slots replay its caches: 8 are fewer than 2 TRV L1s and 8 IST lanes.
        unit::UnitConfig { trv_units: 2, slots: 4, ..Default::default() },
        unit::UnitConfig {
            trv_l1: hart::golden::cache::CacheConfig { block_bytes: 48, ..hart::golden::cache::CacheConfig::TRV_L1 },
            ..Default::default()
        },
    ] {
        let e = g.trace(&ctx, &gt, &rays, RayKind::Closest, &TniConfig::default(), KernelKind::Emulate, &bad, true);
        assert!(e.is_err());
    }
    // A wave whose hit records exceed one binding is an error on both kernels and the yardstick,
    // not a panic in the driver's validation.
    let max = hart::gpu::tni::max_wave_rays(&ctx) as usize;
    let many = vec![rays[0]; max + 1];
    for k in [KernelKind::Fast, KernelKind::Emulate] {
        let e = g.trace(&ctx, &gt, &many, RayKind::Closest, &TniConfig::default(), k, &Default::default(), false);
        let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains(&format!("{} rays exceeds the {max}", max + 1)), "{k:?}: {msg}");
    }
    let plain = hart::gpu::plain::Plain::new(&ctx).unwrap();
    let msg = plain.trace(&ctx, &gt, &many, RayKind::Closest).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains(&format!("exceeds the {max}")), "plain: {msg}");
}

/// The loop-cap canary on both kernels: with a budget over llvmpipe's cap, `fast` reports a loop
/// count at the cap and `emulate` reports a cut dispatch — an error, never a wrong answer. (On
/// an adapter without the cap both must simply succeed.)
#[test]
fn a_budget_over_the_loop_cap_is_caught_on_every_kernel() {
    let Some(ctx) = common::gpu() else { return };
    let s = scene::spec::load("cloth").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    // Enough work that one invocation must count past the cap: one workgroup of fast's 64
    // persistent slots takes the 2.3M rays, over 36,000 each.
    let rays = camera_rays(&s, 1.0, 1920, 1200);
    let few = camera_rays(&s, 1.0, 480, 300);
    let mut g = Tni::new(&ctx).unwrap();
    let gt = g.upload(&ctx, &f.tree()).unwrap();
    // Without the accumulation buffers' waits: with them a dispatch is one round, far below the cap.
    let ucfg = unit::UnitConfig { units: 1, memory_rounds: 0, ..Default::default() };
    let cfg = TniConfig::default();
    g.limits = hart::gpu::tni::Limits {
        fast_budget: 1_000_000,
        emulate_budget: 1_000_000,
        retry: false,
        fast_groups: 1,
        ..g.limits
    };
    let fast = g.trace(&ctx, &gt, &rays, RayKind::Closest, &cfg, KernelKind::Fast, &ucfg, false);
    let em = g.trace(&ctx, &gt, &few, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true);
    if ctx.summary.is_llvmpipe() {
        let e = fast.err().expect("fast: a loop past the cap went unnoticed");
        assert!(e.to_string().contains("65535"), "{e}");
        let e = em.err().expect("emulate: a cut dispatch went unnoticed");
        assert!(matches!(e, hart::gpu::GpuError::LoopCut { .. }), "{e}");
    } else {
        assert!(fast.is_ok() && em.is_ok());
    }
    // With the default limits both succeed, and the retry path is exercised by a budget that is
    // too large but retried.
    g.limits = hart::gpu::tni::Limits { emulate_budget: 200_000, ..hart::gpu::tni::Limits::of(&ctx) };
    if let Err(e) = g.trace(&ctx, &gt, &few, RayKind::Closest, &cfg, KernelKind::Emulate, &ucfg, true) {
        panic!("emulate with a retried budget: {e}");
    }
}
