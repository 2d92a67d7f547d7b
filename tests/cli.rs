//! The command-line contract (DESIGN §9) as a user calls it.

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
fn scenes_json_lists_the_four_scenes() {
    let v = json(&["scenes", "--json"]);
    let rows = v["scenes"].as_array().unwrap();
    let want = [("cloth", 92_000.0), ("fairy", 174_000.0), ("dragon", 252_000.0), ("lion", 1_600_000.0)];
    assert_eq!(rows.len(), 4);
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
    let ply = json(&["scenes", "--json", "--file", "../shared/assets/ply/cloth_funnel_*.ply"]);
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
    let (code, _, err) = hart(&["tables", "--table", "3"]);
    assert_eq!(code, 2, "{err}");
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
        for kernel in ["fast", "emulate", "golden"] {
            let r = rows
                .iter()
                .find(|r| r["ray_type"] == ray_type && r["kernel"] == kernel)
                .unwrap_or_else(|| panic!("no {ray_type}/{kernel} row"));
            assert_eq!(r["scene"], "cloth");
            assert!(r["mrays_per_s"].as_f64().unwrap() > 0.0);
        }
    }
    let (code, _, err) = hart(&["bench"]);
    assert_eq!(code, 2, "{err}");
}
