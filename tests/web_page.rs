//! The browser build against the golden model. `tools/web_test.sh` renders frames of built-in
//! scenes in headless Chromium (SwiftShader's WebGPU adapter) through the page's own
//! `hartPage.frame`, and hands what the page read back from its storage buffers to this test
//! (`HART_WEB_RESULTS`), which renders the same frames on the golden model here.
//!
//! The rule is the GPU-against-twin rule of `tests/render.rs` for an adapter that is not
//! llvmpipe: SwiftShader compiles Tint's output with its own code generator, which may fuse a
//! multiply-add and so move a hit by an ulp, changing a secondary ray and its pixel. So at most
//! one pixel in a thousand may differ, and where none does, every wave's rays and counters are
//! equal. `emulate`'s counters (per-ray steps and the caches') must be equal in every case: the
//! kernel's rounds and cache replay are integer work on the golden unit's decisions.

use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
use hart::gpu::tni::KernelKind;
use hart::render::cpu::CpuBackend;
use hart::render::{Backend, FrameInput, RenderSettings, WaveReport};
use serde_json::Value;

/// The share of pixels that may differ (see the module's comment).
const PIXELS_PER_MILLE: usize = 1;

/// The golden frame of one request, as the page made it: a fresh scheduler (the page starts one
/// for each scene), counters on, the accumulation waits only when asked for.
fn golden(scene: &hart::scene::Scene, req: &Value) -> (RenderSettings, hart::render::FrameImage) {
    let u = |k: &str, d: u64| req[k].as_u64().unwrap_or(d) as u32;
    let kernel = match req["kernel"].as_str().unwrap_or("fast") {
        "emulate" => KernelKind::Emulate,
        _ => KernelKind::Fast,
    };
    let mut s = RenderSettings {
        kernel,
        counters: true,
        forced: req["forced"].as_bool().unwrap_or(false),
        ..RenderSettings::new(u("width", 320), u("height", 200), u("depth", 1))
    };
    if !req["memory_waits"].as_bool().unwrap_or(false) {
        s.unit.memory_rounds = 0;
    }
    let kt = req["kt_ki"].as_f64().map_or(BuildParams::default().kt, |k| k as f32);
    let policy = match req["rebuild"].as_str().unwrap_or("sync") {
        "refit" => Rebuild::Refit,
        _ => Rebuild::Sync,
    };
    let params = BuildParams { parallel: false, ..BuildParams::ratio(kt) };
    let f = u("frame", 0);
    let time = frame_time(f);
    let tris = scene.triangles_at(time);
    let plan = Scheduler::new(SchedulerConfig { policy, params, heuristic_ratio: 1.2 }).frame(
        f,
        &tris,
        &scene.signature(time),
    );
    let tables = hart::render::shade_materials(scene);
    let input = FrameInput::new(scene, time, &tris, &plan.topology, &tables, s.width, s.height);
    let img = CpuBackend.render(&input, &s).unwrap();
    (s, img)
}

#[test]
#[ignore = "run by tools/web_test.sh, once the page has rendered in a browser"]
fn the_page_renders_what_the_golden_model_renders() {
    let path = std::env::var("HART_WEB_RESULTS").expect("HART_WEB_RESULTS: the page's results (tools/web_test.sh)");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let doc: Value = serde_json::from_str(&text).unwrap();
    println!("web_page: the page ran on {}", doc["adapter"]);
    let results = doc["results"].as_array().expect("results");
    assert!(!results.is_empty(), "the page rendered nothing");
    let mut kernels = std::collections::BTreeSet::new();
    for case in results {
        let (name, req, r) = (case["scene"].as_str().unwrap(), &case["request"], &case["result"]);
        let scene = hart::scene::spec::load(name).unwrap();
        let (s, want) = golden(&scene, req);
        let what = format!("{name} frame {} {:?} {}x{} D={}", r["frame"], s.kernel, s.width, s.height, s.depth);
        kernels.insert(format!("{:?}", s.kernel));
        let waves: Vec<WaveReport> = serde_json::from_value(r["waves"].clone()).unwrap();
        let rgba: Vec<u8> = serde_json::from_value(r["rgba"].clone()).unwrap();
        assert_eq!(rgba.len(), s.pixels() * 4, "{what}: image size");
        let page: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        let golden = want.srgb8();
        let differ = page.chunks_exact(3).zip(golden.chunks_exact(3)).filter(|(a, b)| a != b).count();
        assert!(differ * 1000 <= PIXELS_PER_MILLE * s.pixels(), "{what}: {differ} pixels differ");
        assert_eq!(waves.len(), want.waves.len(), "{what}: waves");
        let key = |w: &WaveReport| (w.kind, w.bounce, w.rays, w.stats, w.caches);
        if differ == 0 || s.kernel == KernelKind::Emulate {
            for (a, b) in waves.iter().zip(&want.waves) {
                assert_eq!(key(a), key(b), "{what}: {:?} wave of bounce {}", b.kind, b.bounce);
            }
            let skips: hart::golden::shade::Skips = serde_json::from_value(r["skips"].clone()).unwrap();
            assert_eq!(skips, want.skips, "{what}: skipped rays");
        }
        if s.kernel == KernelKind::Emulate {
            assert!(want.caches().is_some_and(|c| c.trv_l1.accesses() > 0), "{what}: no cache counters");
        }
        println!(
            "web_page: {what}: {} rays in {} waves, counters{} equal, {differ} of {} pixels differ",
            want.rays(),
            waves.len(),
            if s.kernel == KernelKind::Emulate { " and caches" } else { "" },
            s.pixels()
        );
    }
    assert_eq!(kernels.len(), 2, "the page ran both kernels: {kernels:?}");
}
