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
    let settings = RenderSettings::new(48, 30, 2);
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

/// `hart render --backend gpu --frames 4` with a fault injected at frame 2 by `var`: it must
/// exit with 1, without a panic, keeping frames 0 and 1's PNGs and statistics; returns stderr.
fn render_with_fault_at_frame_2(var: &str, name: &str) -> Option<String> {
    common::gpu()?;
    let d = common::scratch(name);
    let (out, stats) = (d.join("out"), d.join("s.json"));
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["render", "--backend", "gpu", "--frames", "4", "--width", "48", "--height", "30", "--out"])
        .args([out.to_str().unwrap(), "--stats", stats.to_str().unwrap()])
        .env(var, "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr).to_string();
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let mut pngs: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    pngs.sort();
    assert_eq!(pngs, ["frame_0000.png", "frame_0001.png"]);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(v["frames"].as_array().map(Vec::len), Some(2));
    Some(err)
}

/// A device lost at frame 2 (`HART_LOSE_DEVICE_AT_FRAME`): the message names the frame, the
/// stage and the loss.
#[test]
fn a_render_whose_device_is_lost_keeps_its_finished_frames() {
    let Some(err) = render_with_fault_at_frame_2("HART_LOSE_DEVICE_AT_FRAME", "device_lost") else { return };
    assert!(
        err.contains("frame 2: the frame's GTU, tracing and shading on gpu") && err.contains("device was lost"),
        "{err}"
    );
}

/// Frame 2's GTU stage asks for a buffer larger than the adapter allows
/// (`HART_FAIL_ALLOCATION_AT_FRAME`): the error is caught in the stage's error scope, not by
/// wgpu's panicking default handler, and the message names the frame, the stage and the buffer.
#[test]
fn a_render_whose_allocation_fails_keeps_its_finished_frames() {
    let Some(err) = render_with_fault_at_frame_2("HART_FAIL_ALLOCATION_AT_FRAME", "allocation_fails") else { return };
    assert!(err.contains("frame 2: ") && err.contains("the GTU stage"), "{err}");
    assert!(err.to_lowercase().contains("buffer size"), "the allocation is named: {err}");
}
