//! The command-line contract (DESIGN §9) as a user calls it.

mod common;

use serde_json::Value;
use std::process::Command;

fn hart(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hart")).args(args).output().expect("run hart");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = hart(args);
    assert_eq!(code, 0, "hart {args:?} failed: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("hart {args:?}: not JSON ({e}): {out}"))
}

#[test]
fn scenes_json_lists_the_built_in_scenes() {
    let v = json(&["scenes", "--json"]);
    let rows = v["scenes"].as_array().unwrap();
    // The paper's four at its sizes, then the default render's drape.
    let want =
        [("cloth", 92_000.0), ("fairy", 174_000.0), ("dragon", 252_000.0), ("lion", 1_600_000.0), ("drape", 92_000.0)];
    assert_eq!(rows.len(), want.len());
    for (r, (name, tris)) in rows.iter().zip(want) {
        assert_eq!(r["name"], name);
        let n = r["triangles"].as_f64().unwrap();
        assert!((n / tris - 1.0).abs() <= 0.05, "{name}: {n}");
        for k in ["vertices", "key_frames", "duration_s"] {
            assert!(r[k].as_f64().unwrap() > 0.0, "{name}: {k}");
        }
    }
    let one = json(&["scenes", "--json", "--file", "scenes/cloth.toml"]);
    assert_eq!(one["scenes"][0]["hash"], rows[0]["hash"]);
    let ply = json(&["scenes", "--json", "--file", "tests/data/ply/cloth_funnel_*.ply"]);
    assert_eq!(
        (ply["scenes"][0]["triangles"].as_u64(), ply["scenes"][0]["key_frames"].as_u64()),
        (Some(18_484), Some(2))
    );
}

#[test]
fn bad_arguments_exit_with_code_2_and_a_message() {
    let (code, _, err) = hart(&["scenes", "--file", "nope"]);
    assert_eq!(code, 2);
    assert!(err.contains("nope") && err.contains("cloth"), "{err}");
    let (code, _, err) = hart(&["tables", "--table", "5"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no table 5: choose 1, 2, 3, 4, 6, 7, 8 or 9"), "{err}");
    let (code, _, err) = hart(&["tables", "--width", "0", "--scene", "cloth"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn table_8_trees_shrink_with_prim_aabbs() {
    let v = json(&["tables", "--table", "8", "--scene", "cloth", "--json"]);
    assert_eq!(v["table"], 8);
    let rows = v["rows"].as_array().unwrap();
    let (base, ours) = (&rows[0], &rows[1]);
    assert_eq!((base["kt_ki"].as_f64(), base["prim_aabb"].as_bool()), (Some(1.0), Some(false)));
    assert_eq!((ours["kt_ki"].as_f64(), ours["prim_aabb"].as_bool()), (Some(5.0), Some(true)));
    let ratio = ours["tree_bytes"].as_f64().unwrap() / base["tree_bytes"].as_f64().unwrap();
    assert!(ratio <= 0.7, "5:1 tree is {ratio:.2}x the 1:1 tree");
    assert!(ours["nodes"].as_f64().unwrap() < 0.35 * base["nodes"].as_f64().unwrap());
}

/// The deterministic parts of the Table 1 must-show (build times are for benchmarks).
#[test]
fn table_1_reproduces_the_papers_trend_on_cloth() {
    let v = json(&["tables", "--table", "1", "--scene", "cloth", "--json", "--builds", "1"]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let f = |r: &Value, k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
    let (base, five) = (&rows[0], &rows[2]);
    assert_eq!(f(five, "kt_ki"), 5.0);
    for k in ["scene", "kt_ki", "prim_aabb", "avg_tris_per_leaf", "build_ms", "trv_steps_per_ray", "ist_steps_per_ray"]
    {
        assert!(!five[k].is_null(), "{k}");
    }
    assert!(f(five, "avg_tris_per_leaf") >= 3.0 * f(base, "avg_tris_per_leaf"));
    assert!(f(five, "ist_steps_per_ray") <= 0.85 * f(base, "ist_steps_per_ray"));
    assert!(f(five, "trv_steps_per_ray") <= 1.15 * f(base, "trv_steps_per_ray"));
}

#[test]
fn bench_trace_json_has_every_kernel_and_ray_type() {
    if std::env::var("CI").is_err() && hart::gpu::GpuContext::new().is_err() {
        eprintln!("skipping: no GPU adapter");
        return;
    }
    let v = json(&["bench", "--trace", "--scene", "cloth", "--json", "--width", "64", "--height", "40"]);
    assert!(v["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    let rows = v["rows"].as_array().unwrap();
    for ray_type in ["primary", "shadow", "reflection"] {
        for kernel in ["plain", "fast", "emulate", "golden", "golden-emulate"] {
            let r = rows
                .iter()
                .find(|r| r["ray_type"] == ray_type && r["kernel"] == kernel)
                .unwrap_or_else(|| panic!("no {ray_type}/{kernel} row"));
            assert_eq!(r["scene"], "cloth");
            assert!(r["mrays_per_s"].as_f64().unwrap() > 0.0);
        }
    }
    let (code, _, err) = hart(&["bench", "--frames", "1"]);
    assert_eq!(code, 2, "{err}");
}

/// `hart bench --scene cloth --json` lists every configuration with its
/// frame time and error fields (and writes bench.csv and bench.png); with `--ist watertight` no
/// configuration disagrees with the oracle away from an edge on primary rays. Moved 1e5 from the
/// origin, where Wald's test does disagree, so the second half can fail.
#[test]
fn bench_sweep_lists_every_configuration_with_time_and_error() {
    if std::env::var("CI").is_err() && hart::gpu::GpuContext::new().is_err() {
        eprintln!("skipping: no GPU adapter");
        return;
    }
    let d = common::scratch("bench_sweep");
    let dir = d.to_str().unwrap();
    let small = ["--width", "96", "--height", "60", "--frames", "2", "--out", dir];
    let v = json(&[&["bench", "--scene", "cloth", "--json"], &small[..]].concat());
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 14, "HART's configuration and one per varied setting, both ISTs");
    for r in rows {
        for f in ["frame_ms", "trace_ms", "gtu_ms", "shade_ms", "hw_frame_ms"] {
            assert!(r[f].as_f64().is_some_and(|x| x > 0.0), "{f}: {r}");
        }
        for f in ["id_mismatch", "id_mismatch_off_edge", "hit_miss", "differing_pixels"] {
            assert!(r[f].as_u64().is_some(), "{f}: {r}");
        }
        for f in ["t_rel_err_max", "rmse"] {
            assert!(r[f].as_f64().is_some_and(|x| x >= 0.0), "{f}: {r}");
        }
        assert!(r["psnr"].is_null() || r["psnr"].as_f64().is_some(), "{r}");
        for k in ["kt_ki", "prim_aabb", "stack", "rebuild", "ist", "offset"] {
            assert!(!r["config"][k].is_null(), "config.{k}: {r}");
        }
    }
    // bench.csv holds the same rows: a header, then per configuration its label and figures.
    let mut csv = csv::Reader::from_path(d.join("bench.csv")).unwrap();
    let header = csv.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("bench.csv: no {name}"));
    let lines: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(lines.len(), rows.len(), "a line per configuration");
    for (line, r) in lines.iter().zip(rows) {
        assert_eq!(line[col("label")], r["label"].as_str().unwrap()[..]);
        assert_eq!(line[col("ist")], r["config"]["ist"].as_str().unwrap()[..]);
        assert_eq!(line[col("hit_miss")].parse::<u64>().ok(), r["hit_miss"].as_u64());
        assert_eq!(line[col("frame_ms")].parse::<f64>().ok(), r["frame_ms"].as_f64());
    }
    let png = std::fs::read(d.join("bench.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let far = ["--far", "1e5"];
    let wt = json(&[&["bench", "--scene", "cloth", "--json", "--ist", "watertight"], &small[..], &far[..]].concat());
    let rows = wt["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 13);
    for r in rows {
        assert_eq!(r["config"]["ist"], "watertight");
        assert_eq!(r["id_mismatch_off_edge"], 0, "{r}");
        assert_eq!(r["hit_miss"], 0, "{r}");
    }
    let wald = json(&[&["bench", "--scene", "cloth", "--json", "--ist", "wald"], &small[..], &far[..]].concat());
    let misses: u64 = wald["rows"].as_array().unwrap().iter().map(|r| r["hit_miss"].as_u64().unwrap()).sum();
    assert!(misses > 0, "Wald's test far from the origin: the comparison above can fail");
}

fn decode(p: &std::path::Path) -> image::RgbImage {
    image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).to_rgb8()
}

/// The README's must-show: 2 PNGs and a JSON with the DESIGN §9 fields, frame by frame; the same
/// command on the CPU and on the GPU gives the same pixels (except counted ulp cases, ≤ 0.1%).
#[test]
fn render_writes_frames_and_stats_on_both_backends() {
    let d = common::scratch("render_both");
    let mut images = Vec::new();
    for backend in ["cpu", "gpu"] {
        let (out, stats) = (d.join(backend), d.join(format!("{backend}.json")));
        let (code, stdout, err) = hart(&[
            "render",
            "--frames",
            "2",
            "--width",
            "160",
            "--height",
            "100",
            "--backend",
            backend,
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        if backend == "gpu" && code != 0 && std::env::var("CI").map_or(true, |v| v != "true") {
            eprintln!("skipping the GPU half: {err}");
            continue;
        }
        assert_eq!(code, 0, "{backend}: {err}");
        assert!(stdout.contains("mean") && stdout.contains("Skipped"), "{stdout}");
        let mut names: Vec<String> =
            std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        names.sort();
        assert_eq!(names, ["frame_0000.png", "frame_0001.png"], "{backend}: only the frames, no temporary files");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(v["config"]["width"], 160);
        let frames = v["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 2);
        for (i, f) in frames.iter().enumerate() {
            assert_eq!(f["frame"], i);
            for k in ["rays", "trv_steps_per_ray", "ist_steps_per_ray", "bvh_age_frames"] {
                assert!(f[k].as_f64().is_some_and(|x| x >= 0.0), "{backend} frame {i}: {k} = {}", f[k]);
            }
            for k in ["rebuild_ms", "gtu_ms", "trace_ms", "shade_ms", "frame_ms"] {
                assert!(f[k].as_f64().is_some_and(|x| x >= 0.0), "{backend} frame {i}: {k}");
            }
            // Cache rates come with the emulate kernel only.
            for k in ["l1_hit_rate", "l2_hit_rate", "ist_hit_rate"] {
                assert!(f[k].is_null(), "{k}");
            }
            assert!(f["trv_steps_per_ray"].as_f64().unwrap() > 1.0);
        }
        assert!(v["summary"]["fps"].as_f64().unwrap() > 0.0);
        images.push([0, 1].map(|i| decode(&out.join(format!("frame_000{i}.png")))));
    }
    if let [cpu, gpu] = &images[..] {
        for (a, b) in cpu.iter().zip(gpu) {
            let n = a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).count();
            assert!(n * 1000 <= (a.width() * a.height()) as usize, "{n} pixels differ");
        }
    }
}

#[test]
fn render_with_emulate_reports_cache_rates() {
    let d = common::scratch("render_emulate");
    let stats = d.join("s.json");
    let (code, _, err) = hart(&[
        "render",
        "--frames",
        "1",
        "--width",
        "64",
        "--height",
        "40",
        "--kernel",
        "emulate",
        "--backend",
        "gpu",
        "--out",
        d.join("o").to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--cross-check",
    ]);
    if code != 0 && std::env::var("CI").map_or(true, |v| v != "true") {
        eprintln!("skipping: {err}");
        return;
    }
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let f = &v["frames"][0];
    for k in ["l1_hit_rate", "l2_hit_rate", "ist_hit_rate"] {
        let r = f[k].as_f64().unwrap_or(-1.0);
        assert!((0.0..=1.0).contains(&r), "{k} = {r}");
    }
    assert_eq!(f["cross_check_pixels_differing"].as_u64().map(|n| n <= 2), Some(true), "{f}");
}

/// `--backend auto` names the backend it chose and why: on a software adapter the start-up
/// probe's figures, on a hardware one the adapter.
#[test]
fn render_auto_names_its_backend_and_why() {
    let d = common::scratch("render_auto");
    let (code, _, err) =
        hart(&["render", "--frames", "1", "--width", "32", "--height", "20", "--out", d.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let line =
        err.lines().find(|l| l.starts_with("hart: backend ")).unwrap_or_else(|| panic!("no backend line: {err}"));
    match hart::gpu::GpuContext::new() {
        Ok(ctx) if ctx.summary.is_software() => {
            assert!(line.contains("start-up probe") && line.contains("Mrays/s"), "{line}")
        }
        Ok(ctx) => assert!(line.contains(&ctx.summary.name), "{line}"),
        Err(_) => assert!(err.contains("no GPU adapter"), "{err}"),
    }
}

#[test]
fn render_rejects_bad_requests_with_code_2() {
    let d = common::scratch("render_bad");
    let file = d.join("a_file");
    std::fs::write(&file, b"x").unwrap();
    let out = d.join("o");
    let o = out.to_str().unwrap();
    let blocked = file.join("sub");
    for (args, needle) in [
        (vec!["--scene", "no_such_scene"], "no_such_scene"),
        (vec!["--width", "0"], "resolution"),
        (vec!["--height", "100000"], "resolution"),
        (vec!["--depth", "9"], "depth"),
        (vec!["--kt-ki", "zero"], "kt-ki"),
        (vec!["--frames", "0"], "frames"),
        (vec!["--rebuild", "heuristic", "--rebuild-ratio", "0.5"], "rebuild-ratio"),
        (vec!["--out", blocked.to_str().unwrap()], "output folder"),
        (vec!["--tile-rays", "0"], "tile-rays"),
    ] {
        let mut all = vec!["render", "--backend", "cpu"];
        for (k, v) in [("--frames", "1"), ("--width", "32"), ("--height", "20"), ("--out", o)] {
            if !args.contains(&k) {
                all.extend([k, v]);
            }
        }
        all.extend(&args);
        let (code, _, err) = hart(&all);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!blocked.exists());
    let left: Vec<_> = std::fs::read_dir(&out).map(|r| r.collect()).unwrap_or_default();
    assert!(left.is_empty(), "no files from rejected runs: {left:?}");
}

/// A tile larger than the adapter's bindings hold (`--tile-rays` over its `max_tile_rays`, on a
/// frame that large) is refused with code 2 before anything is rendered.
#[test]
fn render_refuses_tiles_the_adapter_cannot_hold() {
    let Some(ctx) = common::gpu() else { return };
    let max = hart::gpu::wavefront::GpuBackend::new(ctx).unwrap().max_tile_rays();
    let side = ((max + 1) as f64).sqrt().ceil() as u64;
    let d = common::scratch("render_tiles");
    let o = d.join("o");
    let (side, tile) = (side.to_string(), (side * side).to_string());
    let args = ["--width", &side, "--height", &side, "--tile-rays", &tile, "--backend", "gpu"];
    let mut all = vec!["render", "--frames", "1", "--out", o.to_str().unwrap()];
    all.extend(args);
    let (code, _, err) = hart(&all);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--tile-rays") && err.contains(&max.to_string()), "{err}");
    let left: Vec<_> = std::fs::read_dir(&o).map(|r| r.collect()).unwrap_or_default();
    assert!(left.is_empty(), "no files from a refused run: {left:?}");
}

/// `bench --trace` traces each ray type as one wave: a size whose rays the adapter's bindings
/// cannot hold is refused with code 2 (where the largest size it takes still fits, nothing to
/// refuse).
#[test]
fn bench_trace_refuses_a_wave_the_adapter_cannot_hold() {
    let Some(ctx) = common::gpu() else { return };
    let max = hart::gpu::tni::max_wave_rays(&ctx);
    let side = ((max + 1) as f64).sqrt().ceil() as u64;
    if side > 8192 {
        return;
    }
    let side = side.to_string();
    let (code, _, err) =
        hart(&["bench", "--trace", "--scene", "cloth", "--kernels", "fast", "--width", &side, "--height", &side]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&format!("exceed the {max}")), "{err}");
}

/// The loaders' must-show: a skinned glTF and a PLY key-frame pair render, framed and lit.
#[test]
fn render_gltf_and_ply_sequences() {
    let d = common::scratch("render_assets");
    for (scene, out) in [("tests/data/gltf/Fox.glb", "f"), ("tests/data/ply/cloth_funnel_*.ply", "r")] {
        let o = d.join(out);
        let (code, _, err) = hart(&[
            "render",
            "--scene",
            scene,
            "--frames",
            "3",
            "--width",
            "320",
            "--height",
            "200",
            "--backend",
            "cpu",
            "--out",
            o.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{scene}: {err}");
        for f in 0..3 {
            let img = decode(&o.join(format!("frame_000{f}.png")));
            // Sky pixels repeat the left edge's colour of their row; the mesh is the rest.
            let mut mesh = std::collections::HashSet::new();
            let mut n = 0;
            for (x, y, p) in img.enumerate_pixels() {
                if x > 0 && p != img.get_pixel(0, y) {
                    n += 1;
                    mesh.insert(p.0);
                }
            }
            assert!(n > 320 * 200 / 100, "{scene} frame {f}: the mesh covers {n} pixels");
            assert!(mesh.len() >= 10, "{scene} frame {f}: {} colours on the mesh: not lit", mesh.len());
        }
    }
}

/// The hardware estimates' must-show, at test sizes: an estimated FPS for every scene and depth
/// beside the paper's (Table 4), and a higher L1 hit rate with cache-data reuse (Table 7).
#[test]
fn tables_4_and_7_estimate_the_hardware() {
    let v = json(&["tables", "--table", "4", "--width", "96", "--height", "60", "--json"]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for r in rows {
        let fps = r["est_fps"].as_f64().unwrap();
        assert!(fps.is_finite() && fps > 0.0, "{r}");
        assert!(r["paper_est_fps"].as_f64().unwrap() > 0.0);
        for k in ["l1_hit_rate", "l2_hit_rate", "ist_hit_rate", "bv_refit_hit_rate"] {
            assert!((0.0..=1.0).contains(&r[k].as_f64().unwrap()), "{k}: {r}");
        }
        // Timed cycle by cycle (the default), wave after wave: the ray types' cycles add up to
        // the frame's, one entry for each of `by_ray`'s types.
        assert_eq!(r["timing"], "cycle");
        let types = r["cycle"]["by_ray"].as_array().unwrap();
        assert_eq!(types.len(), r["by_ray"].as_array().unwrap().len());
        let cycles: u64 = types.iter().map(|t| t["cycles"].as_u64().unwrap()).sum();
        assert_eq!(Some(cycles), r["cycle"]["tni_cycles"].as_u64(), "{}", r["scene"]);
    }
    let v = json(&[
        "tables", "--table", "7", "--scene", "fairy", "--width", "96", "--height", "72", "--spp", "2", "--json",
    ]);
    let rows = v["rows"].as_array().unwrap();
    let l1 = |reuse: bool| rows.iter().find(|r| r["reuse"] == reuse).unwrap()["l1_hit_rate"].as_f64().unwrap();
    assert!(l1(true) > l1(false), "reuse {} against {}", l1(true), l1(false));
    let (code, _, err) = hart(&["tables", "--table", "4", "--hw", "no_such_hw.toml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no_such_hw.toml"), "{err}");
}

/// Tables 6 and 7 time each wave cycle by cycle by default: the simulated units trace the
/// golden unit's steps, their cycles are at least the TRV issue bound (steps over pipelines),
/// busy and idle cycles add up to all, and the rays per second follow from the cycles; with
/// `--timing bounds` the same counters, the timing model's rates and no simulation.
#[test]
fn tables_6_and_7_simulate_their_waves_cycle_by_cycle() {
    let size = ["--scene", "fairy", "--width", "48", "--height", "30", "--spp", "1", "--json"];
    for table in ["6", "7"] {
        let args = |more: &[&'static str]| [&["tables", "--table", table][..], &size, more].concat();
        let cyc = json(&args(&[]));
        let bounds = json(&args(&["--timing", "bounds"]));
        let (rows, brows) = (cyc["rows"].as_array().unwrap(), bounds["rows"].as_array().unwrap());
        assert_eq!(rows.len(), brows.len());
        for (r, b) in rows.iter().zip(brows) {
            let what = format!("table {table} {} reuse {}", r["ray_type"], r["reuse"]);
            assert_eq!(r["timing"], "cycle", "{what}");
            assert_eq!(b["timing"], "bounds", "{what}");
            assert!(b["cycle"].is_null() && b["bounds"].is_null(), "{what}");
            for k in ["rays", "trv_steps_per_ray", "ist_steps_per_ray", "l1_hit_rate", "l2_hit_rate", "ist_hit_rate"] {
                assert_eq!(r[k], b[k], "{what}: {k}");
            }
            assert_eq!(r["bounds"]["trv_utilisation"], b["trv_utilisation"], "{what}");
            let c = &r["cycle"]["report"];
            let u = |k: &str| c[k].as_u64().unwrap();
            let rays = r["rays"].as_u64().unwrap();
            assert_eq!(u("rays"), rays, "{what}");
            let steps = r["trv_steps_per_ray"].as_f64().unwrap() * rays as f64;
            assert!((u("trv_steps") as f64 - steps).abs() < 1e-6 * steps, "{what}: {} steps, {steps}", u("trv_steps"));
            assert_eq!(u("trv_busy"), u("trv_steps"), "{what}: a busy cycle is a step");
            assert!(u("cycles") * u("trv_pipes") >= u("trv_steps"), "{what}: under the issue bound");
            let idle: u64 = c["trv_stalls"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
            assert_eq!(u("trv_busy") + idle, u("cycles") * u("trv_pipes"), "{what}: cycles by cause");
            let util = r["trv_utilisation"].as_f64().unwrap();
            assert!(
                util > 0.0
                    && util <= 1.0
                    && (util - u("trv_busy") as f64 / (u("cycles") * u("trv_pipes")) as f64).abs() < 1e-12
            );
            let mrays = rays as f64 * 500.0 / u("cycles") as f64;
            assert!((r["est_mrays_per_s"].as_f64().unwrap() - mrays).abs() < 1e-9 * mrays, "{what}");
        }
    }
}

/// A headless run without XDG_RUNTIME_DIR prints nothing on stderr (Mesa's window-system probe
/// would print two lines).
#[test]
fn a_headless_run_is_quiet() {
    let out = Command::new(env!("CARGO_BIN_EXE_hart")).args(["info"]).env_remove("XDG_RUNTIME_DIR").output().unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr), "", "stderr of `hart info`");
}

/// A render killed with SIGKILL keeps the statistics of the frames it finished, and `--resume`
/// finishes it with the PNGs and statistics (all but the times) of an uninterrupted run. `refit`
/// keeps the first frame's topology, so the resumed run must replay the scheduler to match.
#[test]
fn a_killed_render_resumes_where_it_stopped() {
    let d = common::scratch("render_resume");
    let frames = "60";
    let args = |out: &str, stats: &str| -> Vec<String> {
        ["render", "--frames", frames, "--width", "160", "--height", "100", "--rebuild", "refit", "--backend", "cpu"]
            .iter()
            .map(|s| s.to_string())
            .chain([
                "--out".into(),
                d.join(out).display().to_string(),
                "--stats".into(),
                d.join(stats).display().to_string(),
            ])
            .collect()
    };
    let full = Command::new(env!("CARGO_BIN_EXE_hart")).args(args("full", "full.json")).output().unwrap();
    assert!(full.status.success(), "{}", String::from_utf8_lossy(&full.stderr));

    let mut child = Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(args("part", "part.json"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let recorded = |p: &std::path::Path| -> usize {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .map_or(0, |v| v["frames"].as_array().map_or(0, Vec::len))
    };
    let part = d.join("part.json");
    while recorded(&part) < 3 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let kept = recorded(&part);
    assert!((3..60).contains(&kept), "{kept} frames recorded when killed");

    let mut resume = args("part", "part.json");
    resume.push("--resume".into());
    let r = Command::new(env!("CARGO_BIN_EXE_hart")).args(&resume).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("resuming at frame"), "{err}");

    for f in 0..60 {
        let name = format!("frame_{f:04}.png");
        let (a, b) =
            (std::fs::read(d.join("full").join(&name)).unwrap(), std::fs::read(d.join("part").join(&name)).unwrap());
        assert!(a == b, "{name} differs after --resume");
    }
    // Every field but the times (and the whole run's wall time) equals the uninterrupted run's.
    fn untimed(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !k.ends_with("_ms") && k != "ms" && k != "wall_s");
                m.values_mut().for_each(untimed);
            }
            Value::Array(a) => a.iter_mut().for_each(untimed),
            _ => {}
        }
    }
    let read = |name: &str| -> Value {
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("summary");
        untimed(&mut v);
        v
    };
    assert_eq!(read("part.json"), read("full.json"));

    // Other settings are refused, naming what differs.
    let mut other = resume.clone();
    other[4] = "120".into(); // --width
    let (code, _, err) = hart(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("width was 160, now 120"), "{err}");
}

/// Every subcommand's `--help` ends with examples.
#[test]
fn every_help_ends_with_examples() {
    for cmd in ["info", "scenes", "render", "tables", "bench", "demo"] {
        let (code, out, err) = hart(&[cmd, "--help"]);
        assert_eq!(code, 0, "{cmd}: {err}");
        let tail = out.rsplit("Examples:").next().unwrap();
        assert!(out.contains("Examples:") && tail.lines().filter(|l| l.contains("hart ")).count() >= 2, "{cmd}: {out}");
    }
}

/// Fig. 9 (`--table 9`): per scene and depth the GTU's and the T&I units' cycles, the larger of
/// which is the frame's (the FPS is the clock over it), and the chart as a PNG.
#[test]
fn table_9_splits_the_frame_into_bv_update_and_ray_tracing() {
    let d = common::scratch("fig9");
    let png = d.join("fig9.png");
    let v = json(&[
        "tables",
        "--table",
        "9",
        "--width",
        "96",
        "--height",
        "60",
        "--json",
        "--chart",
        png.to_str().unwrap(),
    ]);
    assert_eq!(v["table"], 9);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8, "four scenes at D = 0 and 2");
    for r in rows {
        let (bv, rt) = (r["bv_update_cycles"].as_f64().unwrap(), r["ray_tracing_cycles"].as_f64().unwrap());
        assert!(bv > 0.0 && rt > 0.0, "{r}");
        assert_eq!(r["bottleneck"], if bv > rt { "gtu" } else { "t&i" }, "{r}");
        let fps = 500e6 / bv.max(rt);
        assert!((r["est_fps"].as_f64().unwrap() / fps - 1.0).abs() < 1e-9, "{r}");
    }
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

/// `--ground` puts the scene on a plane that catches its shadows: two more triangles in the
/// statistics, shadow rays from the ground's hits, and shadowed ground pixels darker than lit
/// ones. Without it the scene is the paper's stand-in, unchanged.
#[test]
fn render_ground_catches_the_shadows() {
    let d = common::scratch("render_ground");
    let run = |ground: bool| {
        let (out, stats) = (d.join(format!("out{ground}")), d.join(format!("s{ground}.json")));
        let mut args = vec!["render", "--scene", "cloth", "--backend", "cpu", "--frames", "1"];
        args.extend([
            "--width",
            "96",
            "--height",
            "60",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        if ground {
            args.push("--ground");
        }
        let (code, _, err) = hart(&args);
        assert_eq!(code, 0, "{err}");
        let v: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (v, decode(&out.join("frame_0000.png")))
    };
    let ((plain, a), (ground, b)) = (run(false), run(true));
    assert_eq!(ground["config"]["ground"], true);
    assert_eq!(plain["config"]["ground"], false);
    let tris = |v: &Value| v["config"]["triangles"].as_u64().unwrap();
    assert_eq!(tris(&ground), tris(&plain) + 2);
    let shadows = |v: &Value| v["frames"][0]["shadow_rays"].as_u64().unwrap();
    assert!(shadows(&ground) > shadows(&plain), "the ground's hits send shadow rays");
    // The ground replaces sky below the scene: the pixels that changed are the ground's, and
    // some of them are in shadow (much darker than the ground's lit pixels).
    let changed: Vec<u32> =
        a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).map(|(_, y)| y.0.iter().map(|&c| c as u32).sum()).collect();
    assert!(changed.len() > 96 * 60 / 10, "{} pixels changed", changed.len());
    let lit = *changed.iter().max().unwrap();
    assert!(changed.iter().any(|&s| s * 2 < lit), "no shadowed ground pixel");
}
