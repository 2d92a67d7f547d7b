//! A cycle-level simulation of the T&I units and their memory (paper §3.4–§3.5, §4.2): frame
//! rates, utilisation and stalls simulated rather than bounded (`model::timing` bounds them).
//!
//! The rays take the golden unit's paths through the tree (`golden::tni::RayState`, so every
//! ray ends with the golden model's hit and counters); which accesses hit and when each ray
//! makes its next pass is simulated a cycle at a time ([`unit`]): the ray dispatcher, 16 TRV
//! pipelines of one ray-box test a cycle with their ray accumulation buffers and L1s, the
//! cache-data reuse scheme, the L2's banks with their queues, the IST pipeline with its queue
//! and its L1, and the memory channels ([`memory`]). What is sourced and what is assumed is in
//! `hw/hart.toml`, where each number is set.
//!
//! Two orders for the secondary rays ([`SecondaryOrder`]): whole waves one ray type after
//! another (the order `emulate` keeps: a wave starts when the last one has ended), or mixed, as
//! the paper's system runs: a ray's shadow and reflection rays join the unit's queue when it
//! returns (the shaders "provide sufficient computing power for ray generation and shading",
//! §4.2, taken as no delay), so ray types share the unit.

pub mod memory;
pub mod report;
pub mod unit;

use crate::golden::tni::{RayStats, TniConfig, Tree};
use crate::golden::unit::UnitConfig;
use crate::golden::{Hit, Ray, RayKind};
use crate::model::Hw;
use memory::Channels;
pub use report::{CycleCaches, CycleReport, IstStalls, TrvStalls};
use unit::{UnitCachesState, UnitSim};

/// The simulation's settings in the hardware file.
pub use crate::model::{MemorySharing, SecondaryOrder};

/// The simulated hardware: the emulated units' configuration and the latencies in cycles.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CycleConfig {
    pub unit: UnitConfig,
    pub trv_pipeline: u32,
    pub ist_pipeline: u32,
    pub l1_latency: u32,
    pub l2_latency: u32,
    pub memory_latency: u32,
    pub channels: u32,
    pub channel_bytes_per_cycle: f64,
    /// IST pipelines per unit; 0: one per TRV unit (`ist_queue = false`).
    pub ist_pipes: u32,
    pub rd_rays_per_cycle: u32,
    pub memory: MemorySharing,
    pub order: SecondaryOrder,
}

impl CycleConfig {
    /// The hardware file's units, the latencies rounded up to whole cycles.
    pub fn of(hw: &Hw) -> CycleConfig {
        let t = &hw.tni;
        let cycles = |x: f64| x.ceil().max(0.0) as u32;
        CycleConfig {
            unit: hw.unit_config(),
            trv_pipeline: cycles(t.trv_pipeline()),
            ist_pipeline: cycles(t.ist_pipeline()),
            l1_latency: cycles(t.l1_latency),
            l2_latency: cycles(t.l2_latency),
            memory_latency: cycles(hw.memory_latency_cycles()),
            channels: t.memory_channels,
            channel_bytes_per_cycle: hw.bytes_per_cycle_per_channel(),
            ist_pipes: if t.ist_queue { t.ist_per_unit } else { 0 },
            rd_rays_per_cycle: t.rd_rays_per_cycle,
            memory: hw.memory.sharing.parse().unwrap_or_default(),
            order: t.secondary_order.parse().unwrap_or_default(),
        }
    }

    fn channels_of(&self, unit_count: u32) -> Channels {
        let (block, lat) = (self.unit.trv_l1.block_bytes, self.memory_latency as u64);
        match self.memory {
            MemorySharing::Split => {
                Channels::split(self.channels, unit_count, self.channel_bytes_per_cycle, block, lat)
            }
            MemorySharing::Shared => Channels::shared(self.channels, self.channel_bytes_per_cycle, block, lat),
        }
    }
}

/// The rays a simulation runs: the first `roots` are dealt by the ray dispatcher from the
/// start (`golden::dispatch`'s sequences over them); the others enter when their parent
/// returns.
#[derive(Clone, Debug, Default)]
pub struct Workload {
    pub rays: Vec<Ray>,
    pub kinds: Vec<RayKind>,
    /// The wave each ray belongs to (an index into the frame's waves).
    pub wave: Vec<u16>,
    pub roots: u32,
    /// Ray r's children are `child_list[child_start[r]..child_start[r + 1]]`; empty when no ray
    /// has children.
    child_start: Vec<u32>,
    child_list: Vec<u32>,
    n_waves: usize,
}

impl Workload {
    /// One wave: every ray a root.
    pub fn wave(rays: &[Ray], kind: RayKind) -> Workload {
        Workload {
            rays: rays.to_vec(),
            kinds: vec![kind; rays.len()],
            wave: vec![0; rays.len()],
            roots: rays.len() as u32,
            n_waves: 1,
            ..Default::default()
        }
    }

    /// A frame's waves as one workload: the rays of the waves without a parent are the roots,
    /// in wave order; every other ray is its parent's child.
    pub fn mixed(waves: &[WaveRays]) -> Workload {
        let mut base = vec![0u32; waves.len()];
        let mut w = Workload { n_waves: waves.len(), ..Default::default() };
        let order: Vec<usize> = (0..waves.len())
            .filter(|&i| waves[i].parent.is_none())
            .chain((0..waves.len()).filter(|&i| waves[i].parent.is_some()))
            .collect();
        for &i in &order {
            base[i] = w.rays.len() as u32;
            w.rays.extend_from_slice(waves[i].rays);
            w.kinds.extend(std::iter::repeat_n(waves[i].kind, waves[i].rays.len()));
            w.wave.extend(std::iter::repeat_n(i as u16, waves[i].rays.len()));
            if waves[i].parent.is_none() {
                w.roots = w.rays.len() as u32;
            }
        }
        let mut count = vec![0u32; w.rays.len() + 1];
        let mut edges = Vec::new();
        for (i, wr) in waves.iter().enumerate() {
            if let Some((p, parents)) = &wr.parent {
                for (j, &pr) in parents.iter().enumerate() {
                    let (parent, child) = (base[*p] + pr, base[i] + j as u32);
                    count[parent as usize] += 1;
                    edges.push((parent, child));
                }
            }
        }
        let mut start = vec![0u32; w.rays.len() + 1];
        for r in 0..w.rays.len() {
            start[r + 1] = start[r] + count[r];
        }
        let mut fill = start.clone();
        w.child_list = vec![0; edges.len()];
        for (parent, child) in edges {
            w.child_list[fill[parent as usize] as usize] = child;
            fill[parent as usize] += 1;
        }
        w.child_start = start;
        w
    }

    pub fn waves(&self) -> usize {
        self.n_waves
    }

    /// The rays that enter when ray r returns.
    pub fn children(&self, r: u32) -> impl Iterator<Item = u32> + '_ {
        let range = if self.child_start.is_empty() {
            0..0
        } else {
            self.child_start[r as usize] as usize..self.child_start[r as usize + 1] as usize
        };
        self.child_list[range].iter().copied()
    }
}

/// A ray's hit and counters.
pub type RayResult = (Option<Hit>, RayStats);

/// One wave of a frame as the simulation takes it.
#[derive(Clone, Debug)]
pub struct WaveRays<'a> {
    pub kind: RayKind,
    pub rays: &'a [Ray],
    /// The wave its rays come from and, per ray, its parent's index in that wave; `None` for
    /// primary rays.
    pub parent: Option<(usize, Vec<u32>)>,
}

/// A simulation's outcome: each ray's hit and counters (in the workload's order), the report
/// over all units, each wave's rays' counters, and each unit's report.
#[derive(Clone, Debug, Default)]
pub struct Simulated {
    pub results: Vec<(Option<Hit>, RayStats)>,
    pub report: CycleReport,
    pub by_wave: Vec<CycleReport>,
    pub units: Vec<CycleReport>,
}

/// Simulates `work` on the units of `cfg`, their caches empty or as `prior` holds them (one per
/// unit). Returns the outcome and the caches as the simulation left them.
pub fn simulate(
    work: &Workload,
    tree: &Tree,
    tni: &TniConfig,
    cfg: &CycleConfig,
    prior: Vec<Option<UnitCachesState>>,
) -> (Simulated, Vec<UnitCachesState>) {
    use rayon::prelude::*;
    let n = cfg.unit.units;
    let mut prior = prior;
    prior.resize_with(n as usize, || None);
    let mut sims: Vec<UnitSim> =
        prior.into_iter().enumerate().map(|(u, p)| UnitSim::new(u as u32, cfg, work, tree, tni, p)).collect();
    match cfg.memory {
        MemorySharing::Split => sims.par_iter_mut().for_each(|s| {
            let mut ch = cfg.channels_of(n);
            while let Some(t) = s.next_cycle() {
                s.run_cycle(t, &mut ch);
            }
            s.report.memory_blocks = ch.blocks;
            s.report.channel_wait_cycles = ch.queue_cycles;
        }),
        MemorySharing::Shared => {
            let mut ch = cfg.channels_of(n);
            while let Some(t) = sims.iter().filter_map(UnitSim::next_cycle).min() {
                for s in sims.iter_mut().filter(|s| s.next_cycle() == Some(t)) {
                    s.run_cycle(t, &mut ch);
                }
            }
            // The channels' totals, once, on the first unit.
            sims[0].report.memory_blocks = ch.blocks;
            sims[0].report.channel_wait_cycles = ch.queue_cycles;
        }
    }
    let mut out = Simulated { results: vec![(None, RayStats::default()); work.rays.len()], ..Default::default() };
    let mut by_wave = vec![CycleReport::default(); work.waves()];
    let mut caches = Vec::with_capacity(sims.len());
    for s in sims {
        for (r, h, st) in &s.results {
            out.results[*r as usize] = (*h, *st);
        }
        for (a, b) in by_wave.iter_mut().zip(&s.by_wave) {
            *a = CycleReport::serial(&[*a, *b]);
        }
        out.units.push(s.report);
        caches.push(s.into_caches());
    }
    out.report = CycleReport::parallel(&out.units);
    out.by_wave = by_wave;
    (out, caches)
}

/// A frame's simulation: each wave's report (with the mixed order, each wave's rays' counters,
/// its cycles those of the frame) and the frame's.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FrameCycles {
    pub order: SecondaryOrder,
    pub waves: Vec<CycleReport>,
    pub total: CycleReport,
}

/// Simulates a frame's waves in `cfg.order`: hits and counters of every wave's rays, in order,
/// and the frame's cycles.
pub fn frame(
    waves: &[WaveRays],
    tree: &Tree,
    tni: &TniConfig,
    cfg: &CycleConfig,
) -> (Vec<Vec<RayResult>>, FrameCycles) {
    match cfg.order {
        SecondaryOrder::Waves => {
            let mut caches: Vec<Option<UnitCachesState>> = Vec::new();
            let (mut hits, mut reports) = (Vec::new(), Vec::new());
            for w in waves {
                let (sim, left) = simulate(&Workload::wave(w.rays, w.kind), tree, tni, cfg, caches);
                caches = if cfg.unit.warm_caches { left.into_iter().map(Some).collect() } else { Vec::new() };
                hits.push(sim.results);
                reports.push(sim.report);
            }
            let total = CycleReport::serial(&reports);
            (hits, FrameCycles { order: cfg.order, waves: reports, total })
        }
        SecondaryOrder::Mixed => {
            let work = Workload::mixed(waves);
            let (sim, _) = simulate(&work, tree, tni, cfg, Vec::new());
            let mut hits: Vec<Vec<_>> = waves.iter().map(|w| Vec::with_capacity(w.rays.len())).collect();
            for (r, res) in sim.results.into_iter().enumerate() {
                hits[work.wave[r] as usize].push(res);
            }
            let waves = sim
                .by_wave
                .into_iter()
                .map(|mut w| {
                    w.cycles = sim.report.cycles;
                    w.trv_pipes = sim.report.trv_pipes;
                    w.ist_pipes = sim.report.ist_pipes;
                    w
                })
                .collect();
            (hits, FrameCycles { order: cfg.order, waves, total: sim.report })
        }
    }
}

/// A frame's rate from the simulated T&I cycles and the GTU's bound (`model::timing::gtu`: the
/// GTU is not simulated cycle by cycle); with triple buffering the two overlap, so the frame
/// takes the larger.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct CycleEstimate {
    pub tni_cycles: u64,
    pub gtu_cycles: f64,
    pub fps: f64,
    pub bottleneck: &'static str,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    pub l1_hit_rate: f64,
    pub l2_hit_rate: f64,
    pub ist_hit_rate: f64,
    /// Each cause's share of the TRV pipelines' cycles.
    pub trv_stalls: TrvStalls,
}

pub fn estimate(hw: &Hw, f: &FrameCycles, g: &crate::model::timing::GtuCounters) -> CycleEstimate {
    let (gc, gm, _) = crate::model::timing::gtu(hw, g);
    let gtu_cycles = gc.max(gm);
    let t = &f.total;
    let frame_cycles = (t.cycles as f64).max(gtu_cycles).max(1.0);
    CycleEstimate {
        tni_cycles: t.cycles,
        gtu_cycles,
        fps: hw.clock_mhz * 1e6 / frame_cycles,
        bottleneck: if gtu_cycles > t.cycles as f64 { "gtu" } else { "t&i" },
        trv_utilisation: t.trv_utilisation(),
        ist_utilisation: t.ist_utilisation(),
        l1_hit_rate: t.caches.trv_l1.hit_rate(),
        l2_hit_rate: t.caches.trv_l2.hit_rate(),
        ist_hit_rate: t.caches.ist_l1.hit_rate(),
        trv_stalls: t.trv_stalls,
    }
}
