//! Estimated hardware performance (paper §4.2–§4.4): the HART configuration as a settings file
//! ([`Hw`], `hw/hart.toml`), and an analytical timing model ([`timing`]) that turns the
//! emulator's counters into cycles per frame by unit, utilisation, the bottleneck, memory
//! traffic and frames per second. [`workloads`] makes the static-scene rays of Table 6.

pub mod area;
pub mod datapath;
pub mod refit_cache;
pub mod timing;
pub mod workloads;

use crate::golden::cache::CacheConfig;
use crate::golden::raygen::RayOrder;
use crate::golden::unit::{Dispatch, UnitConfig};
use serde::{Deserialize, Serialize};

/// When a frame's secondary rays enter the units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SecondaryOrder {
    /// Whole waves, one ray type after another (primary rays, their shadow rays, the first
    /// reflection, …).
    #[default]
    Waves,
    /// A ray's children join its unit's queue when it returns, ahead of the rays not yet dealt.
    Mixed,
}

crate::named_enum!(SecondaryOrder { Waves => "waves", Mixed => "mixed" });

/// How the units' memory channels are simulated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MemorySharing {
    /// Each unit gets `channels / units` of the bandwidth as a channel of its own, so the units
    /// run on parallel threads: an approximation whose error `docs/results.md` measures.
    #[default]
    Split,
    /// Every unit's requests on the same channels, the units simulated in lock step.
    Shared,
}

crate::named_enum!(MemorySharing { Split => "split", Shared => "shared" });

/// The paper's configuration, compiled in; `hw/hart.toml` is the same text.
pub const HART_TOML: &str = include_str!("../../hw/hart.toml");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hw {
    pub clock_mhz: f64,
    pub tni: TniHw,
    pub caches: CachesHw,
    pub memory: MemoryHw,
    pub gtu: GtuHw,
}

/// The emulated caches (DESIGN §6): what the emulator is run with to produce the counters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CachesHw {
    pub trv_l1: CacheConfig,
    pub trv_l2: CacheConfig,
    pub ist_l1: CacheConfig,
    pub l2_banks: u32,
    /// The cache-data reuse scheme of §3.5.
    pub reuse: bool,
    /// The caches keep their contents from one wave of a frame to the next.
    pub warm: bool,
}

impl Default for CachesHw {
    fn default() -> Self {
        let u = UnitConfig::default();
        CachesHw {
            trv_l1: u.trv_l1,
            trv_l2: u.trv_l2,
            ist_l1: u.ist_l1,
            l2_banks: u.l2_banks,
            reuse: u.reuse,
            warm: u.warm_caches,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TniHw {
    pub units: u32,
    pub trv_per_unit: u32,
    /// Ray slots (short stacks) per TRV pipeline.
    pub slots_per_trv: u32,
    pub ist_per_unit: u32,
    /// Rays a TRV pipeline's ray accumulation buffer holds: the rays in flight of the timing
    /// model's latency bound.
    pub accumulation_buffer: u32,
    /// The ray accumulation buffers: a ray waiting for a block from memory waits in its TRV's
    /// buffer while the other slots go on. Off, a miss stalls the TRV pipeline.
    pub accumulation: bool,
    /// Rounds a ray waits beyond its next for a block from memory, when given; derived from the
    /// latencies when not (the default, [`Hw::memory_rounds`]). 0 serves every access within its
    /// round: the emulated units' fastest setting, for the statistics only (the timing model
    /// keeps the latencies).
    pub memory_rounds: Option<u32>,
    /// The floating-point units' latencies, from which the pipeline depths are derived.
    pub fp: datapath::FpLatency,
    /// The pipelines' depths in cycles when given; derived from the datapaths (`datapath`) when
    /// not (the default).
    pub trv_pipeline_cycles: Option<f64>,
    pub ist_pipeline_cycles: Option<f64>,
    pub l1_latency: f64,
    pub l2_latency: f64,
    pub l2_conflict_cycles: f64,
    pub memory_channels: u32,
    /// The order primary rays are issued in: `scanline`, `tiles` or `morton` (`RayOrder`).
    pub ray_order: String,
    /// The tile side for `tiles` and `morton`.
    pub ray_tile: u32,
    /// How each unit's ray dispatcher fills its free slots: `slot_order`, `trv_groups` or
    /// `first_free` (`golden::dispatch::Dispatch`).
    pub dispatch: String,
    /// TRV pipeline passes per inner node: 2 (Fig. 6's LCHD and RCHD) or 1 (both children).
    pub node_passes: u32,
    /// The IST requests of a unit's TRV units queue to its `ist_per_unit` IST units, which take
    /// `ist_per_unit × slots_per_trv` a round; off, every request is granted.
    pub ist_queue: bool,
    /// Rays the ray dispatcher hands out per cycle (the cycle-level simulation, `crate::cycle`).
    pub rd_rays_per_cycle: u32,
    /// When a frame's secondary rays enter the units in the cycle-level simulation: `waves` or
    /// `mixed` ([`SecondaryOrder`]).
    pub secondary_order: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MemoryHw {
    pub channel_gb_per_s: f64,
    pub latency_ns: f64,
    /// How the cycle-level simulation models the T&I channels: `split` or `shared`
    /// ([`MemorySharing`]).
    pub sharing: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GtuHw {
    pub units: u32,
    pub tris_per_cycle: f64,
    pub refit_nodes_per_cycle: f64,
    pub refit_level_cycles: f64,
    pub refit_block_bytes: u32,
    /// Each BV refit unit's cache: size and associativity (the block is `refit_block_bytes`).
    pub refit_cache_bytes: u32,
    pub refit_cache_ways: u32,
    pub memory_channels: u32,
}

impl TniHw {
    /// The TRV pipeline's depth: given, or the ray-AABB datapath's critical path.
    pub fn trv_pipeline(&self) -> f64 {
        self.trv_pipeline_cycles.unwrap_or_else(|| datapath::depth(datapath::RAY_AABB, &self.fp))
    }

    /// The IST pipeline's depth: given, or the ray-triangle datapath's critical path.
    pub fn ist_pipeline(&self) -> f64 {
        self.ist_pipeline_cycles.unwrap_or_else(|| datapath::depth(datapath::RAY_TRIANGLE, &self.fp))
    }
}

impl Default for TniHw {
    fn default() -> Self {
        TniHw {
            units: 6,
            trv_per_unit: 16,
            slots_per_trv: 32,
            ist_per_unit: 1,
            accumulation_buffer: 32,
            accumulation: true,
            memory_rounds: None,
            fp: datapath::FpLatency::default(),
            trv_pipeline_cycles: None,
            ist_pipeline_cycles: None,
            l1_latency: 1.0,
            l2_latency: 3.0,
            l2_conflict_cycles: 4.0,
            memory_channels: 6,
            ray_order: "scanline".into(),
            ray_tile: 16,
            dispatch: "slot_order".into(),
            node_passes: 2,
            ist_queue: true,
            rd_rays_per_cycle: 1,
            secondary_order: "waves".into(),
        }
    }
}

impl Default for MemoryHw {
    fn default() -> Self {
        MemoryHw { channel_gb_per_s: 8.0, latency_ns: 100.0, sharing: "split".into() }
    }
}

impl Default for GtuHw {
    fn default() -> Self {
        GtuHw {
            units: 4,
            tris_per_cycle: 0.5,
            refit_nodes_per_cycle: 1.0,
            refit_level_cycles: 24.0,
            refit_block_bytes: 256,
            refit_cache_bytes: 8192,
            refit_cache_ways: 2,
            memory_channels: 2,
        }
    }
}

impl Default for Hw {
    fn default() -> Self {
        Hw {
            clock_mhz: 500.0,
            tni: TniHw::default(),
            caches: CachesHw::default(),
            memory: MemoryHw::default(),
            gtu: GtuHw::default(),
        }
    }
}

impl Hw {
    /// Parses a settings file; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Hw, String> {
        let hw: Hw = toml::from_str(text).map_err(|e| format!("{origin}: {e}"))?;
        hw.validate().map_err(|e| format!("{origin}: {e}"))?;
        Ok(hw)
    }

    pub fn load(path: &str) -> Result<Hw, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: cannot read: {e}"))?;
        Self::parse(&text, path)
    }

    /// Every count at least 1, every rate and latency positive and finite.
    pub fn validate(&self) -> Result<(), String> {
        let counts = [
            ("tni.units", self.tni.units),
            ("tni.trv_per_unit", self.tni.trv_per_unit),
            ("tni.ist_per_unit", self.tni.ist_per_unit),
            ("tni.accumulation_buffer", self.tni.accumulation_buffer),
            ("tni.memory_channels", self.tni.memory_channels),
            ("tni.rd_rays_per_cycle", self.tni.rd_rays_per_cycle),
            ("gtu.units", self.gtu.units),
            ("gtu.memory_channels", self.gtu.memory_channels),
            ("gtu.refit_block_bytes", self.gtu.refit_block_bytes),
            ("gtu.refit_cache_ways", self.gtu.refit_cache_ways),
        ];
        for (name, v) in counts {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        RayOrder::named(&self.tni.ray_order, self.tni.ray_tile).map_err(|e| format!("tni.{e}"))?;
        Dispatch::parse(&self.tni.dispatch).map_err(|e| format!("tni.{e}"))?;
        self.tni.secondary_order.parse::<SecondaryOrder>().map_err(|e| format!("tni.secondary_order: {e}"))?;
        self.memory.sharing.parse::<MemorySharing>().map_err(|e| format!("memory.sharing: {e}"))?;
        self.refit_cache().validate("gtu refit cache")?;
        if !(1..=2).contains(&self.tni.node_passes) {
            return Err(format!("tni.node_passes = {}: 1 or 2", self.tni.node_passes));
        }
        let rates = [
            ("clock_mhz", self.clock_mhz),
            ("tni.trv_pipeline_cycles", self.tni.trv_pipeline()),
            ("tni.ist_pipeline_cycles", self.tni.ist_pipeline()),
            ("tni.fp.add", self.tni.fp.add),
            ("tni.fp.mul", self.tni.fp.mul),
            ("tni.fp.cmp", self.tni.fp.cmp),
            ("tni.fp.rcp", self.tni.fp.rcp),
            ("tni.l1_latency", self.tni.l1_latency),
            ("tni.l2_latency", self.tni.l2_latency),
            ("memory.channel_gb_per_s", self.memory.channel_gb_per_s),
            ("memory.latency_ns", self.memory.latency_ns),
            ("gtu.tris_per_cycle", self.gtu.tris_per_cycle),
            ("gtu.refit_nodes_per_cycle", self.gtu.refit_nodes_per_cycle),
        ];
        for (name, v) in rates {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be positive"));
            }
        }
        if !(self.tni.l2_conflict_cycles >= 0.0 && self.gtu.refit_level_cycles >= 0.0) {
            return Err("tni.l2_conflict_cycles and gtu.refit_level_cycles must not be negative".into());
        }
        if self.tni.memory_rounds.is_some_and(|n| n > 1000) {
            return Err(format!("tni.memory_rounds = {}: at most 1000", self.tni.memory_rounds.unwrap_or(0)));
        }
        if self.tni.accumulation && self.tni.accumulation_buffer < self.tni.slots_per_trv {
            return Err(format!(
                "tni.accumulation_buffer = {} is smaller than tni.slots_per_trv = {}: a buffer that can fill is not emulated",
                self.tni.accumulation_buffer, self.tni.slots_per_trv
            ));
        }
        self.unit_config().validate()
    }

    /// Rounds a ray waits beyond its next one for a block from memory: given, or from the
    /// latencies: its pass issues, the TRV pipeline, the L1, the L2 and memory answer, and its
    /// next turn comes `slots_per_trv` cycles (a round) after each pass.
    pub fn memory_rounds(&self) -> u32 {
        let t = &self.tni;
        if let Some(n) = t.memory_rounds {
            return n;
        }
        let cycles = t.trv_pipeline() + t.l1_latency + t.l2_latency + self.memory_latency_cycles();
        ((cycles / t.slots_per_trv as f64).ceil() as u32).saturating_sub(1)
    }

    /// The emulated units this hardware has: what the counters are produced with.
    pub fn unit_config(&self) -> UnitConfig {
        UnitConfig {
            units: self.tni.units,
            trv_units: self.tni.trv_per_unit,
            slots: self.tni.slots_per_trv,
            trv_l1: self.caches.trv_l1,
            trv_l2: self.caches.trv_l2,
            ist_l1: self.caches.ist_l1,
            l2_banks: self.caches.l2_banks,
            reuse: self.caches.reuse,
            // `parse` checked the name.
            order: RayOrder::named(&self.tni.ray_order, self.tni.ray_tile).unwrap_or_default(),
            two_pass: self.tni.node_passes == 2,
            // A round is `slots_per_trv` cycles of each TRV pipeline (one pass per slot), in
            // which an IST pipeline issues as many tests.
            ist_per_round: if self.tni.ist_queue { self.tni.ist_per_unit * self.tni.slots_per_trv } else { 0 },
            memory_rounds: self.memory_rounds(),
            accumulate: self.tni.accumulation,
            classify_misses: false,
            warm_caches: self.caches.warm,
            dispatch: Dispatch::parse(&self.tni.dispatch).unwrap_or_default(),
            ..UnitConfig::default()
        }
    }

    /// One BV refit unit's cache.
    pub fn refit_cache(&self) -> crate::golden::cache::CacheConfig {
        crate::golden::cache::CacheConfig {
            size_bytes: self.gtu.refit_cache_bytes,
            ways: self.gtu.refit_cache_ways,
            block_bytes: self.gtu.refit_block_bytes,
        }
    }

    /// Bytes one memory channel moves per clock cycle.
    pub fn bytes_per_cycle_per_channel(&self) -> f64 {
        self.memory.channel_gb_per_s * 1e9 / (self.clock_mhz * 1e6)
    }

    /// Memory latency in clock cycles.
    pub fn memory_latency_cycles(&self) -> f64 {
        self.memory.latency_ns * 1e-9 * self.clock_mhz * 1e6
    }
}
