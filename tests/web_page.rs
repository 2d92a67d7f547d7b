//! The browser build against the golden model. `tools/web_test.sh` renders frames of built-in
//! scenes in headless Chromium (SwiftShader's WebGPU adapter) through the page's own
//! `hartPage.frame`, and hands what the page read back from its storage buffers to this test
//! (`HART_WEB_RESULTS`), which renders the same frames on the golden model here. Some cases
//! drop files onto the page (a glTF, PLY key frames), which load here through the same loaders'
//! file routes; others drop bad files, which the page must refuse with the loader's message.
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
    assert!(results.iter().any(|c| c["files"].is_array()), "no case loaded files dropped onto the page");
    let mut kernels = std::collections::BTreeSet::new();
    for case in results {
        let (req, r) = (&case["request"], &case["result"]);
        // A built-in scene, or files dropped onto the page: here through the loaders' file routes.
        let (name, scene) = match case["files"].as_array() {
            Some(files) => {
                let files: Vec<std::path::PathBuf> = files.iter().map(|f| f.as_str().unwrap().into()).collect();
                let name = files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" + ");
                let scene = match files.as_slice() {
                    [one] if one.extension().is_some_and(|e| e == "glb") => {
                        hart::scene::gltf::load(one.to_str().unwrap(), None).unwrap()
                    }
                    _ => hart::scene::sequence::from_files(&name, &files, hart::scene::sequence::FRAME_RATE).unwrap(),
                };
                assert_eq!(r["triangles"].as_u64(), Some(scene.triangle_count() as u64), "{name}: triangles");
                (name, scene)
            }
            None => {
                let name = case["scene"].as_str().unwrap().to_string();
                let scene = hart::scene::spec::load(&name).unwrap();
                (name, scene)
            }
        };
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
        // The panel's device time, from timestamp queries where the adapter offers them.
        if doc["limits"]["timestamps"].as_bool() == Some(true) {
            let ms = r["device_trace_ms"].as_f64().unwrap_or(0.0);
            assert!(ms > 0.0 && ms <= r["trace_ms"].as_f64().unwrap(), "{what}: {ms} ms on the device");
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
    // Bad files dropped onto the page: refused with the message the loader gives here, naming
    // the file.
    let refused = doc["refused"].as_array().expect("refused");
    assert!(!refused.is_empty(), "no bad file was dropped onto the page");
    for f in refused {
        let (name, text, error) =
            (f["name"].as_str().unwrap(), f["text"].as_str().unwrap(), f["error"].as_str().unwrap());
        let want = hart::scene::spec::load_bytes(vec![(name.to_string(), text.as_bytes().to_vec())])
            .err()
            .unwrap_or_else(|| panic!("{name} loads here"));
        assert_eq!(error, want.to_string(), "{name}: the page's message");
        assert!(error.contains(name), "{name}: the message does not name the file: {error}");
        println!("web_page: dropping {name} refused as here: {error}");
    }
}
