//! `hart render --stats` output against its JSON Schema, `docs/stats.schema.json`: real runs
//! (the CPU backend, and emulate on the GPU so that the cache fields are filled) validate, and
//! documents with a field missing, a field too many, a wrong type or a rate over 1 do not.
//! The validator covers the keywords the schema uses and refuses any other, so the schema cannot
//! say more than is checked.

mod common;

use serde_json::Value;
use std::process::Command;

fn schema() -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/stats.schema.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The errors of `v` against `s`, each with its JSON path.
fn validate(s: &Value, v: &Value, path: &str, errors: &mut Vec<String>) {
    let s = s.as_object().expect("a schema is an object");
    for k in s.keys() {
        let known = [
            "$schema",
            "title",
            "description",
            "type",
            "properties",
            "required",
            "additionalProperties",
            "items",
            "enum",
            "minimum",
            "maximum",
        ];
        assert!(known.contains(&k.as_str()), "{path}: the validator does not know the keyword {k}");
    }
    if let Some(t) = s.get("type") {
        let types: Vec<&str> = match t {
            Value::String(t) => vec![t.as_str()],
            Value::Array(a) => a.iter().map(|t| t.as_str().unwrap()).collect(),
            _ => panic!("{path}: bad type keyword"),
        };
        let is = |t: &str| match t {
            "null" => v.is_null(),
            "boolean" => v.is_boolean(),
            "integer" => v.is_u64() || v.is_i64(),
            "number" => v.is_number(),
            "string" => v.is_string(),
            "array" => v.is_array(),
            "object" => v.is_object(),
            _ => panic!("{path}: unknown type {t}"),
        };
        if !types.iter().any(|t| is(t)) {
            errors.push(format!("{path}: {v} is not of type {types:?}"));
            return;
        }
    }
    if let Some(e) = s.get("enum") {
        if !e.as_array().unwrap().contains(v) {
            errors.push(format!("{path}: {v} is not one of {e}"));
        }
    }
    if let Some(x) = v.as_f64() {
        if s.get("minimum").and_then(Value::as_f64).is_some_and(|m| x < m) {
            errors.push(format!("{path}: {x} is under the minimum {}", s["minimum"]));
        }
        if s.get("maximum").and_then(Value::as_f64).is_some_and(|m| x > m) {
            errors.push(format!("{path}: {x} is over the maximum {}", s["maximum"]));
        }
    }
    if let Value::Object(o) = v {
        let props = s.get("properties").and_then(Value::as_object);
        for r in s.get("required").and_then(Value::as_array).into_iter().flatten() {
            if !o.contains_key(r.as_str().unwrap()) {
                errors.push(format!("{path}: missing {r}"));
            }
        }
        for (k, x) in o {
            match props.and_then(|p| p.get(k)) {
                Some(ps) => validate(ps, x, &format!("{path}.{k}"), errors),
                None if s.get("additionalProperties") == Some(&Value::Bool(false)) => {
                    errors.push(format!("{path}: {k} is not in the schema"))
                }
                None => {}
            }
        }
    }
    if let (Value::Array(a), Some(items)) = (v, s.get("items")) {
        for (i, x) in a.iter().enumerate() {
            validate(items, x, &format!("{path}[{i}]"), errors);
        }
    }
}

fn errors(v: &Value) -> Vec<String> {
    let mut e = Vec::new();
    validate(&schema(), v, "$", &mut e);
    e
}

/// `hart render` at the size; returns the stats file.
fn render(extra: &[&str], dir: &str) -> Value {
    let d = common::scratch(dir);
    let stats = d.join("s.json");
    let out = Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["render", "--frames", "2", "--width", "160", "--height", "100", "--out"])
        .arg(d.join("out"))
        .arg("--stats")
        .arg(&stats)
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "hart render {extra:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(stats).unwrap()).unwrap()
}

#[test]
fn render_stats_validate_against_the_schema() {
    let cpu = render(&["--backend", "cpu"], "stats_schema_cpu");
    assert_eq!(errors(&cpu), Vec::<String>::new());
    assert_eq!(cpu["frames"].as_array().unwrap().len(), 2);
    if common::gpu().is_some() {
        let emu = render(&["--backend", "gpu", "--kernel", "emulate"], "stats_schema_emulate");
        assert_eq!(errors(&emu), Vec::<String>::new());
        assert!(emu["frames"][0]["l1_hit_rate"].is_f64(), "emulate fills the cache fields");
        assert!(emu["frames"][0]["waves"][0]["caches"].is_object());
    }
}

/// `--timing` on the CPU's emulated units: every frame timed, the file still valid; a frame's
/// rate is the clock over the larger of its T&I and GTU cycles, and with `cycle` its T&I cycles
/// are its waves' (one after another) and its TRV cycles add up by cause.
#[test]
fn timed_frames_validate_and_add_up() {
    for timing in ["cycle", "bounds"] {
        let v =
            render(&["--backend", "cpu", "--kernel", "emulate", "--timing", timing], &format!("stats_timing_{timing}"));
        assert_eq!(errors(&v), Vec::<String>::new(), "{timing}");
        assert_eq!(v["config"]["timing"], timing);
        for f in v["frames"].as_array().unwrap() {
            let t = &f["timing"];
            assert_eq!(t["timing"], timing);
            let num = |k: &str| t[k].as_f64().unwrap();
            let fps = 500e6 / num("tni_cycles").max(num("gtu_cycles"));
            assert!((num("fps") - fps).abs() < 1e-9 * fps, "{timing}: {t}");
            let bottleneck = if num("gtu_cycles") > num("tni_cycles") { "gtu" } else { "t&i" };
            assert_eq!(t["bottleneck"], bottleneck);
            if timing == "cycle" {
                let waves = t["waves"].as_array().unwrap();
                assert_eq!(waves.len(), f["waves"].as_array().unwrap().len());
                let cycles: u64 = waves.iter().map(|w| w["cycles"].as_u64().unwrap()).sum();
                assert_eq!(cycles as f64, num("tni_cycles"));
                for (w, g) in waves.iter().zip(f["waves"].as_array().unwrap()) {
                    assert_eq!(w["rays"], g["rays"], "a simulated wave is the frame's");
                    assert_eq!(w["trv_steps"], g["stats"]["trv_steps"]);
                }
                let idle: f64 = t["trv_stall_shares"].as_array().unwrap().iter().map(|s| s[1].as_f64().unwrap()).sum();
                assert!((idle + num("trv_utilisation") - 1.0).abs() < 1e-9, "{t}");
            } else {
                assert!(t.get("waves").is_none());
            }
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_hart")).args(["render", "--timing", "cycle"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--kernel emulate"));
}

#[test]
fn the_validator_rejects_what_the_schema_excludes() {
    let good = render(&["--backend", "cpu"], "stats_schema_bad");
    assert!(errors(&good).is_empty());
    let bad = |f: &dyn Fn(&mut Value), want: &str| {
        let mut v = good.clone();
        f(&mut v);
        let e = errors(&v);
        assert!(e.iter().any(|m| m.contains(want)), "wanted an error with {want:?}, got {e:?}");
    };
    bad(&|v| drop(v["summary"].as_object_mut().unwrap().remove("fps")), "missing");
    bad(&|v| v["config"]["colour"] = Value::from(1), "not in the schema");
    bad(&|v| v["frames"][0]["rays"] = Value::from("many"), "not of type");
    bad(&|v| v["frames"][0]["l1_hit_rate"] = Value::from(1.5), "over the maximum");
    bad(&|v| v["config"]["kernel"] = Value::from("turbo"), "is not one of");
    bad(&|v| v["frames"][0]["waves"][0]["kind"] = Value::from(3), "not of type");
}
