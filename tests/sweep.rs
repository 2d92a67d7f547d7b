//! `hart sweep` on one machine (DESIGN §10): a sweep split into shards merges to exactly what one
//! process gives, a killed shard resumes, the merge names what is missing, failed, duplicated or
//! stray, bad sweep files are refused with the file and the setting, and a render split into
//! frame ranges equals the whole render. The Slurm cluster test is `tools/slurm_test.sh`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn hart_in(dir: Option<&Path>, args: &[&str]) -> (i32, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hart"));
    c.args(args);
    if let Some(d) = dir {
        c.current_dir(d);
    }
    let out = c.output().expect("run hart");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn hart(args: &[&str]) -> (i32, String, String) {
    hart_in(None, args)
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = hart(args);
    assert_eq!(code, 0, "hart {args:?} failed:\n{out}\n{err}");
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A 3-axis hardware sweep of 8 points at a small size.
const SWEEP: &str = r#"
name = "test-grid"
measure = "hardware"
[settings]
scene = "cloth"
width = 64
height = 40
depth = 1
[axes]
"hw.caches.trv_l1.size_bytes" = [4096, 16384]
kt_ki = ["1:1", "5:1"]
stack = [4, 8]
"#;

fn plan(name: &str, text: &str) -> (PathBuf, PathBuf) {
    let root = common::scratch(name);
    let file = root.join("sweep.toml");
    std::fs::write(&file, text).unwrap();
    let dir = root.join("dir");
    ok(&["sweep", "plan", s(&file), "--out", s(&dir)]);
    (file, dir)
}

/// `merged.csv` without the columns of the host and time that ran each point.
fn deterministic_csv(dir: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(dir.join("merged.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let keep: Vec<usize> = (0..head.len()).filter(|&i| head[i] != "host" && head[i] != "seconds").collect();
    let mut rows = vec![keep.iter().map(|&i| head[i].clone()).collect()];
    for rec in r.records() {
        let rec = rec.unwrap();
        rows.push(keep.iter().map(|&i| rec[i].to_string()).collect());
    }
    rows
}

fn ids(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("points.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_sweep_split_into_shards_merges_to_exactly_the_unsplit_run() {
    let (_, whole) = plan("sweep_whole", SWEEP);
    let (_, split) = plan("sweep_split", SWEEP);
    assert_eq!(ids(&whole).len(), 8);
    assert_eq!(ids(&whole), ids(&split), "a point's id is a function of its settings");
    ok(&["sweep", "run", s(&whole), "--jobs", "2"]);
    // Shards in another order, one of them on two threads.
    for (shard, jobs) in [("2/3", "1"), ("0/3", "2"), ("1/3", "1")] {
        ok(&["sweep", "run", s(&split), "--shard", shard, "--jobs", jobs]);
    }
    let out = ok(&["sweep", "merge", s(&whole)]);
    assert!(out.contains("8 of 8 points done, 0 missing, 0 failed"), "{out}");
    ok(&["sweep", "merge", s(&split)]);
    let (a, b) = (deterministic_csv(&whole), deterministic_csv(&split));
    assert_eq!(a.len(), 9, "a header and 8 rows");
    assert_eq!(a, b, "the deterministic columns do not depend on how the sweep was split");
    let head = &a[0];
    for col in
        ["hw.caches.trv_l1.size_bytes", "kt_ki", "stack", "l1_hit_rate", "est_fps", "cache_kib", "area_mm2", "pareto"]
    {
        assert!(head.iter().any(|h| h == col), "merged.csv lacks {col}: {head:?}");
    }
    // The L1 size axis really reached the emulated caches: the rates differ between its values.
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (size, l1) = (col("hw.caches.trv_l1.size_bytes"), col("l1_hit_rate"));
    let rate = |bytes: &str| -> f64 {
        a[1..].iter().filter(|r| r[size] == bytes).map(|r| r[l1].parse::<f64>().unwrap()).sum()
    };
    assert!(rate("16384") > rate("4096"), "a larger TRV L1 hits more often");
    let png = std::fs::read(whole.join("pareto.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // Axes in another order: the same points, the same ids.
    let reordered = SWEEP.replace(
        "\"hw.caches.trv_l1.size_bytes\" = [4096, 16384]\nkt_ki = [\"1:1\", \"5:1\"]",
        "kt_ki = [\"1:1\", \"5:1\"]\n\"hw.caches.trv_l1.size_bytes\" = [4096, 16384]",
    );
    assert_ne!(reordered, SWEEP);
    let (_, other) = plan("sweep_reordered", &reordered);
    let (mut x, mut y) = (ids(&whole), ids(&other));
    x.sort();
    y.sort();
    assert_eq!(x, y);
}

#[test]
fn a_killed_shard_resumes_and_merge_names_the_gap() {
    let (_, dir) = plan("sweep_resume", SWEEP);
    let all = ids(&dir);
    ok(&["sweep", "run", s(&dir), "--shard", "0/2"]);
    let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 1, "an incomplete sweep's merge fails: {out}");
    assert!(out.contains("4 of 8 points done, 4 missing"), "{out}");
    for (i, id) in all.iter().enumerate() {
        let named = out.contains(&format!("{i} ({id})"));
        assert_eq!(named, i % 2 == 1, "point {i} ({id}) named as missing: {named}\n{out}");
    }
    // A point whose job died while writing leaves at most a temporary file, which is ignored.
    std::fs::write(dir.join("results").join(format!("{}.json.tmp", all[1])), b"{\"id\": tru").unwrap();
    let (code, out, err) = hart(&["sweep", "run", s(&dir)]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(err.contains("8 points, 4 done before, 4 to run"), "{err}");
    let out = ok(&["sweep", "merge", s(&dir)]);
    assert!(out.contains("8 of 8 points done"), "{out}");
    // A run of a finished sweep runs nothing.
    let (_, _, err) = hart(&["sweep", "run", s(&dir)]);
    assert!(err.contains("8 done before, 0 to run"), "{err}");
}

#[test]
fn a_failed_point_is_recorded_run_again_and_reported() {
    let text = r#"
name = "fails"
measure = "hardware"
[settings]
width = 32
height = 20
[axes]
scene = ["cloth", "tests/data/no_such_mesh.ply"]
"#;
    let (_, dir) = plan("sweep_failed", text);
    let (code, out, err) = hart(&["sweep", "run", s(&dir)]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(err.contains("point 1") && err.contains("no_such_mesh.ply"), "{err}");
    let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 1);
    assert!(out.contains("1 of 2 points done, 0 missing, 1 failed"), "{out}");
    assert!(out.contains("failed: point 1") && out.contains("no_such_mesh.ply"), "{out}");
    // A failed point is not done: the next run tries it again.
    let (_, _, err) = hart(&["sweep", "run", s(&dir)]);
    assert!(err.contains("1 done before, 1 to run"), "{err}");
}

/// `timing = "cycle"` times a hardware point on the cycle-level simulation: the same frame's
/// counters as with the bounds, its own frame rate and utilisation, the bounds' beside.
#[test]
fn hardware_points_time_their_frame_by_bounds_or_cycles() {
    let text = r#"
name = "timing"
measure = "hardware"
[settings]
scene = "cloth"
width = 48
height = 30
depth = 1
[axes]
timing = ["bounds", "cycle"]
"#;
    let (_, dir) = plan("sweep_timing", text);
    ok(&["sweep", "run", s(&dir)]);
    let rows: Vec<serde_json::Value> = std::fs::read_dir(dir.join("results"))
        .unwrap()
        .map(|e| serde_json::from_str(&std::fs::read_to_string(e.unwrap().path()).unwrap()).unwrap())
        .collect();
    let of =
        |t: &str| rows.iter().find(|r| r["settings"]["timing"] == t).unwrap_or_else(|| panic!("{t}"))["result"].clone();
    let (b, c) = (of("bounds"), of("cycle"));
    assert_eq!((b["timing"].as_str(), c["timing"].as_str()), (Some("bounds"), Some("cycle")));
    for k in ["rays_per_frame", "trv_steps_per_ray", "l1_hit_rate", "traffic_mb_per_frame"] {
        assert_eq!(b[k], c[k], "{k}");
    }
    assert_eq!(c["bounds"]["fps"], b["est_fps"]);
    assert!(b["cycle"].is_null());
    assert_eq!(c["est_fps"], c["cycle"]["fps"]);
    let u = c["trv_utilisation"].as_f64().unwrap();
    assert!(u > 0.0 && u <= 1.0, "{u}");
}

#[test]
fn merge_reports_duplicated_points_and_stray_results() {
    let (_, dir) = plan("sweep_dup", SWEEP);
    ok(&["sweep", "run", s(&dir), "--jobs", "2"]);
    let points = std::fs::read_to_string(dir.join("points.jsonl")).unwrap();
    let first = points.lines().next().unwrap().to_string();
    std::fs::write(dir.join("points.jsonl"), format!("{points}{first}\n")).unwrap();
    std::fs::write(dir.join("results").join("0123456789abcdef.json"), b"{}").unwrap();
    let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 0, "duplicates and strays are reported, not failures: {out}");
    let id = &ids(&dir)[0];
    assert!(out.contains("1 duplicated, 1 stray"), "{out}");
    assert!(out.contains(&format!("duplicated in points.jsonl (merged once): points 0 ({id})")), "{out}");
    assert!(out.contains("0123456789abcdef.json"), "{out}");
    assert_eq!(deterministic_csv(&dir).len(), 9, "the duplicate is merged once");
}

#[test]
fn bad_sweep_files_are_refused_naming_the_file_and_the_setting() {
    let root = common::scratch("sweep_bad");
    let cases: [(&str, &str); 8] = [
        ("[settings]\nscene = \"cloth\"\nstak = 8", "stak"),
        ("[settings]\nscene = \"cloth\"\ntiming = \"fast\"", "fast"),
        ("[settings]\nscene = \"cloth\"\n[axes]\n\"hw.tni.unitz\" = [1, 2]", "hw.tni.unitz"),
        ("[settings]\nscene = \"cloth\"\n[axes]\n\"hw.tni.units\" = [0, 2]", "tni.units"),
        ("[settings]\nscene = \"cloth\"\n[axes]\nstack = 4", "axes.stack"),
        ("[settings]\nscene = \"cloth\"\n[axes]\nstack = [4, 4]", "repeats"),
        ("[settings]\nscene = \"cloth\"\nstack = 40", "stack size 40"),
        ("[settings]\nscene = \"cloth\"\nframes = 3", "frames"),
    ];
    for (i, (body, what)) in cases.iter().enumerate() {
        let file = root.join(format!("bad{i}.toml"));
        std::fs::write(&file, format!("name = \"bad\"\nmeasure = \"hardware\"\n{body}\n")).unwrap();
        let (code, out, err) = hart(&["sweep", "plan", s(&file), "--out", s(&root.join(format!("out{i}")))]);
        assert_eq!(code, 2, "case {i}: {out}{err}");
        assert!(err.contains(s(&file)) && err.contains(what), "case {i}: the message names the file and {what}: {err}");
    }
    let file = root.join("render.toml");
    std::fs::write(&file, "name = \"r\"\nmeasure = \"render\"\n[settings]\nscene = \"cloth\"\n").unwrap();
    let (code, _, err) = hart(&["sweep", "plan", s(&file), "--out", s(&root.join("r"))]);
    assert_eq!(code, 2);
    assert!(err.contains("settings.frames"), "{err}");
    // Planning another sweep into a planned folder would mix results.
    let (_, dir) = plan("sweep_replan", SWEEP);
    let other = root.join("other.toml");
    std::fs::write(&other, SWEEP.replace("[4, 8]", "[2, 8]")).unwrap();
    let (code, _, err) = hart(&["sweep", "plan", s(&other), "--out", s(&dir)]);
    assert_eq!(code, 2);
    assert!(err.contains("another sweep's points"), "{err}");
    let (code, _, err) = hart(&["sweep", "run", s(&root.join("nowhere"))]);
    assert_eq!(code, 2);
    assert!(err.contains("manifest.json") && err.contains("hart sweep plan"), "{err}");
    let (code, _, err) = hart(&["sweep", "run", s(&dir), "--shard", "3/3"]);
    assert_eq!(code, 2, "{err}");
}

/// The deterministic fields of a `--stats` file's frames (no times).
fn frame_counters(p: &Path) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let keys =
                ["frame", "rays", "trv_steps_per_ray", "ist_steps_per_ray", "bvh_age_frames", "rebuilt", "bvh_nodes"];
            serde_json::Value::Object(keys.iter().map(|k| (k.to_string(), f[*k].clone())).collect())
        })
        .collect()
}

#[test]
fn a_render_split_into_frame_ranges_equals_the_whole_render() {
    let text = r#"
name = "frames"
measure = "render"
chunk = 3
[settings]
scene = "cloth"
frames = "0..7"
width = 64
height = 40
rebuild = "sync"
backend = "cpu"
"#;
    let (_, dir) = plan("sweep_render", text);
    assert_eq!(ids(&dir).len(), 3, "0..3, 3..6, 6..7");
    ok(&["sweep", "run", s(&dir), "--jobs", "2"]);
    let out = ok(&["sweep", "merge", s(&dir)]);
    assert!(out.contains("3 of 3 points done"), "{out}");
    let whole = common::scratch("sweep_render_whole");
    let stats = whole.join("stats.json");
    let args = ["render", "--scene", "cloth", "--frames", "7", "--width", "64", "--height", "40"];
    ok(&[&args[..], &["--rebuild", "sync", "--backend", "cpu", "--out", s(&whole), "--stats", s(&stats)]].concat());
    for f in 0..7 {
        let name = format!("frame_{f:04}.png");
        let (a, b) =
            (std::fs::read(whole.join(&name)).unwrap(), std::fs::read(dir.join("frames").join(&name)).unwrap());
        assert!(a == b, "{name}: the split render's picture differs from the whole render's");
    }
    assert_eq!(frame_counters(&stats), frame_counters(&dir.join("stats.json")));

    // By hand: two ranges and merge-stats; a range keeps global frame numbers.
    let hand = common::scratch("sweep_render_hand");
    for r in ["0..4", "4..7"] {
        let st = hand.join(format!("{r}.json"));
        ok(&[
            &args[..3],
            &["--frames", r],
            &args[5..],
            &["--rebuild", "sync", "--backend", "cpu", "--out", s(&hand), "--stats", s(&st)],
        ]
        .concat());
    }
    assert!(hand.join("frame_0006.png").exists() && !hand.join("frame_0007.png").exists());
    let merged = hand.join("merged.json");
    ok(&["sweep", "merge-stats", "--out", s(&merged), s(&hand.join("4..7.json")), s(&hand.join("0..4.json"))]);
    assert_eq!(frame_counters(&stats), frame_counters(&merged));
    let (code, _, err) = hart(&["sweep", "merge-stats", "--out", s(&merged), s(&hand.join("0..4.json")), s(&stats)]);
    assert_eq!(code, 2);
    assert!(err.contains("overlaps") && err.contains("stats.json"), "{err}");
    let (code, _, err) = hart(&["sweep", "merge-stats", "--out", s(&merged), s(&hand.join("4..7.json"))]);
    assert_eq!(code, 0, "a lone range merges to itself: {err}");

    // A range that failed has no PNGs: the merge is incomplete (1), not a usage error (2).
    let last = dir.join("results").join(format!("{}.json", ids(&dir)[2]));
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&last).unwrap()).unwrap();
    r["ok"] = false.into();
    r["error"] = "hart render ended with exit status: 143".into();
    std::fs::write(&last, r.to_string()).unwrap();
    std::fs::remove_file(dir.join("frames/frame_0006.png")).unwrap();
    let (code, out, err) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(out.contains("2 of 3 points done") && out.contains("1 failed"), "{out}{err}");
}

#[test]
fn submit_explains_a_missing_sbatch_and_dry_run_prints_the_array() {
    let (_, dir) = plan("sweep_submit", SWEEP);
    let out = Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["sweep", "submit", s(&dir), "--slurm"])
        .env("PATH", common::scratch("sweep_submit_empty_path"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sbatch is not on PATH"), "{err}");
    // An sbatch that refuses: its message is shown, the exit code is 1.
    let bin = common::scratch("sweep_submit_refusing_sbatch");
    let fake = bin.join("sbatch");
    std::fs::write(&fake, "#!/bin/sh\necho 'sbatch: error: Invalid partition name specified' >&2\nexit 1\n").unwrap();
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["sweep", "submit", s(&dir), "--slurm", "--partition", "nope"])
        .env("PATH", &bin)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refused") && err.contains("Invalid partition name") && err.contains("--partition=nope"),
        "{err}"
    );
    let out = ok(&["sweep", "submit", s(&dir), "--slurm", "--array-size", "3", "--dry-run", "--", "--time=5"]);
    assert!(out.contains("--array=0-2") && out.contains("--time=5") && out.contains("sweep_array.sbatch"), "{out}");
    assert!(dir.join("slurm/sweep_array.sbatch").exists() && dir.join("slurm/sweep_merge.sbatch").exists());
}

/// The README's sweep, as written there: `examples/sweep.toml`, run on two jobs, merged.
#[test]
fn the_readme_sweep_example_runs_as_written() {
    let root = common::scratch("sweep_readme");
    let dir = root.join("sweep");
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/sweep.toml");
    let out = ok(&["sweep", "plan", s(&file), "--out", s(&dir)]);
    assert!(out.contains("planned 12 points"), "{out}");
    ok(&["sweep", "run", s(&dir), "--jobs", "2"]);
    let out = ok(&["sweep", "merge", s(&dir)]);
    assert!(out.contains("12 of 12 points done"), "{out}");
    let rows = deterministic_csv(&dir);
    assert_eq!(rows.len(), 13);
    let readme = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    // The README's abridged rows are these rows' columns.
    let head = &rows[0];
    let cols = [
        "index",
        "scene",
        "hw.caches.trv_l1.size_bytes",
        "kt_ki",
        "l1_hit_rate",
        "trv_steps_per_ray",
        "est_fps",
        "bottleneck",
        "area_mm2",
        "pareto",
    ];
    assert!(readme.contains(&format!("{},host,seconds", cols.join(","))), "the README's header");
    for r in &rows[1..4] {
        let want: Vec<&str> = cols.iter().map(|c| r[head.iter().position(|h| h == c).unwrap()].as_str()).collect();
        assert!(readme.contains(&format!("\n{},", want.join(","))), "the README shows row {:?}", want);
    }
    assert!(dir.join("pareto.png").exists());
}

/// `[variants]`: settings varied one at a time around each combination of the axes. The plan
/// has a base point and one point per variant value; `merge` compares each with its base in
/// `variants.csv`. A timing-only parameter leaves the counters alone; the stack size does not.
#[test]
fn variants_vary_one_setting_at_a_time_around_each_point() {
    let text = r#"
name = "one-at-a-time"
measure = "hardware"
[settings]
width = 64
height = 40
[axes]
scene = ["cloth", "fairy"]
[variants]
"hw.tni.trv_pipeline_cycles" = [10, 30]
stack = [2]
"#;
    let (_, dir) = plan("sweep_variants", text);
    assert_eq!(ids(&dir).len(), 2 * (1 + 3), "per scene: the base point and three variants");
    ok(&["sweep", "run", s(&dir), "--jobs", "2"]);
    let out = ok(&["sweep", "merge", s(&dir)]);
    assert!(out.contains("est_fps against the point without the variant"), "{out}");
    let mut r = csv::Reader::from_path(dir.join("variants.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(head, ["scene", "setting", "value", "est_fps", "base_est_fps", "change_percent"]);
    let rows: Vec<Vec<String>> = r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect();
    assert_eq!(rows.len(), 6);
    for scene in ["cloth", "fairy"] {
        let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == scene).collect();
        assert_eq!(mine.len(), 3);
        assert!(mine.windows(2).all(|w| w[0][4] == w[1][4]), "one base per scene: {mine:?}");
    }
    // The counters: the pipeline depth is timing only, the stack changes the traversal.
    let merged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("merged.json")).unwrap()).unwrap();
    let pts = merged["results"].as_array().unwrap();
    let steps = |f: &dyn Fn(&serde_json::Value) -> bool| {
        pts.iter().find(|p| p["settings"]["scene"] == "cloth" && f(&p["settings"])).unwrap()["result"]
            ["trv_steps_per_ray"]
            .as_f64()
            .unwrap()
    };
    let base = steps(&|s| s.get("stack").is_none() && s.get("hw.tni.trv_pipeline_cycles").is_none());
    assert_eq!(steps(&|s| s.get("hw.tni.trv_pipeline_cycles") == Some(&10.into())), base);
    assert_ne!(steps(&|s| s.get("stack") == Some(&2.into())), base);
}

/// An `accuracy` sweep (time against error, as `hart bench`): the oracle's columns come first,
/// then the timing columns and `pareto` (its front is of frame time, so it is a timing column
/// too), then the host that measured them.
#[test]
fn an_accuracy_sweep_puts_the_timings_after_the_deterministic_columns() {
    let text = r#"
name = "accuracy"
measure = "accuracy"
[settings]
scene = "cloth"
width = 48
height = 30
frames = 2
[axes]
stack = [0, 8]
"#;
    let (_, dir) = plan("sweep_accuracy", text);
    ok(&["sweep", "run", s(&dir)]);
    ok(&["sweep", "merge", s(&dir)]);
    let mut r = csv::Reader::from_path(dir.join("merged.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let at = |c: &str| head.iter().position(|h| h == c).unwrap_or_else(|| panic!("no column {c}: {head:?}"));
    assert!(at("rmse") < at("frame_ms") && at("hit_miss") < at("trace_ms"), "{head:?}");
    assert!(at("frame_ms") < at("pareto") && at("pareto") < at("host"), "{head:?}");
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        // Stack 0 restarts from the root (the restart trail) and finds the same hits.
        assert_eq!(&row[at("hit_miss")], "0", "{row:?}");
        assert!(row[at("frame_ms")].parse::<f64>().unwrap() > 0.0);
    }
}

/// A sweep over the TRV L1's size and ways draws `l1_curves.png`, from rows that carry per ray
/// type the L1 hit rate and the misses' classes, which add up to the misses the rate implies.
#[test]
fn an_l1_size_and_ways_sweep_draws_its_curves() {
    let text = r#"
name = "l1"
measure = "hardware"
[settings]
scene = "cloth"
width = 96
height = 60
depth = 1
[axes]
"hw.caches.trv_l1.size_bytes" = [4096, 16384]
"hw.caches.trv_l1.ways" = [1, 4]
"#;
    let (_, dir) = plan("sweep_l1_curves", text);
    ok(&["sweep", "run", s(&dir), "--jobs", "2"]);
    let out = ok(&["sweep", "merge", s(&dir)]);
    assert!(out.contains("l1_curves.png"), "{out}");
    let png = std::fs::read(dir.join("l1_curves.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let merged: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("merged.json")).unwrap()).unwrap();
    for r in merged["results"].as_array().unwrap() {
        let types = r["result"]["by_ray"].as_array().unwrap();
        assert_eq!(types.len(), 3, "primary, shadow (bounce 0), reflection (bounce 1): {types:?}");
        let primary = &types[0];
        let m = &primary["misses"]["trv_l1"];
        let accesses = primary["rays"].as_f64().unwrap() * primary["l1_accesses_per_ray"].as_f64().unwrap();
        let misses = (1.0 - primary["l1_hit_rate"].as_f64().unwrap()) * accesses;
        let n = |k: &str| m[k].as_f64().unwrap();
        assert!((n("compulsory") + n("capacity") + n("conflict") - misses).abs() < 0.5, "{m}: {misses} misses");
        assert!(n("compulsory") > 0.0, "{m}");
    }
    assert_eq!(merged["results"].as_array().unwrap().len(), 4);
}

/// Every sweep file in `examples/` plans (its settings are checked then), and the ray-order
/// sweep's points carry the three orders.
#[test]
fn every_example_sweep_plans() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut planned = 0;
    for e in std::fs::read_dir(repo.join("examples")).unwrap() {
        let p = e.unwrap().path();
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        if p.extension().is_none_or(|x| x != "toml") || !text.contains("measure =") {
            continue;
        }
        let dir = common::scratch(&format!("example_{}", p.file_stem().unwrap().to_string_lossy()));
        ok(&["sweep", "plan", s(&p), "--out", s(&dir)]);
        planned += 1;
        if p.ends_with("ray_order.toml") {
            let points = std::fs::read_to_string(dir.join("points.jsonl")).unwrap();
            for order in ["scanline", "tiles", "morton"] {
                assert_eq!(points.matches(&format!("\"{order}\"")).count(), 8, "{order} in {points}");
            }
        }
    }
    assert!(planned >= 3, "{planned} example sweeps");
}

/// A planned render sweep of the cloth's frames 0..4 at 64×40 on the CPU, `chunk` frames a point.
fn plan_render(name: &str, chunk: u32) -> PathBuf {
    let text = format!(
        "name = \"{name}\"\nmeasure = \"render\"\nchunk = {chunk}\n[settings]\nscene = \"cloth\"\nframes = \"0..4\"\n\
         width = 64\nheight = 40\nrebuild = \"sync\"\nbackend = \"cpu\"\n"
    );
    plan(name, &text).1
}

/// Waits until frame `f`'s PNG exists and `also` holds, the child still running.
fn wait_for_frame(child: &mut std::process::Child, dir: &Path, f: u32, also: impl Fn() -> bool) {
    let png = dir.join(format!("frames/frame_{f:04}.png"));
    let t0 = std::time::Instant::now();
    while !(png.exists() && also()) {
        assert!(t0.elapsed().as_secs() < 120 && child.try_wait().unwrap().is_none(), "no frame {f}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// `hart sweep run DIR` held by the fault switch `var` = `value` until a signal comes.
fn run_stalled(dir: &Path, var: &str, value: &str) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["sweep", "run", s(dir)])
        .env(var, value)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Sends `sig` (as `-TERM`) to the child alone and returns its exit code and stderr.
fn stop(child: std::process::Child, sig: &str) -> (Option<i32>, String) {
    common::kill(child.id(), sig);
    let o = child.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

/// Waits until `n` result files of `dir` exist, the child still running.
fn wait_for_results(child: &mut std::process::Child, dir: &Path, n: usize) {
    let t0 = std::time::Instant::now();
    loop {
        let k = std::fs::read_dir(dir.join("results"))
            .map_or(0, |d| d.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".json")).count());
        if k >= n {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended before {n} results");
        assert!(t0.elapsed().as_secs() < 120, "no {n} results after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// SIGTERM (as Slurm's `scancel` sends it) and SIGINT while a shard runs its third point
/// (`HART_STALL_AT_POINT` holds it there): the run exits with 143 / 130 at once, keeps the two
/// finished points' results, writes none for the point in flight (the merge names it missing),
/// and a second run completes the sweep to exactly what one uninterrupted process gives.
#[test]
fn an_interrupted_shard_keeps_its_finished_points_and_resumes() {
    let (_, whole) = plan("sweep_signal_whole", SWEEP);
    ok(&["sweep", "run", s(&whole), "--jobs", "2"]);
    ok(&["sweep", "merge", s(&whole)]);
    for (sig, code) in [("-TERM", 143), ("-INT", 130)] {
        let (_, dir) = plan(&format!("sweep_signal{sig}"), SWEEP);
        let mut child = run_stalled(&dir, "HART_STALL_AT_POINT", "2");
        wait_for_results(&mut child, &dir, 2);
        let (status, err) = stop(child, sig);
        assert_eq!(status, Some(code), "{err}");
        assert!(err.contains("2 points of shard 0/1 finished in this run are kept"), "{err}");
        let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
        assert_eq!(code, 1, "{out}");
        assert!(out.contains("2 of 8 points done, 6 missing, 0 failed"), "{out}");
        let (code, out, err) = hart(&["sweep", "run", s(&dir), "--jobs", "2"]);
        assert_eq!(code, 0, "{out}{err}");
        assert!(err.contains("8 points, 2 done before, 6 to run"), "{err}");
        ok(&["sweep", "merge", s(&dir)]);
        assert_eq!(deterministic_csv(&dir), deterministic_csv(&whole));
    }
}

/// A render sweep's shard stopped by SIGTERM sent to `hart sweep run` alone (not to its
/// process group): it passes the signal on to the render process of its point, which keeps the
/// frames it finished with their statistics; no result is written for the point, and the next
/// run resumes the render from there to frames equal to the unsplit render's.
#[test]
fn an_interrupted_render_shard_passes_the_signal_on_and_resumes() {
    let dir = plan_render("sweep_render_signal", 4);
    let mut child = run_stalled(&dir, "HART_STALL_AT_FRAME", "2");
    wait_for_frame(&mut child, &dir, 1, || true);
    std::thread::sleep(std::time::Duration::from_millis(200));
    let (status, err) = stop(child, "-TERM");
    assert_eq!(status, Some(143), "{err}");
    assert!(err.contains("0 points of shard 0/1 finished in this run are kept"), "{err}");
    let log = std::fs::read_to_string(
        std::fs::read_dir(dir.join("results"))
            .unwrap()
            .flatten()
            .find(|e| e.file_name().to_string_lossy().ends_with(".log"))
            .unwrap()
            .path(),
    )
    .unwrap();
    assert!(log.contains("stopped by SIGTERM: frames 0 to 1 are whole"), "{log}");
    let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("0 of 1 points done, 1 missing"), "{out}");
    let (code, out, err) = hart(&["sweep", "run", s(&dir)]);
    assert_eq!(code, 0, "{out}{err}");
    ok(&["sweep", "merge", s(&dir)]);
    let whole = common::scratch("sweep_render_signal_whole");
    ok(&["render", "--scene", "cloth", "--frames", "4", "--width", "64", "--height", "40", "--rebuild", "sync"]
        .into_iter()
        .chain(["--backend", "cpu", "--out", s(&whole), "--stats", s(&whole.join("s.json"))])
        .collect::<Vec<_>>());
    for f in 0..4 {
        let name = format!("frame_{f:04}.png");
        assert!(
            std::fs::read(whole.join(&name)).unwrap() == std::fs::read(dir.join("frames").join(&name)).unwrap(),
            "{name}"
        );
    }
    assert_eq!(frame_counters(&whole.join("s.json")), frame_counters(&dir.join("stats.json")));
}

/// The process ids whose parent is `pid` (from /proc: a render started by a sweep).
fn children_of(pid: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| {
            let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
            // Field 4, after the parenthesised command name.
            let ppid: u32 = stat.rsplit_once(')')?.1.split_whitespace().nth(1)?.parse().ok()?;
            (ppid == pid).then(|| e.file_name().to_str()?.parse().ok()).flatten()
        })
        .collect()
}

/// A render process stopped by a signal the sweep did not get (Slurm's `scancel` signals every
/// process of the job, in no set order): the sweep stops as if the signal were its own (143),
/// and its point is missing, to be resumed, not failed.
#[test]
fn a_render_stopped_by_its_own_signal_stops_the_shard_without_a_failure() {
    let dir = plan_render("sweep_render_child_signal", 2);
    let mut child = run_stalled(&dir, "HART_STALL_AT_FRAME", "1");
    let pid = child.id();
    wait_for_frame(&mut child, &dir, 0, || children_of(pid).len() == 1);
    let render = children_of(pid)[0];
    common::kill(render, "-TERM");
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{err}");
    assert!(err.contains("stopped by SIGTERM") && !err.contains("failed"), "{err}");
    let (code, out, _) = hart(&["sweep", "merge", s(&dir)]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("0 of 2 points done, 2 missing, 0 failed"), "{out}");
    let (code, out, err) = hart(&["sweep", "run", s(&dir)]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(ok(&["sweep", "merge", s(&dir)]).contains("2 of 2 points done"));
}

/// `submit --retry-failed` submits only the tasks of the last submission whose points have no
/// finished result, with the same shard count; with none, nothing.
#[test]
fn retry_failed_submits_only_the_unfinished_tasks() {
    let (_, dir) = plan("sweep_retry", SWEEP);
    let (code, _, err) = hart(&["sweep", "submit", s(&dir), "--slurm", "--retry-failed", "--dry-run"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("jobs.json") && err.contains("submit the sweep first"), "{err}");
    // As `submit --array-size 4` leaves it; tasks 0 and 2 (points 0, 4 and 2, 6) finished.
    std::fs::create_dir_all(dir.join("slurm")).unwrap();
    let jobs = r#"{"array_job": "7", "array_tasks": 4, "merge_job": "8", "array_command": [], "merge_command": []}"#;
    std::fs::write(dir.join("slurm/jobs.json"), jobs).unwrap();
    ok(&["sweep", "run", s(&dir), "--shard", "0/4"]);
    ok(&["sweep", "run", s(&dir), "--shard", "2/4"]);
    let out = ok(&["sweep", "submit", s(&dir), "--slurm", "--retry-failed", "--dry-run"]);
    assert!(out.contains("--array=1,3 ") && out.contains(&format!("{} 4 1", s(&dir.canonicalize().unwrap()))), "{out}");
    ok(&["sweep", "run", s(&dir), "--shard", "1/4"]);
    let out = ok(&["sweep", "submit", s(&dir), "--slurm", "--retry-failed", "--dry-run"]);
    assert!(out.contains("--array=3 "), "{out}");
    ok(&["sweep", "run", s(&dir), "--shard", "3/4"]);
    let out = ok(&["sweep", "submit", s(&dir), "--slurm", "--retry-failed"]);
    assert!(out.contains("nothing to retry"), "{out}");
}
