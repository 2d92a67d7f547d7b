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

impl StatsFile<'_> {
    /// Writes the file atomically (a killed run leaves the previous version, never half of one).
    pub fn write(&self, p: &std::path::Path) -> Result<(), String> {
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        super::output::write_atomic(p, text.as_bytes())
    }
}

/// The settings of the run, as given (enums by their command-line names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatsConfig {
    pub scene: String,
    pub triangles: usize,
    /// The first frame rendered (`--frames A..B`: A) and how many (B − A).
    pub first_frame: u32,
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
    /// `--ground`: the scene stands on a ground plane.
    #[serde(default)]
    pub ground: bool,
    /// `--normals`: what shading used.
    #[serde(default)]
    pub normals: crate::render::Normals,
    /// `--pipeline`: triple-buffered tree slots, frame f + 1's GTU ahead of frame f's T&I.
    #[serde(default)]
    pub pipeline: bool,
    /// The most primary rays one wavefront traces (`RenderSettings::tile_rays`).
    #[serde(default = "default_tile_rays")]
    pub tile_rays: u32,
    /// `--timing`: each frame timed on the hardware by `cycle` or `bounds` (`None`: not timed).
    #[serde(default)]
    pub timing: Option<String>,
}

fn default_tile_rays() -> u32 {
    crate::render::MAX_TILE_RAYS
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
    /// The device tree slot of the frame and when its stages ran (`None` on the CPU backend).
    #[serde(default)]
    pub tree_slot: Option<crate::render::pipeline::SlotUse>,
    /// With `--timing`: the frame's time on the hardware.
    #[serde(default)]
    pub timing: Option<FrameTiming>,
}

/// A frame's time on the hardware (`hart render --kernel emulate --timing cycle|bounds`): from
/// the cycle-level simulation of the T&I units (`crate::cycle`) or the timing model's bounds
/// (`crate::model::timing`), the GTU's share from the timing model either way; the frame takes
/// the larger of the two (they overlap, paper Fig. 1).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameTiming {
    /// `cycle` or `bounds`.
    pub timing: String,
    pub fps: f64,
    /// `t&i` or `gtu`.
    pub bottleneck: String,
    pub tni_cycles: f64,
    pub gtu_cycles: f64,
    pub trv_utilisation: f64,
    pub ist_utilisation: f64,
    /// `cycle`: each TRV stall cause's share of the TRV pipelines' cycles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trv_stall_shares: Vec<(String, f64)>,
    /// `cycle`: each wave's simulation, in the frame's order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waves: Vec<crate::cycle::CycleReport>,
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
            tree_slot: None,
            timing: None,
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

/// A `--stats` file read back: its settings, frames and wall time (the summary is made again
/// from the frames).
#[derive(Clone, Debug)]
pub struct StatsRecord {
    pub config: StatsConfig,
    pub frames: Vec<FrameStats>,
    pub wall_s: f64,
}

impl StatsRecord {
    /// Reads a `--stats` file; an error names it.
    pub fn read(p: &std::path::Path) -> Result<StatsRecord, String> {
        #[derive(Deserialize)]
        struct File {
            config: StatsConfig,
            frames: Vec<FrameStats>,
            summary: Wall,
        }
        #[derive(Deserialize)]
        struct Wall {
            wall_s: f64,
        }
        let what = p.display();
        let text = std::fs::read_to_string(p).map_err(|e| format!("cannot read {what}: {e}"))?;
        let f: File = serde_json::from_str(&text).map_err(|e| format!("{what} is not a hart statistics file: {e}"))?;
        Ok(StatsRecord { config: f.config, frames: f.frames, wall_s: f.summary.wall_s })
    }

    /// The settings that differ from `other`'s, as "field was X, now Y".
    pub fn config_differences(&self, other: &StatsConfig) -> Vec<String> {
        let (was, now) = (serde_json::to_value(&self.config), serde_json::to_value(other));
        let (Ok(was), Ok(now)) = (was, now) else { return vec!["the settings cannot be compared".into()] };
        was.as_object()
            .into_iter()
            .flatten()
            .filter(|(k, v)| now.get(k.as_str()) != Some(v))
            .map(|(k, v)| format!("{k} was {v}, now {}", now[k.as_str()]))
            .collect()
    }

    /// Frame ranges of one render (`--frames A..B` runs, in any order) as one record: their
    /// settings must be equal but for the range and the backend's label (another host's
    /// adapter), their frames must not overlap and must leave no gap. Errors name the file.
    pub fn merge(mut parts: Vec<(String, StatsRecord)>) -> Result<StatsRecord, String> {
        parts.sort_by_key(|(_, r)| r.config.first_frame);
        let Some((first_name, first)) = parts.first() else { return Err("no statistics files to merge".into()) };
        let mut config = first.config.clone();
        let mut backends = vec![config.backend.clone()];
        let mut frames: Vec<FrameStats> = Vec::new();
        let mut wall_s = 0.0;
        for (name, r) in &parts {
            let same = StatsConfig {
                first_frame: config.first_frame,
                frames: config.frames,
                backend: config.backend.clone(),
                ..r.config.clone()
            };
            if same != config {
                let d = StatsRecord { config: same, frames: vec![], wall_s: 0.0 }.config_differences(&config);
                return Err(format!("{name}: made with other settings than {first_name}: {}", d.join("; ")));
            }
            if r.frames.len() as u32 != r.config.frames {
                return Err(format!(
                    "{name}: {} of its {} frames are done (resume it with hart render --resume)",
                    r.frames.len(),
                    r.config.frames
                ));
            }
            let expected = frames.last().map_or(config.first_frame, |f| f.frame + 1);
            if r.config.first_frame != expected {
                let what =
                    if r.config.first_frame < expected { "overlaps the frames before it" } else { "leaves a gap" };
                return Err(format!(
                    "{name}: starts at frame {}, where {expected} comes next: it {what}",
                    r.config.first_frame
                ));
            }
            if !backends.contains(&r.config.backend) {
                backends.push(r.config.backend.clone());
            }
            frames.extend(r.frames.iter().cloned());
            wall_s += r.wall_s;
        }
        config.frames = frames.len() as u32;
        config.backend = backends.join(" + ");
        Ok(StatsRecord { config, frames, wall_s })
    }

    /// Writes the record as a `--stats` file, atomically.
    pub fn write(&self, p: &std::path::Path) -> Result<(), String> {
        let summary = StatsSummary::of(&self.frames, self.wall_s);
        StatsFile { config: &self.config, summary: &summary, frames: &self.frames }.write(p)
    }
}
