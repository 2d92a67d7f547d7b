//! `hart tables --table 4|6|7`: prints the rows of `hart::measure::tables`.

use crate::table_text::opt;
use hart::golden::anatomy::MissClasses;
use hart::measure::tables::{Table4Row, WaveRow};
use hart::render::ray_types::RayTypeStats;

/// The causes' shares as text, the largest first (those under half a percent left out).
fn stalls_line(shares: &[(&'static str, f64)]) -> String {
    let mut v = shares.to_vec();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v.iter().filter(|(_, x)| *x >= 0.005).map(|(n, x)| format!("{n} {:.0}%", x * 100.0)).collect::<Vec<_>>().join(", ")
}

/// Per-ray-type lines (`--by-ray`, and `hart render --kernel emulate`'s summary), indented.
pub fn print_by_ray(rows: &[RayTypeStats], indent: &str) {
    let f = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |x| format!("{x:.p$}"));
    let pc = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{:.1}%", x * 100.0));
    let classes = rows.iter().any(|t| t.misses.is_some());
    println!(
        "{indent}{:<22} {:>10} {:>8} {:>8} {:>8} {:>7} {:>7} {:>7} {:>8} {:>8}{}",
        "ray type",
        "rays",
        "TRV/ray",
        "IST/ray",
        "L1/ray",
        "L1",
        "L2",
        "IST",
        "waits",
        "stalls",
        if classes { "  L1 misses: compulsory/capacity/conflict, in flight (% of accesses)" } else { "" }
    );
    for t in rows {
        let accesses = t.l1_accesses_per_ray.unwrap_or(0.0) * t.rays as f64;
        let anatomy = t.misses.map_or(String::new(), |m| format!("  {}", classes_line(&m.trv_l1, accesses)));
        println!(
            "{indent}{:<22} {:>10} {:>8} {:>8} {:>8} {:>7} {:>7} {:>7} {:>8} {:>8}{anatomy}",
            t.label(),
            t.rays,
            f(t.trv_steps_per_ray, 2),
            f(t.ist_steps_per_ray, 2),
            f(t.l1_accesses_per_ray, 1),
            pc(t.l1_hit_rate),
            pc(t.l2_hit_rate),
            pc(t.ist_hit_rate),
            f(t.memory_waits_per_ray, 2),
            f(t.ist_stalls_per_ray, 2),
        );
    }
}

/// One cache's miss classes and hits in flight as percentages of its `accesses`.
fn classes_line(m: &MissClasses, accesses: f64) -> String {
    let p = |x: u64| if accesses > 0.0 { 100.0 * x as f64 / accesses } else { 0.0 };
    format!("{:.2}/{:.2}/{:.2}, {:.2}", p(m.compulsory), p(m.capacity), p(m.conflict), p(m.in_flight))
}

/// A rate as a whole percentage, or "-".
fn pct(x: Option<f64>) -> String {
    x.map_or("-".to_string(), |x| format!("{:.0}", x * 100.0))
}

pub fn print_table4(rows: &[Table4Row], by_ray: bool) {
    println!(
        "{:<7} {:>2} | {:>6} {:>15} {:>11} {:>8} {:>6} {:>8} | paper: {:>6} {:>15} {:>11} {:>8} {:>6}",
        "scene",
        "D",
        "Mrays",
        "refit/L1/L2/IST",
        "TRV/IST",
        "MB/frame",
        "FPS",
        "limit",
        "Mrays",
        "refit/L1/L2/IST",
        "TRV/IST",
        "MB/frame",
        "FPS"
    );
    for r in rows {
        let rates = [r.bv_refit_hit_rate, r.l1_hit_rate, r.l2_hit_rate, r.ist_hit_rate].map(|x| pct(Some(x)));
        let paper =
            [r.paper_bv_refit_hit_rate, r.paper_l1_hit_rate, r.paper_l2_hit_rate, r.paper_ist_hit_rate].map(pct);
        println!(
            "{:<7} {:>2} | {:>6.2} {:>15} {:>11} {:>8.1} {:>6.0} {:>8} | {:>13} {:>15} {:>11} {:>8} {:>6}",
            r.scene,
            r.depth,
            r.rays_per_frame as f64 / 1e6,
            rates.join("/"),
            format!("{:.1}/{:.2}", r.trv_steps_per_ray, r.ist_steps_per_ray),
            r.traffic_mb_per_frame,
            r.est_fps,
            r.bottleneck,
            opt(r.paper_rays_per_frame.map(|x| x / 1e6), 1),
            paper.join("/"),
            format!("{}/{}", opt(r.paper_trv_steps_per_ray, 1), opt(r.paper_ist_steps_per_ray, 1)),
            opt(r.paper_traffic_mb_per_frame, 1),
            opt(r.paper_est_fps, 0),
        );
        if let (Some(c), Some(b)) = (&r.cycle, &r.bounds) {
            println!(
                "{:>11}cycles ({}): TRV/IST busy {:.0}/{:.0}% (bounds {:.0}/{:.0}%, {:.0} FPS); TRV idle: {}",
                "",
                c.secondary_order,
                c.est.trv_utilisation * 100.0,
                c.est.ist_utilisation * 100.0,
                b.trv_utilisation * 100.0,
                b.ist_utilisation * 100.0,
                b.fps,
                stalls_line(&c.trv_stall_shares)
            );
        }
        if by_ray {
            print_by_ray(&r.by_ray, "           ");
            for t in r.cycle.iter().flat_map(|c| &c.by_ray) {
                println!(
                    "{:>11}cycles, {:<22} {:>9}: TRV/IST busy {:.0}/{:.0}%; TRV idle: {}",
                    "",
                    t.ray_type,
                    t.cycles,
                    t.trv_utilisation * 100.0,
                    t.ist_utilisation * 100.0,
                    stalls_line(&t.trv_stall_shares)
                );
            }
        }
    }
    let how = match rows.first().map(|r| r.timing) {
        Some("cycle") => "the cycle-level simulation",
        _ => "the timing model's bounds",
    };
    println!("Estimated by {how} (hw/hart.toml): 6 T&I units, 4 GTUs, 500 MHz; frames overlap GTU and T&I work.");
}

pub fn print_waves(rows: &[WaveRow], by_ray: bool) {
    println!(
        "{:<7} {:<8} {:>6} | {:>7} {:>10} {:>11} {:>6} {:>8} {:>12} | paper: {:>7} {:>10} {:>11} {:>8}",
        "scene",
        "rays",
        "reuse",
        "TRV/IST",
        "L1/L2/IST",
        "steps",
        "GB/s",
        "Mrays/s",
        "limit",
        "TRV/IST",
        "L1/L2/IST",
        "steps",
        "Mrays/s"
    );
    for r in rows {
        let p = &r.paper;
        println!(
            "{:<7} {:<8} {:>6} | {:>7} {:>10} {:>11} {:>6.1} {:>8.0} {:>12} | {:>14} {:>10} {:>11} {:>8}",
            r.scene,
            r.ray_type,
            if r.reuse.unwrap_or(true) { "on" } else { "off" },
            format!("{}/{}", pct(Some(r.trv_utilisation)), pct(Some(r.ist_utilisation))),
            [r.l1_hit_rate, r.l2_hit_rate, r.ist_hit_rate].map(|x| pct(Some(x))).join("/"),
            format!("{:.1}/{:.1}", r.trv_steps_per_ray, r.ist_steps_per_ray),
            r.traffic_gb_per_s,
            r.est_mrays_per_s,
            r.bound,
            format!("{}/{}", pct(p.trv_utilisation), pct(p.ist_utilisation)),
            [p.l1_hit_rate, p.l2_hit_rate, p.ist_hit_rate].map(pct).join("/"),
            format!("{}/{}", opt(p.trv_steps_per_ray, 1), opt(p.ist_steps_per_ray, 1)),
            opt(p.est_mrays_per_s, 0),
        );
        if let (Some(c), Some(b)) = (&r.cycle, &r.bounds) {
            println!(
                "{:>17} cycles: {} (bounds TRV/IST busy {:.0}/{:.0}%, {:.0} Mrays/s); TRV idle: {}",
                "",
                c.report.cycles,
                b.trv_utilisation * 100.0,
                b.ist_utilisation * 100.0,
                b.mrays_per_s,
                stalls_line(&c.trv_stall_shares)
            );
        }
        if by_ray {
            // Each cache's accesses: its hits and misses.
            let line = |m: &MissClasses, c: &hart::golden::cache::CacheStats| classes_line(m, c.accesses() as f64);
            println!(
                "{:>17} misses, compulsory/capacity/conflict, in flight (% of accesses): L1 {}; L2 {}; IST {}",
                "",
                line(&r.misses.trv_l1, &r.caches.trv_l1),
                line(&r.misses.trv_l2, &r.caches.trv_l2),
                line(&r.misses.ist_l1, &r.caches.ist_l1)
            );
        }
    }
    let how = match rows.first().map(|r| r.timing) {
        Some("cycle") => "by the cycle-level simulation",
        _ => "on the timing model",
    };
    println!("Estimated {how} with 8 memory channels (paper §4.4). Paper values exist for fairy only (its other scenes are not built in).");
}
