//! `hart tables --table 2|3`: the complexity and the area of the configured GTU and T&I units
//! (`hart::model::area`), the paper's values beside ours.

use hart::model::area::{AreaItem, AreaReport, Basis, Component, UnitArea};

use crate::table_text::opt;

pub fn print_table2(rows: &[Component]) {
    println!("Table 2: complexity in floating-point units and on-chip memory (ours / paper's)");
    println!(
        "{:<10} {:<20} {:>4} {:>9} {:>9} {:>7} {:>9} {:>13} {:>11} {:>11}",
        "unit", "component", "n", "ADD", "MUL", "RCP", "CMP", "RF KB", "L1 KB", "L2 KB"
    );
    for r in rows {
        let both = |ours: f64, i: usize| match r.paper {
            Some(p) => format!("{ours:.0}/{:.0}", p[i]),
            None => format!("{ours:.0}"),
        };
        println!(
            "{:<10} {:<20} {:>4} {:>9} {:>9} {:>7} {:>9} {:>13} {:>11} {:>11}",
            r.unit,
            r.name,
            r.instances,
            both(r.add as f64, 0),
            both(r.mul as f64, 1),
            both(r.rcp as f64, 2),
            both(r.cmp as f64, 3),
            both(r.rf_bytes / 1024.0, 4),
            both(r.l1_bytes as f64 / 1024.0, 5),
            both(r.l2_bytes as f64 / 1024.0, 6),
        );
    }
}

fn print_unit(u: &UnitArea) {
    println!("{}", u.unit);
    println!("  {:<16} {:>8} {:>10} {:>9} {:>9}  basis", "item", "count", "unit mm2", "mm2", "paper");
    let line = |i: &AreaItem| {
        let basis = match i.basis {
            Some(Basis::Paper) => "paper's cache",
            Some(Basis::Interpolated) => "interpolated",
            Some(Basis::OutOfRange) => "OUT OF RANGE",
            None => "",
        };
        println!(
            "  {:<16} {:>8} {:>10} {:>9.3} {:>9}  {basis}",
            i.name,
            opt(i.count, 1),
            opt(i.unit_mm2, 5),
            i.mm2,
            opt(i.paper_mm2, 2)
        );
    };
    u.items.iter().for_each(line);
    println!("  {:<16} {:>8} {:>10} {:>9.3} {:>9}", "Total", "", "", u.total_mm2, opt(u.paper_total_mm2, 2));
}

pub fn print_table3(r: &AreaReport) {
    println!("Table 3: area at 65 nm (control 23% of the arithmetic, wiring 69% of everything)");
    print_unit(&r.gtu);
    print_unit(&r.tni);
    println!(
        "{} GTU units {:.2} mm2 (paper {}), {} T&I units {:.2} mm2 (paper {}): {:.1} mm2, {:.1}% of a {:.0} mm2 die",
        r.gtu_units,
        r.gtus_mm2,
        opt(r.paper_gtus_mm2, 1),
        r.tni_units,
        r.tnis_mm2,
        opt(r.paper_tnis_mm2, 1),
        r.total_mm2,
        100.0 * r.die_share,
        r.die_mm2
    );
    for c in &r.out_of_range {
        println!("warning: {c} is outside the paper's cache points (8-512 KiB, 1-8 ways): its area is not defended");
    }
}
