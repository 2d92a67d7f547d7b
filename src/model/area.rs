//! What the configured hardware costs: the complexity of a GTU and a T&I unit in floating-point
//! units and on-chip memory (paper §4.2, Table 2), and their area at 65 nm by the paper's method
//! (Table 3): each arithmetic unit at its area from [29], caches and 4 KB register files from
//! CACTI 6.5, control at 23% of the arithmetic's area, and 69% on top of everything for two
//! levels of wiring.
//!
//! Each component's counts are the paper's (Table 2) for one instance, times the instances the
//! hardware file configures: the TRV units and their slots, the IST units, the caches' sizes
//! and associativities. Caches the paper does not list are scaled from its four points (8 KB,
//! 16 KB and 128 KB 2-way, 512 KB 4-way) by a declared assumption ([`cache_area`]); a size or
//! associativity outside those points' span is computed the same way and flagged, never passed
//! off as defended.

use super::Hw;
use serde::Serialize;

/// Table 3's unit areas in mm² at 65 nm (from [29] and CACTI 6.5).
pub mod unit_mm2 {
    pub const FP_ADD: f64 = 0.003;
    pub const FP_MUL: f64 = 0.01;
    pub const FP_RCP: f64 = 0.11;
    pub const FP_CMP: f64 = 0.00072;
    pub const INT_ADD: f64 = 0.00066;
    /// A 4 KB register file.
    pub const RF_4K: f64 = 0.019;
}

/// §4.2: "control parts require 23% of the total area for arithmetic units".
pub const CONTROL_SHARE: f64 = 0.23;
/// §4.2: "we added 69% overhead" for two levels of wiring.
pub const WIRING_SHARE: f64 = 0.69;
/// §4.2: "a 200 mm2 die area".
pub const DIE_MM2: f64 = 200.0;

/// The paper's caches (Table 3 with §4.2's sizes): size in KiB, ways, mm².
pub const CACHE_POINTS: [(f64, u32, f64); 4] = [(8.0, 2, 0.03), (16.0, 2, 0.037), (128.0, 2, 0.25), (512.0, 4, 1.23)];

/// Assumption: each doubling of the ways costs 5% more area at the same size (wider tag
/// comparison and way multiplexing; the paper gives no cache at two associativities, and
/// CACTI's trend for read-only caches of these sizes is a few percent per doubling).
pub const AREA_PER_WAY_DOUBLING: f64 = 1.05;

/// How a cache's area was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    /// One of the paper's caches.
    Paper,
    /// Between the paper's points: defended by the assumption of [`cache_area`].
    Interpolated,
    /// Outside the points' span (below 8 KB, above 512 KB, or other than 1 to 8 ways): the
    /// same formula, not defended by any point.
    OutOfRange,
}

/// A cache's area in mm² and how it was found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CacheArea {
    pub mm2: f64,
    pub basis: Basis,
}

/// The area of a read-only cache of `bytes` and `ways`. Assumption (a fit through the paper's
/// points, declared): area follows a power law in size between neighbouring points of the
/// paper's caches taken at 2 ways (the 512 KB L2's 4 ways removed by
/// [`AREA_PER_WAY_DOUBLING`]) — a straight line in log-log, CACTI's own trend being close to one
/// — beyond the end points the nearest segment's law, and [`AREA_PER_WAY_DOUBLING`] for each
/// doubling of the ways from 2. Block size and banking are left out: the paper's points mix
/// 64 B and 256 B blocks, one and eight banks.
pub fn cache_area(bytes: u64, ways: u32) -> CacheArea {
    let kib = bytes as f64 / 1024.0;
    let ways_factor = |w: u32| AREA_PER_WAY_DOUBLING.powf((w.max(1) as f64 / 2.0).log2());
    if let Some(&(_, _, mm2)) = CACHE_POINTS.iter().find(|p| p.0 == kib && p.1 == ways) {
        return CacheArea { mm2, basis: Basis::Paper };
    }
    let pts: Vec<(f64, f64)> = CACHE_POINTS.iter().map(|&(k, w, a)| (k.ln(), (a / ways_factor(w)).ln())).collect();
    let x = kib.max(f64::MIN_POSITIVE).ln();
    let seg = pts.windows(2).position(|s| x <= s[1].0).unwrap_or(pts.len() - 2);
    let ((x0, y0), (x1, y1)) = (pts[seg], pts[seg + 1]);
    let y = y0 + (x - x0) * (y1 - y0) / (x1 - x0);
    let inside = (CACHE_POINTS[0].0..=CACHE_POINTS[3].0).contains(&kib) && (1..=8).contains(&ways);
    CacheArea { mm2: y.exp() * ways_factor(ways), basis: if inside { Basis::Interpolated } else { Basis::OutOfRange } }
}

/// Register files as whole 4 KB register files, Table 3's unit.
pub fn rf_area(bytes: f64) -> f64 {
    bytes / 4096.0 * unit_mm2::RF_4K
}

/// One row of Table 2: a component, its instances in one unit, and their floating-point units
/// and on-chip memory together (bytes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Component {
    pub unit: &'static str,
    pub name: &'static str,
    pub instances: u32,
    pub add: u32,
    pub mul: u32,
    pub rcp: u32,
    pub cmp: u32,
    pub rf_bytes: f64,
    pub l1_bytes: u64,
    pub l2_bytes: u64,
    /// The paper's row for the paper's configuration (Table 2): add, mul, rcp, cmp, RF, L1, L2
    /// (KB).
    pub paper: Option<[f64; 7]>,
}

impl Component {
    #[allow(clippy::too_many_arguments)]
    fn of(unit: &'static str, name: &'static str, n: u32, fp: [u32; 4], rf: f64, l1: u64, l2: u64) -> Self {
        Component {
            unit,
            name,
            instances: n,
            add: fp[0] * n,
            mul: fp[1] * n,
            rcp: fp[2] * n,
            cmp: fp[3] * n,
            rf_bytes: rf * n as f64,
            l1_bytes: l1 * n as u64,
            l2_bytes: l2 * n as u64,
            paper: None,
        }
    }

    fn paper(mut self, row: [f64; 7]) -> Self {
        self.paper = Some(row);
        self
    }
}

const KB: f64 = 1024.0;

/// Table 2's per-TRV register files (207 KB for 16 TRV units of 32 slots: the ray state, the
/// 8-entry stacks, the accumulation buffer and pipeline registers) per ray slot. Assumption: they
/// scale with the slots, the paper giving only the total.
pub const TRV_RF_PER_SLOT: f64 = 207.0 * KB / (16.0 * 32.0);

/// Integer adders (address and stack-pointer arithmetic), which Table 2 leaves out: Table 3's
/// integer-adder areas at 0.00066 mm² each are 30 in a GTU unit and 45 in a T&I unit. Assumption:
/// a T&I unit's scale with its TRV units.
pub const GTU_INT_ADDERS: f64 = 30.0;
pub const TNI_INT_ADDERS_PER_TRV: f64 = 45.0 / 16.0;

/// Table 2 for the configured hardware: a GTU unit's components, then a T&I unit's, then the
/// two totals (`name` "Total").
pub fn table2(hw: &Hw) -> Vec<Component> {
    let c = &hw.caches;
    let paper = *hw == Hw::default();
    let p = |row: Component, v: [f64; 7]| if paper { row.paper(v) } else { row };
    let g = "GTU unit";
    let t = "T&I unit";
    let refit = hw.gtu.refit_cache_bytes as u64;
    let gtu = vec![
        p(Component::of(g, "Idx. fetch", 1, [0; 4], 2.0 * KB, 0, 0), [0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0]),
        p(Component::of(g, "Vtx. fetch", 1, [0; 4], 5.0 * KB, 0, 0), [0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0]),
        p(Component::of(g, "Vtx. interp.", 1, [10, 5, 0, 0], KB, 0, 0), [10.0, 5.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
        p(
            Component::of(g, "TriAccel/AABB calc.", 1, [10, 12, 1, 7], 20.0 * KB, 0, 0),
            [10.0, 12.0, 1.0, 7.0, 20.0, 0.0, 0.0],
        ),
        p(Component::of(g, "BV refit", 1, [0, 0, 0, 11], 2.0 * KB, refit, 0), [0.0, 0.0, 0.0, 11.0, 2.0, 8.0, 0.0]),
    ];
    let tni = vec![
        p(Component::of(t, "RD", 1, [0, 0, 3, 0], 2.0 * KB, 0, 0), [0.0, 0.0, 3.0, 0.0, 2.0, 0.0, 0.0]),
        p(
            Component::of(
                t,
                "TRV",
                hw.tni.trv_per_unit,
                [6, 6, 0, 13],
                TRV_RF_PER_SLOT * hw.tni.slots_per_trv as f64,
                c.trv_l1.size_bytes as u64,
                0,
            ),
            [96.0, 96.0, 0.0, 208.0, 207.0, 256.0, 0.0],
        ),
        p(
            Component::of(t, "TRV L2", 1, [0; 4], 0.0, 0, c.trv_l2.size_bytes as u64),
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 512.0],
        ),
        p(
            Component::of(t, "IST", hw.tni.ist_per_unit, [11, 11, 1, 3], 13.0 * KB, c.ist_l1.size_bytes as u64, 0),
            [11.0, 11.0, 1.0, 3.0, 13.0, 128.0, 0.0],
        ),
        p(Component::of(t, "I/O buffer", 1, [0; 4], 32.0 * KB, 0, 0), [0.0, 0.0, 0.0, 0.0, 32.0, 0.0, 0.0]),
    ];
    let total = |unit: &'static str, rows: &[Component], v: [f64; 7]| {
        let mut s = Component::of(unit, "Total", 1, [0; 4], 0.0, 0, 0);
        for r in rows {
            (s.add, s.mul, s.rcp, s.cmp) = (s.add + r.add, s.mul + r.mul, s.rcp + r.rcp, s.cmp + r.cmp);
            (s.rf_bytes, s.l1_bytes, s.l2_bytes) =
                (s.rf_bytes + r.rf_bytes, s.l1_bytes + r.l1_bytes, s.l2_bytes + r.l2_bytes);
        }
        p(s, v)
    };
    let gtu_total = total(g, &gtu, [20.0, 17.0, 1.0, 18.0, 30.0, 8.0, 0.0]);
    let tni_total = total(t, &tni, [107.0, 107.0, 4.0, 211.0, 254.0, 384.0, 512.0]);
    gtu.into_iter().chain([gtu_total]).chain(tni).chain([tni_total]).collect()
}

/// One line of Table 3: an item's area in mm² (with its unit area where it has one), and the
/// paper's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AreaItem {
    pub name: &'static str,
    pub count: Option<f64>,
    pub unit_mm2: Option<f64>,
    pub mm2: f64,
    /// How a cache's area was found (caches only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub basis: Option<Basis>,
    pub paper_mm2: Option<f64>,
}

/// Table 3 for one unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitArea {
    pub unit: &'static str,
    pub items: Vec<AreaItem>,
    pub arithmetic_mm2: f64,
    pub control_mm2: f64,
    pub memory_mm2: f64,
    pub wiring_mm2: f64,
    pub total_mm2: f64,
    pub paper_total_mm2: Option<f64>,
}

/// Table 3 and the die: both units, their counts and what they take of the die.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AreaReport {
    pub gtu: UnitArea,
    pub tni: UnitArea,
    pub gtu_units: u32,
    pub tni_units: u32,
    /// The GTU units together, the T&I units together, and both.
    pub gtus_mm2: f64,
    pub tnis_mm2: f64,
    pub total_mm2: f64,
    pub die_mm2: f64,
    pub die_share: f64,
    /// The paper's four GTUs and six T&I units (§4.2), for the paper's configuration.
    pub paper_gtus_mm2: Option<f64>,
    pub paper_tnis_mm2: Option<f64>,
    /// Caches whose area is outside the span the paper's points defend.
    pub out_of_range: Vec<String>,
}

/// Paper's Table 3 lines: GTU (FP ADD, MUL, RCP, CMP, INT ADD, control, wiring, refit cache,
/// RFs, total) and T&I (…, TRV L1, L2, IST, RFs, total).
const PAPER_GTU: [f64; 10] = [0.06, 0.17, 0.11, 0.01, 0.02, 0.09, 0.54, 0.03, 0.14, 1.07];
const PAPER_TNI: [f64; 12] = [0.32, 1.07, 0.44, 0.08, 0.03, 0.45, 3.88, 0.60, 1.23, 0.25, 1.18, 9.51];

/// The area of one unit from its Table 2 total row, its integer adders and its caches (name,
/// instances, bytes, ways, paper mm²).
fn unit_area(
    unit: &'static str,
    total: &Component,
    int_adders: f64,
    caches: &[(&'static str, u32, u64, u32)],
    paper: Option<&[f64]>,
    out_of_range: &mut Vec<String>,
) -> UnitArea {
    let pp = |i: usize| paper.map(|p| p[i]);
    let fp = |name, n: f64, a: f64, i| AreaItem {
        name,
        count: Some(n),
        unit_mm2: Some(a),
        mm2: n * a,
        basis: None,
        paper_mm2: pp(i),
    };
    use unit_mm2::*;
    let arithmetic = vec![
        fp("FP ADD", total.add as f64, FP_ADD, 0),
        fp("FP MUL", total.mul as f64, FP_MUL, 1),
        fp("FP RCP", total.rcp as f64, FP_RCP, 2),
        fp("FP CMP", total.cmp as f64, FP_CMP, 3),
        fp("INT ADD", int_adders, INT_ADD, 4),
    ];
    let arithmetic_mm2: f64 = arithmetic.iter().map(|i| i.mm2).sum();
    let control_mm2 = CONTROL_SHARE * arithmetic_mm2;
    let n_paper = paper.map_or(0, <[f64]>::len);
    let mut memory = Vec::new();
    for (k, &(name, n, bytes, ways)) in caches.iter().enumerate() {
        let a = cache_area(bytes, ways);
        if a.basis == Basis::OutOfRange {
            out_of_range.push(format!("{unit} {name}: {} KiB {ways}-way", bytes / 1024));
        }
        memory.push(AreaItem {
            name,
            count: Some(n as f64),
            unit_mm2: Some(a.mm2),
            mm2: a.mm2 * n as f64,
            basis: Some(a.basis),
            paper_mm2: pp(7 + k),
        });
    }
    memory.push(AreaItem {
        name: "4K RFs",
        count: Some(total.rf_bytes / 4096.0),
        unit_mm2: Some(RF_4K),
        mm2: rf_area(total.rf_bytes),
        basis: None,
        paper_mm2: (n_paper > 0).then(|| pp(n_paper - 2)).flatten(),
    });
    let memory_mm2: f64 = memory.iter().map(|i| i.mm2).sum();
    let wiring_mm2 = WIRING_SHARE * (arithmetic_mm2 + control_mm2 + memory_mm2);
    let mut items = arithmetic;
    items.push(AreaItem {
        name: "Control/Etc.",
        count: None,
        unit_mm2: None,
        mm2: control_mm2,
        basis: None,
        paper_mm2: pp(5),
    });
    items.push(AreaItem {
        name: "Wiring overhead",
        count: None,
        unit_mm2: None,
        mm2: wiring_mm2,
        basis: None,
        paper_mm2: pp(6),
    });
    items.extend(memory);
    UnitArea {
        unit,
        items,
        arithmetic_mm2,
        control_mm2,
        memory_mm2,
        wiring_mm2,
        total_mm2: arithmetic_mm2 + control_mm2 + memory_mm2 + wiring_mm2,
        paper_total_mm2: (n_paper > 0).then(|| pp(n_paper - 1)).flatten(),
    }
}

/// Table 3 for the configured hardware, and the area of all its units on the die.
pub fn area(hw: &Hw) -> AreaReport {
    let rows = table2(hw);
    let total = |unit: &str| rows.iter().find(|r| r.unit == unit && r.name == "Total").expect("a total row").clone();
    let paper = *hw == Hw::default();
    let c = &hw.caches;
    let mut out_of_range = Vec::new();
    let gtu = unit_area(
        "GTU unit",
        &total("GTU unit"),
        GTU_INT_ADDERS,
        &[("BV refit", 1, hw.gtu.refit_cache_bytes as u64, hw.gtu.refit_cache_ways)],
        paper.then_some(&PAPER_GTU[..]),
        &mut out_of_range,
    );
    let tni = unit_area(
        "T&I unit",
        &total("T&I unit"),
        TNI_INT_ADDERS_PER_TRV * hw.tni.trv_per_unit as f64,
        &[
            ("TRV L1", hw.tni.trv_per_unit, c.trv_l1.size_bytes as u64, c.trv_l1.ways),
            ("TRV L2", 1, c.trv_l2.size_bytes as u64, c.trv_l2.ways),
            ("IST", hw.tni.ist_per_unit, c.ist_l1.size_bytes as u64, c.ist_l1.ways),
        ],
        paper.then_some(&PAPER_TNI[..]),
        &mut out_of_range,
    );
    let gtus_mm2 = gtu.total_mm2 * hw.gtu.units as f64;
    let tnis_mm2 = tni.total_mm2 * hw.tni.units as f64;
    let total_mm2 = gtus_mm2 + tnis_mm2;
    AreaReport {
        gtu_units: hw.gtu.units,
        tni_units: hw.tni.units,
        gtus_mm2,
        tnis_mm2,
        total_mm2,
        die_mm2: DIE_MM2,
        die_share: total_mm2 / DIE_MM2,
        paper_gtus_mm2: paper.then_some(4.3),
        paper_tnis_mm2: paper.then_some(57.1),
        gtu,
        tni,
        out_of_range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_caches_are_their_points_and_sizes_between_are_interpolated() {
        for &(kib, ways, mm2) in &CACHE_POINTS {
            assert_eq!(cache_area((kib * 1024.0) as u64, ways), CacheArea { mm2, basis: Basis::Paper });
        }
        let a = cache_area(32 * 1024, 2);
        assert_eq!(a.basis, Basis::Interpolated);
        assert!(a.mm2 > 0.037 && a.mm2 < 0.25, "{a:?}");
        assert_eq!(cache_area(4 * 1024, 2).basis, Basis::OutOfRange);
        assert_eq!(cache_area(1024 * 1024, 4).basis, Basis::OutOfRange);
        assert_eq!(cache_area(16 * 1024, 16).basis, Basis::OutOfRange);
    }
}
