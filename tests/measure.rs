//! The library's measurements are what `hart tables` prints: the rows of
//! `hart::measure::{tables, trees}` called from Rust equal, field for field, the rows of
//! `hart tables --json` for the same scene and settings (the command adds only arguments,
//! progress and text).

use hart::measure::tables::{table4, table6, TableSettings};
use hart::measure::trees::{table1, table8, Table1Settings};
use hart::measure::Timing;
use hart::model::Hw;
use serde_json::Value;

/// `hart tables ARGS --json`'s rows.
fn cli_rows(args: &[&str]) -> Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["tables", "--json", "--scene", "cloth"])
        .args(args)
        .output()
        .expect("run hart");
    assert!(out.status.success(), "hart tables {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    v["rows"].clone()
}

fn cloth() -> hart::scene::Scene {
    hart::scene::spec::load("cloth").unwrap()
}

#[test]
fn table4_from_the_library_equals_the_command_line() {
    for (timing, name) in [(Timing::Bounds, "bounds"), (Timing::Cycle, "cycle")] {
        let settings = TableSettings { width: Some(96), height: Some(60), timing, ..TableSettings::default() };
        let rows = table4(&settings, &[cloth()], &Hw::default(), &mut ()).unwrap();
        assert_eq!(rows.len(), 2, "D = 0 and 2");
        assert!(rows.iter().all(|r| r.rays_per_frame > 0 && r.est_fps > 0.0));
        let lib = serde_json::to_value(&rows).unwrap();
        assert_eq!(lib, cli_rows(&["--table", "4", "--width", "96", "--height", "60", "--timing", name]), "{name}");
    }
}

#[test]
fn table6_from_the_library_equals_the_command_line() {
    let settings =
        TableSettings { width: Some(64), height: Some(40), spp: 1, timing: Timing::Bounds, ..TableSettings::default() };
    let rows = table6(&settings, &[cloth()], &Hw::default(), &mut ()).unwrap();
    assert_eq!(rows.len(), 3, "primary, AO and diffuse rays");
    let lib = serde_json::to_value(&rows).unwrap();
    let args = ["--table", "6", "--width", "64", "--height", "40", "--spp", "1", "--timing", "bounds"];
    assert_eq!(lib, cli_rows(&args));
}

#[test]
fn the_trees_from_the_library_equal_the_command_line() {
    // Table 1's build times are measured, so they differ between runs: the rest must not.
    let settings = Table1Settings { width: 64, height: 40, builds: 1, ..Table1Settings::default() };
    let mut lib = serde_json::to_value(table1(&settings, &[cloth()], &mut ())).unwrap();
    let mut cli = cli_rows(&["--table", "1", "--width", "64", "--height", "40", "--builds", "1"]);
    for rows in [&mut lib, &mut cli] {
        for r in rows.as_array_mut().unwrap() {
            for timed in ["build_ms", "ratio_build_ms"] {
                r.as_object_mut().unwrap().remove(timed);
            }
        }
    }
    assert_eq!(lib.as_array().unwrap().len(), 4, "KT:KI 1, 2, 5, 10");
    assert_eq!(lib, cli);
    let lib = serde_json::to_value(table8(&[cloth()])).unwrap();
    assert_eq!(lib, cli_rows(&["--table", "8"]));
}
