//! The tree pipeline (paper §3.2, Fig. 1; `gpu::slots`, `render::pipeline`): three device tree
//! slots rotating through upload, GTU and T&I. Pipelined and sequential runs give bit-identical
//! images and counters; a slow builder racing a fast render loop never gets a slot written
//! while it is read (the host's state machine and the device's generation check both watch);
//! the device check equals its twin.

mod common;

use hart::bvh::{build, BuildParams};
use hart::frame::{Rebuild, Scheduler, SchedulerConfig};
use hart::gpu::slots::{self, Stage};
use hart::gpu::wavefront::GpuBackend;
use hart::gpu::{buffer_init, storage_buffer, Kernel};
use hart::render::cpu::CpuBackend;
use hart::render::pipeline::{FrameLoop, FrameSource, Rendered};
use hart::render::{pixel_differences, shade_materials, Backend, RenderSettings};
use hart::scene::{spec, Scene};
use std::sync::Arc;

fn scheduler(policy: Rebuild) -> Scheduler {
    Scheduler::new(SchedulerConfig { policy, params: BuildParams::default(), heuristic_ratio: 1.2 })
}

/// `n` frames of `scene` through the frame loop on `backend`, each handed to `each`.
fn run_loop(
    backend: &mut dyn Backend,
    sched: &mut Scheduler,
    scene: &Scene,
    s: &RenderSettings,
    n: u32,
    pipeline: bool,
    each: &mut dyn FnMut(&Rendered, &FrameSource),
) {
    let tables = shade_materials(scene);
    let src = FrameSource { scene, tables: &tables, width: s.width, height: s.height, period_s: None };
    let mut frames = FrameLoop::new(pipeline);
    for f in 0..n {
        let upcoming: Vec<u32> = (f..n.min(f + 3)).collect();
        let r = frames
            .next(backend, sched, &src, s, &upcoming, None, &mut |_, _, _| {})
            .unwrap_or_else(|e| panic!("{}: frame {} ({:?}): {:#}", scene.name, e.frame, e.stage, e.error));
        assert_eq!(r.planned.frame, f);
        each(&r, &src);
    }
}

/// On every built-in scene, refitting one topology (so each slot's GTU recomputes only what
/// moved since that slot's last frame): the pipelined images, T&I counters and GTU counters
/// equal the sequential ones bit for bit, the slots rotate 0, 1, 2, … with the tree two turns old from the
/// third frame on (§5), and the device's slot check passes on every frame.
#[test]
fn pipelined_frames_equal_sequential_frames_on_every_scene() {
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuBackend::new(ctx).unwrap();
    gpu.set_slot_check(true);
    let s = common::render_settings(96, 60, 2);
    for name in spec::builtin_names() {
        let scene = spec::load(name).unwrap();
        let mut runs = Vec::new();
        for pipeline in [false, true] {
            let mut out = Vec::new();
            let mut sched = scheduler(Rebuild::Refit);
            run_loop(&mut gpu, &mut sched, &scene, &s, 7, pipeline, &mut |r, _| {
                out.push((r.image.srgb8(), r.image.totals(), r.image.gtu, r.slot.expect("a GPU frame has a slot")));
            });
            runs.push(out);
        }
        for (f, (off, on)) in runs[0].iter().zip(&runs[1]).enumerate() {
            assert!(off.0 == on.0, "{name} frame {f}: the images differ");
            assert_eq!(off.1, on.1, "{name} frame {f}: T&I counters");
            assert_eq!((off.3.slot, off.3.tree_age_frames), (0, 0), "{name} frame {f}: sequential slot");
            assert_eq!(on.3.slot, f as u32 % 3, "{name} frame {f}: the slots rotate");
            assert_eq!(on.3.tree_age_frames, (f as u32).min(2), "{name} frame {f}: the tree's age");
            // A slot takes a new topology as a device copy of the previous frame's slot, and
            // from then on recomputes what moved since its own last frame, which for every
            // built-in scene is what moved since the frame before.
            assert_eq!(
                (off.2.records, off.2.nodes_refit, off.2.levels),
                (on.2.records, on.2.nodes_refit, on.2.levels),
                "{name} frame {f}: GTU counters"
            );
            assert_eq!(off.2.copied_bytes, 0, "{name} frame {f}: one slot copies nothing");
            assert_eq!(on.2.copied_bytes > 0, f == 1 || f == 2, "{name} frame {f}: slots 1 and 2 start as copies");
        }
    }
}

/// The issue's command: `hart render --scene dragon --frames 16 --rebuild sync` with the
/// pipeline on and off writes bit-identical PNGs and the same counters (a new topology every
/// frame, so the GTU counters too), and its statistics show the slots rotating.
#[test]
fn render_with_and_without_the_pipeline_writes_the_same_frames() {
    if common::gpu().is_none() {
        return;
    }
    let d = common::scratch("pipeline_render");
    let mut stats = Vec::new();
    for p in ["on", "off"] {
        let (out, json) = (d.join(p), d.join(format!("{p}.json")));
        let r = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
            .args(["render", "--scene", "dragon", "--frames", "16", "--rebuild", "sync", "--backend", "gpu"])
            .args(["--width", "80", "--height", "50", "--pipeline", p, "--out", out.to_str().unwrap()])
            .args(["--stats", json.to_str().unwrap()])
            .env("HART_CHECK_SLOTS", "1")
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        stats.push(v);
    }
    for (f, (on, off)) in
        stats[0]["frames"].as_array().unwrap().iter().zip(stats[1]["frames"].as_array().unwrap()).enumerate()
    {
        let name = format!("frame_{f:04}.png");
        let (a, b) =
            (std::fs::read(d.join("on").join(&name)).unwrap(), std::fs::read(d.join("off").join(&name)).unwrap());
        assert!(a == b, "{name} differs");
        for k in ["rays", "trv_steps_per_ray", "ist_steps_per_ray", "bvh_nodes", "skipped", "waves"] {
            let strip = |v: &serde_json::Value| {
                let mut v = v.clone();
                for w in v.as_array_mut().into_iter().flatten() {
                    w.as_object_mut().unwrap().remove("trace_ms");
                }
                v
            };
            assert_eq!(strip(&on[k]), strip(&off[k]), "frame {f}: {k}");
        }
        for k in ["records", "nodes_refit", "levels"] {
            assert_eq!(on["gtu"][k], off["gtu"][k], "frame {f}: gtu {k}");
        }
        assert_eq!(on["tree_slot"]["slot"], f % 3, "frame {f}");
        assert_eq!(off["tree_slot"]["slot"], 0, "frame {f}");
        assert_eq!(on["tree_slot"]["tree_age_frames"], f.min(2), "frame {f}");
    }
    assert_eq!(stats[0]["frames"].as_array().map(Vec::len), Some(16));
    assert_eq!(stats[0]["config"]["pipeline"], true);
    assert_eq!(stats[1]["config"]["pipeline"], false);
}

/// A slow builder (2–14 ms per topology, unevenly) and a fast render loop race for 200 frames
/// with the pipeline on: new topologies are uploaded at whatever frame they arrive, into the
/// slot whose T&I stage just ended. The host's state machine never refuses a stage, the
/// device's generation check passes on every frame (a slot written while a T&I stage read it
/// would fail it), and every image equals the CPU backend's image of the same frame and topology
/// (which hits what a fresh tree hits: tests/frame_scheduler.rs).
#[test]
fn a_slow_builder_racing_the_pipeline_never_has_a_slot_written_while_read() {
    let Some(ctx) = common::gpu() else { return };
    // Off llvmpipe a GPU may move a hit by an ulp (tests/render.rs): a pixel in a thousand.
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    gpu.set_slot_check(true);
    let scene = spec::load("cloth").unwrap();
    let s = common::render_settings(32, 20, 1);
    let params = BuildParams::default();
    let calls = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let c = calls.clone();
    let builder = Arc::new(move |tris: &[[glam::Vec3; 3]]| {
        let k = c.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        std::thread::sleep(std::time::Duration::from_millis(2 + (k * 7) % 13));
        Ok(build(tris, &params))
    });
    let mut sched =
        Scheduler::with_builder(SchedulerConfig { policy: Rebuild::Async, params, heuristic_ratio: 1.2 }, builder);
    let mut topologies = std::collections::BTreeSet::new();
    let mut differing = Vec::new();
    let n = 200;
    run_loop(&mut gpu, &mut sched, &scene, &s, n, true, &mut |r, src| {
        topologies.insert(r.planned.plan.topology.id);
        let want = CpuBackend.render(&r.planned.input(src, None), &s).unwrap();
        let (px, _) = pixel_differences(&r.image, &want);
        let counters_differ = exact && r.image.totals() != want.totals();
        if counters_differ || px > if exact { 0 } else { s.pixels() / 1000 } {
            differing.push((r.planned.frame, px));
        }
    });
    assert!(differing.is_empty(), "frames whose GPU image differs from the CPU's: {differing:?}");
    assert!(topologies.len() >= 10, "the race needs topologies arriving mid-run: {} arrived", topologies.len());
    // Every frame went through upload, GTU, T&I and release: none was refused or skipped.
    assert_eq!(gpu.slot_transitions(), 4 * n as u64);
}

/// The state machine refuses, without a panic, a fourth frame's upload while three are staged,
/// and a T&I stage before its GTU.
#[test]
fn the_backend_refuses_a_stage_out_of_turn() {
    let Some(ctx) = common::gpu() else { return };
    let mut gpu = GpuBackend::new(ctx).unwrap();
    gpu.set_pipeline(true);
    let scene = spec::load("cloth").unwrap();
    let s = common::render_settings(32, 20, 0);
    let tables = shade_materials(&scene);
    let src = FrameSource { scene: &scene, tables: &tables, width: 32, height: 20, period_s: None };
    let mut sched = scheduler(Rebuild::Refit);
    let tris = scene.triangles_at(0.0);
    let plan = sched.frame(0, &tris, &scene.signature(0.0));
    let input = hart::render::FrameInput::new(&scene, 0.0, &tris, &plan.topology, src.tables, 32, 20);
    let seqs: Vec<u64> = (0..3).map(|_| gpu.upload(&input, &s).unwrap()).collect();
    let e = gpu.upload(&input, &s).expect_err("a fourth frame into frame 0's slot");
    assert!(format!("{e:#}").contains("tree slot 0"), "{e:#}");
    let e = gpu.tni(seqs[1], &input, &s).expect_err("T&I before GTU");
    assert!(format!("{e:#}").contains("Tni stage of frame 1 was refused"), "{e:#}");
    gpu.gtu(seqs[0], &input, &s).unwrap();
    let img = gpu.tni(seqs[0], &input, &s).unwrap();
    assert_eq!(img.slot, Some(0));
}

/// slot_check.wgsl against `slots::check` on matching and mismatching stamps.
#[test]
fn the_slot_check_kernel_equals_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let k = Kernel::new(&ctx, "check_slot", &hart::gpu::shaders::slot_check(), "check_slot", &[]).unwrap();
    let cases = [
        (slots::stamp(5, Stage::Gtu), slots::stamp(5, Stage::Gtu)),
        (slots::stamp(5, Stage::Gtu), slots::stamp(8, Stage::Upload)),
        (slots::stamp(5, Stage::Gtu), slots::stamp(5, Stage::Upload)),
        (slots::stamp(1 << 33, Stage::Gtu), slots::stamp(1, Stage::Gtu)),
    ];
    for (expected, found) in cases {
        let params = buffer_init(&ctx, "p", bytemuck::cast_slice(&expected), wgpu::BufferUsages::STORAGE);
        let generation = buffer_init(&ctx, "g", bytemuck::cast_slice(&found), wgpu::BufferUsages::STORAGE);
        let result = storage_buffer(&ctx, "r", 32);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        k.encode(&ctx, &mut enc, &[(0, &params), (1, &generation), (2, &result)], 1);
        k.encode(&ctx, &mut enc, &[(0, &params), (1, &generation), (2, &result)], 1);
        ctx.queue.submit([enc.finish()]);
        let got: Vec<u32> = hart::gpu::tni::read(&ctx, &result, 32).unwrap();
        let mut want = [0u32; 8];
        slots::check(expected, found, &mut want);
        slots::check(expected, found, &mut want);
        assert_eq!(got, want, "expected {expected:?}, found {found:?}");
    }
}
