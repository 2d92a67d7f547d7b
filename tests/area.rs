//! Tables 2 and 3 (`hart::model::area`): the paper's configuration gives the paper's complexity
//! exactly and its areas by the paper's method, area grows with every size and count, a cache
//! the paper's points do not span is flagged, and the tables' JSON carries the area.

use hart::model::area::{self, cache_area, unit_mm2::*, Basis, CONTROL_SHARE, WIRING_SHARE};
use hart::model::Hw;

#[test]
fn the_paper_configuration_has_the_papers_complexity() {
    let rows = area::table2(&Hw::default());
    assert_eq!(rows.len(), 12);
    for r in &rows {
        let p = r.paper.expect("the paper's row");
        let ours = [
            r.add as f64,
            r.mul as f64,
            r.rcp as f64,
            r.cmp as f64,
            r.rf_bytes / 1024.0,
            r.l1_bytes as f64 / 1024.0,
            r.l2_bytes as f64 / 1024.0,
        ];
        assert_eq!(ours, p, "{} {}", r.unit, r.name);
    }
    // Another configuration has no paper's values.
    let mut hw = Hw::default();
    hw.tni.trv_per_unit = 8;
    assert!(area::table2(&hw).iter().all(|r| r.paper.is_none()));
}

/// The totals by the paper's method, computed here from Table 2's counts and Table 3's unit
/// areas. Against the paper: the GTU unit is 1.066 mm² against 1.07 (Table 3's rounding); the
/// T&I unit 9.724 against 9.51 (+2.2%), because Table 3's comparator area (0.08 mm²) is 111
/// comparators at 0.00072 mm², not Table 2's 211 (0.152), and its register files (1.18 mm²) 62
/// 4 KB files, not 254 KB's 63.5. Table 3's GTU wiring line (0.54 mm²) contradicts its own total:
/// 69% of the other lines is 0.44, which gives the 1.07 it states.
#[test]
fn table3_totals_follow_the_papers_method() {
    let a = area::area(&Hw::default());
    let unit = |arith: f64, memory: f64| (arith * (1.0 + CONTROL_SHARE) + memory) * (1.0 + WIRING_SHARE);
    let gtu_arith = 20.0 * FP_ADD + 17.0 * FP_MUL + FP_RCP + 18.0 * FP_CMP + 30.0 * INT_ADD;
    let gtu = unit(gtu_arith, 0.03 + 30.0 / 4.0 * RF_4K);
    let tni_arith = 107.0 * FP_ADD + 107.0 * FP_MUL + 4.0 * FP_RCP + 211.0 * FP_CMP + 45.0 * INT_ADD;
    let tni = unit(tni_arith, 16.0 * 0.037 + 1.23 + 0.25 + 254.0 / 4.0 * RF_4K);
    assert!((a.gtu.total_mm2 - gtu).abs() < 1e-12, "{} {gtu}", a.gtu.total_mm2);
    assert!((a.tni.total_mm2 - tni).abs() < 1e-12, "{} {tni}", a.tni.total_mm2);
    assert!((a.gtu.total_mm2 / 1.07 - 1.0).abs() < 0.005, "GTU {}", a.gtu.total_mm2);
    assert!((a.tni.total_mm2 / 9.51 - 1.0).abs() < 0.025, "T&I {}", a.tni.total_mm2);
    // Four GTUs and six T&I units: the paper's 4.3 and 57.1 mm², 31% of a 200 mm² die.
    assert!((a.gtus_mm2 - 4.0 * gtu).abs() < 1e-12 && (a.tnis_mm2 - 6.0 * tni).abs() < 1e-12);
    assert!((a.die_share - (4.0 * gtu + 6.0 * tni) / 200.0).abs() < 1e-12);
    assert!((0.30..0.32).contains(&a.die_share), "{}", a.die_share);
    assert!(a.out_of_range.is_empty());
    // The paper's lines are carried beside ours.
    assert_eq!(a.gtu.paper_total_mm2, Some(1.07));
    assert_eq!(a.tni.paper_total_mm2, Some(9.51));
    let l2 = a.tni.items.iter().find(|i| i.name == "TRV L2").unwrap();
    assert_eq!((l2.mm2, l2.paper_mm2, l2.basis), (1.23, Some(1.23), Some(Basis::Paper)));
}

/// More of anything never costs less area, and more cache or more units always cost more.
#[test]
fn area_grows_with_every_size_and_count() {
    let base = area::area(&Hw::default()).total_mm2;
    type Change = Box<dyn Fn(&mut Hw)>;
    let changes: Vec<(&str, Change)> = vec![
        ("trv_l1 32 KB", Box::new(|h| h.caches.trv_l1.size_bytes = 32768)),
        ("trv_l1 4-way", Box::new(|h| h.caches.trv_l1.ways = 4)),
        ("trv_l2 1 MB", Box::new(|h| h.caches.trv_l2.size_bytes = 1 << 20)),
        ("trv_l2 8-way", Box::new(|h| h.caches.trv_l2.ways = 8)),
        ("ist_l1 256 KB", Box::new(|h| h.caches.ist_l1.size_bytes = 1 << 18)),
        ("ist_l1 4-way", Box::new(|h| h.caches.ist_l1.ways = 4)),
        ("7 T&I units", Box::new(|h| h.tni.units = 7)),
        ("17 TRV units", Box::new(|h| h.tni.trv_per_unit = 17)),
        ("2 ISTs", Box::new(|h| h.tni.ist_per_unit = 2)),
        ("64 slots", Box::new(|h| h.tni.slots_per_trv = 64)),
        ("5 GTUs", Box::new(|h| h.gtu.units = 5)),
        ("16 KB refit cache", Box::new(|h| h.gtu.refit_cache_bytes = 16384)),
        ("4-way refit cache", Box::new(|h| h.gtu.refit_cache_ways = 4)),
    ];
    for (what, change) in &changes {
        let mut hw = Hw::default();
        change(&mut hw);
        let a = area::area(&hw).total_mm2;
        assert!(a > base, "{what}: {a} mm² against {base}");
    }
    // Cache area alone, over sizes from 1 KB to 4 MB and 1 to 16 ways.
    let sizes: Vec<u64> = (10..=22).map(|s| 1 << s).collect();
    for ways in [1, 2, 4, 8, 16] {
        let a: Vec<f64> = sizes.iter().map(|&b| cache_area(b, ways).mm2).collect();
        assert!(a.windows(2).all(|w| w[1] > w[0]), "{ways}-way: {a:?}");
    }
    for &b in &sizes {
        let a: Vec<f64> = [1, 2, 4, 8, 16].iter().map(|&w| cache_area(b, w).mm2).collect();
        assert!(a.windows(2).all(|w| w[1] > w[0]), "{b} B: {a:?}");
    }
}

#[test]
fn caches_outside_the_papers_points_are_flagged() {
    let mut hw = Hw::default();
    hw.caches.trv_l1.size_bytes = 4096;
    hw.caches.trv_l2.size_bytes = 2 << 20;
    let a = area::area(&hw);
    assert_eq!(a.out_of_range, ["T&I unit TRV L1: 4 KiB 2-way", "T&I unit TRV L2: 2048 KiB 4-way"]);
    let l1 = a.tni.items.iter().find(|i| i.name == "TRV L1").unwrap();
    assert_eq!(l1.basis, Some(Basis::OutOfRange));
    hw.caches.trv_l1.size_bytes = 32768;
    hw.caches.trv_l2.size_bytes = 1 << 19;
    let a = area::area(&hw);
    assert!(a.out_of_range.is_empty());
    assert_eq!(a.tni.items.iter().find(|i| i.name == "TRV L1").unwrap().basis, Some(Basis::Interpolated));
}

fn hart_json(args: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hart")).args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `hart tables --table 2|3 --json`, the text of Table 3 with another hardware file (its
/// warning), and the area columns of Tables 4 and 6.
#[test]
fn the_tables_carry_the_area() {
    let t2 = hart_json(&["tables", "--table", "2", "--json"]);
    assert_eq!(t2["table"], 2);
    assert_eq!(t2["rows"][11]["name"], "Total");
    assert_eq!(t2["rows"][11]["cmp"], 211);
    let t3 = hart_json(&["tables", "--table", "3", "--json"]);
    let a = area::area(&Hw::default());
    assert_eq!(t3["rows"]["tni"]["total_mm2"].as_f64(), Some(a.tni.total_mm2));
    assert_eq!(t3["rows"]["paper_tnis_mm2"].as_f64(), Some(57.1));
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("area");
    std::fs::create_dir_all(&d).unwrap();
    let hw = d.join("small_l1.toml");
    std::fs::write(&hw, "[caches]\ntrv_l1 = { size_bytes = 4096, ways = 2, block_bytes = 64 }\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hart"))
        .args(["tables", "--table", "3", "--hw"])
        .arg(&hw)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("OUT OF RANGE") && text.contains("warning: T&I unit TRV L1: 4 KiB 2-way"), "{text}");
    let t4 = hart_json(&["tables", "--table", "4", "--scene", "cloth", "--width", "64", "--height", "40", "--json"]);
    let row = &t4["rows"][0];
    let (area, fps) = (row["area_mm2"].as_f64().unwrap(), row["est_fps"].as_f64().unwrap());
    assert_eq!(area, a.total_mm2);
    let by_ray = row["by_ray"].as_array().unwrap();
    assert_eq!(by_ray[0]["ray_type"], "primary");
    let rays: u64 = by_ray.iter().map(|t| t["rays"].as_u64().unwrap()).sum();
    assert_eq!(Some(rays), row["rays_per_frame"].as_u64());
    assert!((row["fps_per_mm2"].as_f64().unwrap() - fps / area).abs() < 1e-9 * fps);
    let t6 = hart_json(&[
        "tables", "--table", "6", "--scene", "fairy", "--width", "32", "--height", "20", "--spp", "1", "--json",
    ]);
    let row = &t6["rows"][0];
    assert_eq!(row["tni_area_mm2"].as_f64(), Some(a.tnis_mm2));
    let m = row["est_mrays_per_s"].as_f64().unwrap();
    assert!((row["mrays_per_s_per_mm2"].as_f64().unwrap() - m / a.tnis_mm2).abs() < 1e-9 * m);
}
