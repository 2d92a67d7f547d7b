//! The `hart render --stats` file (DESIGN §9) as serde types: one [`StatsFile`] of a run's
//! settings, one [`FrameStats`] per frame and a [`StatsSummary`]. Its JSON Schema is
//! `docs/stats.schema.json`; `tests/stats_schema.rs` validates real output against it.
//! Rates are fractions in [0, 1], times in milliseconds; a counter that was not counted (the
//! `fast` kernel without counters, the caches without `emulate`) is `null`.

use super::KernelKind;
use super::{FrameImage, GtuStats, WaveKind, WaveReport};
use crate::frame::{FramePlan, Rebuild};
use crate::golden::raygen::Offset;
use crate::golden::shade::Skips;
use crate::golden::Ist;
use serde::{Deserialize, Serialize};

/// The whole file, borrowed from the render loop (which writes it after every frame).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct StatsFile<'a> {
    pub config: &'a StatsConfig,
    pub frames: &'a [FrameStats],
    pub summary: &'a StatsSummary,
}

/// The settings of the run, as given (enums by their command-line names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatsConfig {
    pub scene: String,
    pub triangles: usize,
    pub frames: u32,
    pub fps: f32,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub kt_ki: f32,
    pub prim_aabb: bool,
    pub stack: usize,
    pub ist: Ist,
    pub offset: Offset,
    pub rebuild: Rebuild,
    pub rebuild_ratio: f64,
    pub kernel: KernelKind,
    pub backend: String,
    pub force_reflection: bool,
    pub units: u32,
}

/// One frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameStats {
    pub frame: u32,
    pub time_s: f32,
    pub rays: u64,
    pub primary_rays: u64,
    pub shadow_rays: u64,
    pub reflection_rays: u64,
    pub trv_steps_per_ray: Option<f64>,
    pub ist_steps_per_ray: Option<f64>,
    pub l1_hit_rate: Option<f64>,
    pub l2_hit_rate: Option<f64>,
    pub ist_hit_rate: Option<f64>,
    pub reuse_hits: Option<u64>,
    pub l2_bank_conflicts: Option<u64>,
    pub memory_bytes: Option<u64>,
    pub bvh_age_frames: u32,
    pub bvh_nodes: usize,
    pub bvh_levels: usize,
    pub rebuilt: bool,
    pub rebuild_scheduled: bool,
    /// The refitted tree's SAH cost over its cost at build time, where the policy computes it.
    pub sah_ratio: Option<f64>,
    pub messages: Vec<String>,
    pub rebuild_ms: f64,
    pub gtu_ms: f64,
    pub gtu: GtuStats,
    pub upload_bytes: u64,
    pub trace_ms: f64,
    pub shade_ms: f64,
    pub frame_ms: f64,
    pub skipped: Skips,
    pub waves: Vec<WaveReport>,
    /// With `--cross-check`: pixels that differ from the other backend's image, and the largest
    /// channel difference.
    pub cross_check_pixels_differing: Option<usize>,
    pub cross_check_max_channel_difference: Option<u8>,
}

impl FrameStats {
    /// The record of frame `frame` at `time_s`, rendered as `img` with the topology of `plan`.
    pub fn of(
        frame: u32,
        time_s: f32,
        plan: &FramePlan,
        img: &FrameImage,
        frame_ms: f64,
        diff: Option<(usize, u8)>,
    ) -> Self {
        let totals = img.totals();
        let caches = img.caches();
        FrameStats {
            frame,
            time_s,
            rays: img.rays(),
            primary_rays: img.rays_of(WaveKind::Primary),
            shadow_rays: img.rays_of(WaveKind::Shadow),
            reflection_rays: img.rays_of(WaveKind::Reflection),
            trv_steps_per_ray: totals.map(|t| t.trv_per_ray()),
            ist_steps_per_ray: totals.map(|t| t.ist_per_ray()),
            l1_hit_rate: caches.map(|c| c.trv_l1.hit_rate()),
            l2_hit_rate: caches.map(|c| c.trv_l2.hit_rate()),
            ist_hit_rate: caches.map(|c| c.ist_l1.hit_rate()),
            reuse_hits: caches.map(|c| c.reuse_hits),
            l2_bank_conflicts: caches.map(|c| c.l2_conflicts),
            memory_bytes: caches.map(|c| c.memory_bytes(64)),
            bvh_age_frames: plan.bvh_age_frames,
            bvh_nodes: plan.topology.bvh.node_count(),
            bvh_levels: plan.topology.bvh.levels.len(),
            rebuilt: plan.rebuilt,
            rebuild_scheduled: plan.scheduled,
            sah_ratio: plan.sah_ratio,
            messages: plan.messages.clone(),
            rebuild_ms: plan.rebuild_ms,
            gtu_ms: img.gtu.ms,
            gtu: img.gtu,
            upload_bytes: img.gtu.upload_bytes,
            trace_ms: img.trace_ms,
            shade_ms: img.shade_ms,
            frame_ms,
            skipped: img.skips,
            waves: img.waves.clone(),
            cross_check_pixels_differing: diff.map(|d| d.0),
            cross_check_max_channel_difference: diff.map(|d| d.1),
        }
    }

    /// The five stage times: rebuild, GTU, trace, shade, whole frame.
    pub fn stage_ms(&self) -> [f64; 5] {
        [self.rebuild_ms, self.gtu_ms, self.trace_ms, self.shade_ms, self.frame_ms]
    }

    /// TRV L1, TRV L2 and IST L1 hit rates, with `emulate`.
    pub fn hit_rates(&self) -> Option<[f64; 3]> {
        Some([self.l1_hit_rate?, self.l2_hit_rate?, self.ist_hit_rate?])
    }
}

/// Means over the frames (a mean is `null` when a frame lacks the value).
#[derive(Clone, Debug, Serialize)]
pub struct StatsSummary {
    pub frames: u32,
    pub rays: u64,
    pub rays_per_frame: f64,
    pub trv_steps_per_ray: Option<f64>,
    pub ist_steps_per_ray: Option<f64>,
    pub l1_hit_rate: Option<f64>,
    pub l2_hit_rate: Option<f64>,
    pub ist_hit_rate: Option<f64>,
    pub rebuild_ms: f64,
    pub gtu_ms: f64,
    pub trace_ms: f64,
    pub shade_ms: f64,
    pub frame_ms: f64,
    pub fps: f64,
    pub wall_s: f64,
    pub skipped: Skips,
}

impl StatsSummary {
    /// The summary of `frames`, which took `wall_s` seconds in all.
    pub fn of(frames: &[FrameStats], wall_s: f64) -> Self {
        let n = frames.len().max(1) as f64;
        let mean = |f: fn(&FrameStats) -> f64| frames.iter().map(f).sum::<f64>() / n;
        let mean_opt = |f: fn(&FrameStats) -> Option<f64>| frames.iter().map(f).sum::<Option<f64>>().map(|s| s / n);
        let rays = frames.iter().map(|f| f.rays).sum::<u64>();
        let mut skipped = Skips::default();
        for f in frames {
            skipped.merge(&f.skipped);
        }
        let frame_ms = mean(|f| f.frame_ms);
        StatsSummary {
            frames: frames.len() as u32,
            rays,
            rays_per_frame: rays as f64 / n,
            trv_steps_per_ray: mean_opt(|f| f.trv_steps_per_ray),
            ist_steps_per_ray: mean_opt(|f| f.ist_steps_per_ray),
            l1_hit_rate: mean_opt(|f| f.l1_hit_rate),
            l2_hit_rate: mean_opt(|f| f.l2_hit_rate),
            ist_hit_rate: mean_opt(|f| f.ist_hit_rate),
            rebuild_ms: mean(|f| f.rebuild_ms),
            gtu_ms: mean(|f| f.gtu_ms),
            trace_ms: mean(|f| f.trace_ms),
            shade_ms: mean(|f| f.shade_ms),
            frame_ms,
            fps: 1e3 / frame_ms,
            wall_s,
            skipped,
        }
    }

    /// The mean stage times, as [`FrameStats::stage_ms`].
    pub fn stage_ms(&self) -> [f64; 5] {
        [self.rebuild_ms, self.gtu_ms, self.trace_ms, self.shade_ms, self.frame_ms]
    }

    /// The mean hit rates, as [`FrameStats::hit_rates`].
    pub fn hit_rates(&self) -> Option<[f64; 3]> {
        Some([self.l1_hit_rate?, self.l2_hit_rate?, self.ist_hit_rate?])
    }
}
