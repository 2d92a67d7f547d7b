//! A device that is lost in the middle of a run (`Device::destroy`): the next frame is an
//! error that says so, not a panic, and `hart render` stops with the frames it finished.

mod common;

use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
use hart::gpu::wavefront::GpuBackend;
use hart::render::{shade_materials, Backend, FrameInput, RenderSettings};

#[test]
fn a_lost_device_is_an_error() {
    let Some(ctx) = common::gpu() else { return };
    let device = ctx.device.clone();
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let s = hart::scene::spec::load("cloth").unwrap();
    let tables = shade_materials(&s);
    let settings = RenderSettings {
        width: 48,
        height: 30,
        depth: 2,
        tni: Default::default(),
        kernel: hart::gpu::tni::KernelKind::Fast,
        unit: Default::default(),
        forced: false,
        counters: false,
        offset: Default::default(),
    };
    let mut sched =
        Scheduler::new(SchedulerConfig { policy: Rebuild::Sync, params: BuildParams::default(), heuristic_ratio: 1.2 });
    let mut frame = |gpu: &mut GpuBackend, f: u32| {
        let time = frame_time(f);
        let tris = s.triangles_at(time);
        let plan = sched.frame(f, &tris, &s.signature(time));
        let input = FrameInput::new(&s, time, &tris, &plan.topology, &tables, 48, 30);
        gpu.render(&input, &settings)
    };
    frame(&mut gpu, 0).expect("the first frame renders");
    device.destroy();
    let e = frame(&mut gpu, 1).expect_err("a frame on a destroyed device is an error");
    assert!(e.to_string().contains("device was lost"), "{e}");
}

/// `hart render --backend gpu` whose device is lost at frame 2 (`HART_LOSE_DEVICE_AT_FRAME`):
/// it exits non-zero with a message naming the frame, the stage and the loss, and keeps the
/// two finished frames' PNGs and statistics.
#[test]
fn a_render_whose_device_is_lost_keeps_its_finished_frames() {
    if common::gpu().is_none() {
        return;
    }
    let d = common::scratch("device_lost");
    let (out, stats) = (d.join("out"), d.join("s.json"));
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["render", "--backend", "gpu", "--frames", "4", "--width", "48", "--height", "30", "--out"])
        .args([out.to_str().unwrap(), "--stats", stats.to_str().unwrap()])
        .env("HART_LOSE_DEVICE_AT_FRAME", "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("frame 2: the frame's GTU, tracing and shading on gpu") && err.contains("device was lost"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let mut pngs: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    pngs.sort();
    assert_eq!(pngs, ["frame_0000.png", "frame_0001.png"]);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["frames"].as_array().map(Vec::len), Some(2));
}

/// `hart render --backend gpu` whose GTU stage asks at frame 2 for a buffer larger than the
/// adapter allows (`HART_FAIL_ALLOCATION_AT_FRAME`): the allocation's error is caught in the
/// stage's error scope, not wgpu's panicking default handler, and the run exits non-zero naming
/// the frame and the stage, with the finished frames' PNGs and statistics kept.
#[test]
fn a_render_whose_allocation_fails_keeps_its_finished_frames() {
    if common::gpu().is_none() {
        return;
    }
    let d = common::scratch("allocation_fails");
    let (out, stats) = (d.join("out"), d.join("s.json"));
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["render", "--backend", "gpu", "--frames", "4", "--width", "48", "--height", "30", "--out"])
        .args([out.to_str().unwrap(), "--stats", stats.to_str().unwrap()])
        .env("HART_FAIL_ALLOCATION_AT_FRAME", "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("frame 2: ") && err.contains("the GTU stage"), "{err}");
    assert!(err.to_lowercase().contains("buffer size"), "the allocation is named: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let mut pngs: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    pngs.sort();
    assert_eq!(pngs, ["frame_0000.png", "frame_0001.png"]);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["frames"].as_array().map(Vec::len), Some(2));
}
