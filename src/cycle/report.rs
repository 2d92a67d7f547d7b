//! What the cycle-level simulation reports: cycles, each pipeline's busy cycles and its idle
//! cycles by cause, and the caches' counters as the simulation saw them in cycle order.
//!
//! Every cycle of every TRV pipeline is counted once: busy (it issued a ray-box test) or one
//! of the causes of [`TrvStalls`], so `trv_busy + trv_stalls.total() = cycles × trv_pipes`; the
//! same holds for the IST pipelines.

use crate::golden::cache::CacheStats;

/// Why a TRV pipeline issued no test in a cycle. An idle cycle is charged to the longest wait
/// among its TRV unit's rays (memory, then an L2 bank's queue, then the L2's latency, then the
/// IST, then the TRV pipeline's own depth); with no ray at all, to `dispatch`; once the ray
/// dispatcher has no ray left for the TRV unit, every idle cycle is `drain`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TrvStalls {
    /// The cycle's ray missed the L1 (or hit a block on its way): its test waits in the ray
    /// accumulation buffer and the pipeline issued nothing.
    pub l1_miss: u64,
    /// Every ray waits for a block from memory.
    pub memory: u64,
    /// The rays wait in an L2 bank's queue behind other requests (bank conflicts).
    pub bank: u64,
    /// The rays wait for the L2's latency.
    pub l2: u64,
    /// The rays are in the IST: its queue, its pipeline or its misses.
    pub ist: u64,
    /// The rays are all in the TRV pipeline: too few to cover its depth.
    pub pipeline: u64,
    /// The TRV unit has no ray while the dispatcher still has rays (it deals one a cycle).
    pub dispatch: u64,
    /// The dispatcher has no ray left for the TRV unit: the wave's tail.
    pub drain: u64,
}

impl TrvStalls {
    pub fn total(&self) -> u64 {
        self.l1_miss + self.memory + self.bank + self.l2 + self.ist + self.pipeline + self.dispatch + self.drain
    }

    pub fn add(&mut self, o: &TrvStalls) {
        self.l1_miss += o.l1_miss;
        self.memory += o.memory;
        self.bank += o.bank;
        self.l2 += o.l2;
        self.ist += o.ist;
        self.pipeline += o.pipeline;
        self.dispatch += o.dispatch;
        self.drain += o.drain;
    }

    /// The causes and their counts, in the order above.
    pub fn named(&self) -> [(&'static str, u64); 8] {
        [
            ("l1 miss", self.l1_miss),
            ("memory", self.memory),
            ("bank", self.bank),
            ("l2", self.l2),
            ("ist", self.ist),
            ("pipeline", self.pipeline),
            ("dispatch", self.dispatch),
            ("drain", self.drain),
        ]
    }
}

/// Why an IST pipeline issued no test in a cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IstStalls {
    /// The cycle's ray missed the IST L1 (or hit a block on its way).
    pub l1_miss: u64,
    /// No ray asked for the IST while some wait for their triangles from memory.
    pub memory: u64,
    /// No ray asked for the IST.
    pub idle: u64,
    /// The dispatcher has no ray left for the unit.
    pub drain: u64,
}

impl IstStalls {
    pub fn total(&self) -> u64 {
        self.l1_miss + self.memory + self.idle + self.drain
    }

    pub fn add(&mut self, o: &IstStalls) {
        self.l1_miss += o.l1_miss;
        self.memory += o.memory;
        self.idle += o.idle;
        self.drain += o.drain;
    }
}

/// The caches' counters of one simulation (or of one wave's rays in it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CycleCaches {
    pub trv_l1: CacheStats,
    /// L1 hits that were cache-data reuse (in `trv_l1.hits`).
    pub reuse_hits: u64,
    /// L1 hits on a block on its way (in `trv_l1.hits`): the ray waits for it with the others.
    pub l1_in_flight: u64,
    pub trv_l2: CacheStats,
    pub l2_in_flight: u64,
    pub ist_l1: CacheStats,
    pub ist_in_flight: u64,
}

impl CycleCaches {
    pub fn add(&mut self, o: &CycleCaches) {
        self.trv_l1.add(&o.trv_l1);
        self.trv_l2.add(&o.trv_l2);
        self.ist_l1.add(&o.ist_l1);
        self.reuse_hits += o.reuse_hits;
        self.l1_in_flight += o.l1_in_flight;
        self.l2_in_flight += o.l2_in_flight;
        self.ist_in_flight += o.ist_in_flight;
    }
}

/// One simulation: of a wave, or of a frame's rays mixed (`SecondaryOrder::Mixed`), on every
/// unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CycleReport {
    /// Cycles from the first ray's dispatch to the last ray's return.
    pub cycles: u64,
    pub rays: u64,
    pub trv_steps: u64,
    pub ist_steps: u64,
    /// The pipelines simulated.
    pub trv_pipes: u64,
    pub ist_pipes: u64,
    pub trv_busy: u64,
    pub ist_busy: u64,
    pub trv_stalls: TrvStalls,
    pub ist_stalls: IstStalls,
    pub caches: CycleCaches,
    /// L2 requests that found their bank busy, and the cycles L2 requests waited for their bank.
    pub bank_conflicts: u64,
    pub bank_wait_cycles: u64,
    /// Blocks read from memory, and the cycles requests waited for a busy channel.
    pub memory_blocks: u64,
    pub channel_wait_cycles: f64,
}

impl CycleReport {
    /// Busy TRV pipeline cycles over all: in [0, 1].
    pub fn trv_utilisation(&self) -> f64 {
        self.trv_busy as f64 / (self.cycles * self.trv_pipes).max(1) as f64
    }

    pub fn ist_utilisation(&self) -> f64 {
        self.ist_busy as f64 / (self.cycles * self.ist_pipes).max(1) as f64
    }

    /// Units that run side by side: the slowest sets the cycles, and the others' pipelines idle
    /// to its end (charged as drain).
    pub fn parallel(reports: &[CycleReport]) -> CycleReport {
        let cycles = reports.iter().map(|r| r.cycles).max().unwrap_or(0);
        let mut t = CycleReport { cycles, ..Default::default() };
        for r in reports {
            let pad = cycles - r.cycles;
            t.add_counts(r);
            t.trv_pipes += r.trv_pipes;
            t.ist_pipes += r.ist_pipes;
            t.trv_stalls.drain += pad * r.trv_pipes;
            t.ist_stalls.drain += pad * r.ist_pipes;
        }
        t
    }

    /// Waves one after another on the same units.
    pub fn serial(reports: &[CycleReport]) -> CycleReport {
        let mut t = CycleReport::default();
        for r in reports {
            t.cycles += r.cycles;
            t.add_counts(r);
            t.trv_pipes = t.trv_pipes.max(r.trv_pipes);
            t.ist_pipes = t.ist_pipes.max(r.ist_pipes);
        }
        t
    }

    fn add_counts(&mut self, r: &CycleReport) {
        self.rays += r.rays;
        self.trv_steps += r.trv_steps;
        self.ist_steps += r.ist_steps;
        self.trv_busy += r.trv_busy;
        self.ist_busy += r.ist_busy;
        self.trv_stalls.add(&r.trv_stalls);
        self.ist_stalls.add(&r.ist_stalls);
        self.caches.add(&r.caches);
        self.bank_conflicts += r.bank_conflicts;
        self.bank_wait_cycles += r.bank_wait_cycles;
        self.memory_blocks += r.memory_blocks;
        self.channel_wait_cycles += r.channel_wait_cycles;
    }
}
