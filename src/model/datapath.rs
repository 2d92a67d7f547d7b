//! The depths of the TRV and IST pipelines, derived from their datapaths (paper §3.4: the
//! ray-AABB unit has 6 adders, 6 multipliers and 13 comparators; the ray-triangle unit 11
//! adders, 11 multipliers, a reciprocal unit and 4 comparators) and the latencies of the
//! floating-point units (§4.2: multiplier 2, adder 2, comparator 1 and reciprocal 16 cycles).
//! A pipeline's depth is the critical path of its datapath: the longest chain of dependent
//! operations, each taking its unit's latency, with every operation fully pipelined. The graphs
//! below are the operations of the twins (`golden::ray::ray_box`, `golden::ist::wald`) in their
//! order; the slab test's robust far factor (one more multiply, Ize 2013) is hart's and is left
//! out, as it is not in the paper's datapath.

use serde::{Deserialize, Serialize};

/// The latencies of the floating-point units, in cycles (§4.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FpLatency {
    pub add: f64,
    pub mul: f64,
    pub cmp: f64,
    pub rcp: f64,
}

impl Default for FpLatency {
    fn default() -> Self {
        FpLatency { add: 2.0, mul: 2.0, cmp: 1.0, rcp: 16.0 }
    }
}

/// A datapath operation: its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    Add,
    Mul,
    Cmp,
    Rcp,
}

/// One operation and the operations whose results it takes (earlier indices; inputs that come
/// from registers are not listed).
pub struct Op {
    pub unit: Unit,
    pub inputs: &'static [usize],
}

const fn op(unit: Unit, inputs: &'static [usize]) -> Op {
    Op { unit, inputs }
}

use Unit::{Add, Cmp, Mul, Rcp};

/// The slab test of one box: per axis t0 = (lo − o)·inv and t1 = (hi − o)·inv, their min and
/// max; near = max(x, y, z, tmin), far = min(x, y, z, tmax); hit when near ≤ far.
pub const RAY_AABB: &[Op] = &[
    // x: 0..6
    op(Add, &[]),
    op(Mul, &[0]),
    op(Add, &[]),
    op(Mul, &[2]),
    op(Cmp, &[1, 3]),
    op(Cmp, &[1, 3]),
    // y: 6..12
    op(Add, &[]),
    op(Mul, &[6]),
    op(Add, &[]),
    op(Mul, &[8]),
    op(Cmp, &[7, 9]),
    op(Cmp, &[7, 9]),
    // z: 12..18
    op(Add, &[]),
    op(Mul, &[12]),
    op(Add, &[]),
    op(Mul, &[14]),
    op(Cmp, &[13, 15]),
    op(Cmp, &[13, 15]),
    // near: max(max(max(x, y), z), tmin): 18..21; far: min(min(min(x, y), z), tmax): 21..24
    op(Cmp, &[4, 10]),
    op(Cmp, &[18, 16]),
    op(Cmp, &[19]),
    op(Cmp, &[5, 11]),
    op(Cmp, &[21, 17]),
    op(Cmp, &[22]),
    // near <= far
    op(Cmp, &[20, 23]),
];

/// Wald's test: the plane (denominator, numerator), t by the reciprocal, the hit point's two
/// coordinates in the projection plane, β and γ, and the range tests.
pub const RAY_TRIANGLE: &[Op] = &[
    // denom = d[k] + n_u·d[u] + n_v·d[v]: 0..4
    op(Mul, &[]),
    op(Mul, &[]),
    op(Add, &[0]),
    op(Add, &[2, 1]),
    // numer = n_d − o[k] − n_u·o[u] − n_v·o[v]: 4..9
    op(Mul, &[]),
    op(Mul, &[]),
    op(Add, &[]),
    op(Add, &[6, 4]),
    op(Add, &[7, 5]),
    // t = numer · (1 / denom); tmin < t < tmax (one comparator pair as one test): 9..12
    op(Rcp, &[3]),
    op(Mul, &[8, 9]),
    op(Cmp, &[10]),
    // hu = o[u] + t·d[u], hv = o[v] + t·d[v]: 12..16
    op(Mul, &[10]),
    op(Add, &[12]),
    op(Mul, &[10]),
    op(Add, &[14]),
    // β = hu·b_nu + hv·b_nv + b_d, γ likewise: 16..22, 22..28
    op(Mul, &[13]),
    op(Mul, &[15]),
    op(Add, &[16, 17]),
    op(Add, &[18]),
    op(Cmp, &[19]),
    op(Mul, &[13]),
    op(Mul, &[15]),
    op(Add, &[21, 22]),
    op(Add, &[23]),
    op(Cmp, &[24]),
    // β + γ ≤ 1
    op(Add, &[19, 24]),
    op(Cmp, &[26]),
];

/// Operations per unit: (adds, multiplies, compares, reciprocals).
pub fn counts(ops: &[Op]) -> (u32, u32, u32, u32) {
    let n = |u| ops.iter().filter(|o| o.unit == u).count() as u32;
    (n(Add), n(Mul), n(Cmp), n(Rcp))
}

/// The critical path of `ops` in cycles.
pub fn depth(ops: &[Op], lat: &FpLatency) -> f64 {
    let mut done = vec![0.0f64; ops.len()];
    for (i, o) in ops.iter().enumerate() {
        let ready = o.inputs.iter().map(|&j| done[j]).fold(0.0, f64::max);
        let l = match o.unit {
            Add => lat.add,
            Mul => lat.mul,
            Cmp => lat.cmp,
            Rcp => lat.rcp,
        };
        done[i] = ready + l;
    }
    done.into_iter().fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_graphs_take_their_inputs_from_earlier_operations() {
        for g in [RAY_AABB, RAY_TRIANGLE] {
            for (i, o) in g.iter().enumerate() {
                assert!(o.inputs.iter().all(|&j| j < i), "operation {i}");
            }
        }
    }

    /// The ray-AABB unit is §3.4's datapath exactly; the twin's Wald test has one adder more
    /// than the paper lists (the numerator's n_d − o[k]), off the critical path.
    #[test]
    fn the_datapaths_use_the_papers_units() {
        assert_eq!(counts(RAY_AABB), (6, 6, 13, 0));
        assert_eq!(counts(RAY_TRIANGLE), (12, 11, 4, 1));
    }

    /// By hand: slab ADD 2 + MUL 2, min/max 1, three more compares to near or far 3, near ≤ far
    /// 1: 9. Wald: denominator MUL 2 + ADD 2 + ADD 2, reciprocal 16, t MUL 2 (24), hu ADD 2 +
    /// MUL 2 (28), β MUL 2 + ADD 2 + ADD 2 (34), β + γ ADD 2, compare 1: 37.
    #[test]
    fn the_depths_are_the_critical_paths() {
        let lat = FpLatency::default();
        assert_eq!(depth(RAY_AABB, &lat), 9.0);
        assert_eq!(depth(RAY_TRIANGLE, &lat), 37.0);
        // A slower reciprocal is on Wald's critical path, not on the slab test's.
        let slow = FpLatency { rcp: 32.0, ..lat };
        assert_eq!((depth(RAY_AABB, &slow), depth(RAY_TRIANGLE, &slow)), (9.0, 53.0));
    }
}
