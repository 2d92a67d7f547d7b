//! One point of a sweep: its settings, checked when the sweep is planned, and its measurement.
//!
//! - `hardware`: one frame on the emulated T&I units (golden model, which the `emulate` kernel
//!   equals exactly) and the timing model on the point's hardware file: Table 4's statistics and
//!   the estimated frame rate. Every column is deterministic.
//! - `accuracy`: time against error as `hart bench` measures it (frames on a backend, the last one
//!   against the f64 oracle). The `*_ms` columns are timings of the host that ran the point.
//! - `render`: a frame range of one `hart render`, run as its own process (so it resumes through
//!   `--resume` when its job was killed).

use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild};
use hart::golden::raygen::Offset;
use hart::golden::{Ist, TniConfig};
use hart::gpu::tni::KernelKind;
use hart::measure::bench::{self, BenchSettings, Config};
use hart::model::Hw;
use hart::render::{Backend, RenderSettings};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::Path;

/// What a sweep measures at each point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Measure {
    Hardware,
    Accuracy,
    Render,
}

impl Measure {
    pub fn name(self) -> &'static str {
        match self {
            Measure::Hardware => "hardware",
            Measure::Accuracy => "accuracy",
            Measure::Render => "render",
        }
    }

    /// The settings a point of this measure may have (besides `hw.*` for `hardware`): the
    /// common ones, then the measure's own.
    fn keys(self) -> Vec<&'static str> {
        const COMMON: [&str; 9] = ["scene", "width", "height", "depth", "stack", "kt_ki", "prim_aabb", "ist", "offset"];
        let own: &[&str] = match self {
            Measure::Hardware => &["frame", "force_reflection", "timing"],
            Measure::Accuracy => &["frames", "rebuild", "backend", "far"],
            Measure::Render => &[
                "frames",
                "rebuild",
                "rebuild_ratio",
                "kernel",
                "backend",
                "force_reflection",
                "animation",
                "units",
                "ground",
                "normals",
            ],
        };
        COMMON.iter().chain(own).copied().collect()
    }

    /// The result columns that are timings of the host that ran the point (not comparable
    /// between hosts, and not equal between runs).
    pub fn timing_columns(self) -> &'static [&'static str] {
        match self {
            Measure::Accuracy => &["frame_ms", "build_ms", "worker_build_ms", "gtu_ms", "trace_ms", "shade_ms"],
            _ => &[],
        }
    }
}

/// A point's settings, typed. Defaults: HART's configuration at 480×300, depth 0.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSettings {
    pub scene: String,
    #[serde(default = "default_width")]
    pub width: u32,
    #[serde(default = "default_height")]
    pub height: u32,
    #[serde(default)]
    pub depth: u32,
    #[serde(default = "default_stack")]
    pub stack: usize,
    #[serde(default)]
    pub kt_ki: Option<Value>,
    #[serde(default = "yes")]
    pub prim_aabb: bool,
    #[serde(default)]
    pub ist: Ist,
    #[serde(default)]
    pub offset: Offset,
    /// `hardware`: the frame measured (default: the middle of the animation, as `hart tables`).
    #[serde(default)]
    pub frame: Option<u32>,
    /// `hardware`: the paper's workload, a reflection ray from every hit (default true).
    #[serde(default)]
    pub force_reflection: Option<bool>,
    /// `hardware`: the frame rate and utilisation from the timing model's bounds (`bounds`, the
    /// default: a point costs one golden frame) or the cycle-level simulation (`cycle`, as `hart
    /// tables` by default: some 1.5–2 times the point's time).
    #[serde(default)]
    pub timing: hart::measure::Timing,
    /// `accuracy`: frames rendered (the first is not timed); `render`: the range.
    #[serde(default)]
    pub frames: Option<Value>,
    #[serde(default)]
    pub rebuild: Option<Rebuild>,
    #[serde(default)]
    pub backend: Option<String>,
    /// `accuracy`: the scene moved this far from the origin along (1, 1, 1), as `hart bench --far`.
    #[serde(default)]
    pub far: f32,
    // `render` only; typed here so that `plan` refuses a wrong value, read by the render from
    // its flags.
    #[serde(default)]
    pub rebuild_ratio: Option<f64>,
    #[serde(default)]
    pub kernel: Option<KernelKind>,
    #[serde(default)]
    pub animation: Option<String>,
    #[serde(default)]
    pub units: Option<u32>,
    #[serde(default)]
    pub ground: bool,
    /// `render`: `--normals` (hart render's default, smooth, when absent).
    #[serde(default)]
    pub normals: Option<hart::render::Normals>,
    /// `hardware`: the hardware file with the point's `hw.*` settings applied.
    #[serde(skip)]
    pub hw: Hw,
}

fn default_width() -> u32 {
    480
}
fn default_height() -> u32 {
    300
}
fn default_stack() -> usize {
    8
}
fn yes() -> bool {
    true
}

impl PointSettings {
    /// Types and ranges of every setting, and the hardware file with the `hw.*` settings
    /// applied (`hw.tni.units = 8` sets `[tni] units`); an error names the setting.
    pub fn check(measure: Measure, settings: &Map<String, Value>, hardware_text: Option<&str>) -> Result<Self, String> {
        let mut plain = Map::new();
        let mut hw_keys = Vec::new();
        for (k, v) in settings {
            if let Some(path) = k.strip_prefix("hw.") {
                if measure != Measure::Hardware {
                    return Err(format!("{k}: hardware-file settings belong to measure = \"hardware\""));
                }
                hw_keys.push((k.as_str(), path, v));
            } else if !measure.keys().contains(&k.as_str()) {
                return Err(format!(
                    "{k} is not a setting of measure = \"{}\" (its settings: {}{})",
                    measure.name(),
                    measure.keys().join(", "),
                    if measure == Measure::Hardware { ", hw.*" } else { "" }
                ));
            } else {
                plain.insert(k.clone(), v.clone());
            }
        }
        let mut p: PointSettings = serde_json::from_value(Value::Object(plain)).map_err(|e| e.to_string())?;
        p.hw = hardware(hardware_text, &hw_keys)?;
        p.kt()?;
        p.render_settings(KernelKind::Fast, false).validate()?;
        match measure {
            Measure::Accuracy => {
                let f = p.frame_count()?;
                if !(2..=10_000).contains(&f) {
                    return Err(format!(
                        "frames = {f}: an accuracy point renders 2..=10000 frames (the first is not timed)"
                    ));
                }
                p.backend_kind()?;
            }
            Measure::Render => {
                if p.rebuild_ratio.is_some_and(|r| r.is_nan() || r < 1.0) {
                    return Err("rebuild_ratio must be at least 1".into());
                }
                if p.units == Some(0) {
                    return Err("units must be at least 1".into());
                }
                let _ = (p.kernel, &p.animation, p.ground, p.normals);
            }
            Measure::Hardware => {}
        }
        Ok(p)
    }

    /// KT of KT:KI (KI = 1): `5`, `"5:1"`.
    pub fn kt(&self) -> Result<f32, String> {
        match &self.kt_ki {
            None => Ok(5.0),
            Some(Value::Number(n)) => crate::render::parse_ratio(&n.to_string()),
            Some(Value::String(s)) => crate::render::parse_ratio(s),
            Some(v) => Err(format!("kt_ki = {v}: expected a ratio such as \"5:1\"")),
        }
    }

    fn params(&self) -> Result<BuildParams, String> {
        Ok(BuildParams { parallel: true, prim_aabb: self.prim_aabb, ..BuildParams::ratio(self.kt()?) })
    }

    fn frame_count(&self) -> Result<u32, String> {
        match &self.frames {
            None => Ok(4),
            Some(Value::Number(n)) => {
                n.as_u64().map(|n| n as u32).ok_or_else(|| format!("frames = {n}: expected a count"))
            }
            Some(v) => Err(format!("frames = {v}: expected a count of frames")),
        }
    }

    fn backend_kind(&self) -> Result<bool, String> {
        match self.backend.as_deref() {
            None | Some("cpu") => Ok(false),
            Some("gpu") => Ok(true),
            Some(b) => Err(format!("backend = {b:?}: expected \"cpu\" or \"gpu\"")),
        }
    }

    fn render_settings(&self, kernel: KernelKind, counters: bool) -> RenderSettings {
        RenderSettings {
            width: self.width,
            height: self.height,
            depth: self.depth,
            tni: TniConfig { stack_size: self.stack, prim_aabb: self.prim_aabb, ist: self.ist },
            kernel,
            unit: self.hw.unit_config(),
            forced: false,
            counters,
            offset: self.offset,
            normals: hart::render::Normals::Flat,
            tile_rays: hart::render::MAX_TILE_RAYS,
        }
    }
}

/// The base hardware file (hart's defaults without one) with `hw.*` settings applied.
fn hardware(text: Option<&str>, keys: &[(&str, &str, &Value)]) -> Result<Hw, String> {
    let base = match text {
        Some(t) => Hw::parse(t, "the sweep's hardware file")?,
        None => Hw::default(),
    };
    if keys.is_empty() {
        return Ok(base);
    }
    let mut tree = toml::Value::try_from(&base).map_err(|e| e.to_string())?;
    for (key, path, v) in keys {
        let mut at = &mut tree;
        let parts: Vec<&str> = path.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let table = at.as_table_mut().ok_or_else(|| format!("{key}: {part} is inside a value, not a table"))?;
            let last = i + 1 == parts.len();
            if last && !table.contains_key(*part) {
                // An optional field left out (a pipeline depth that is derived unless given):
                // set it, and let the parse below refuse a name the file does not have.
                let new = toml::Value::try_from(v).map_err(|e| format!("{key}: {e}"))?;
                table.insert(part.to_string(), new);
                let text = toml::to_string(&tree).map_err(|e| e.to_string())?;
                if Hw::parse(&text, "").is_err_and(|e| e.contains("unknown field")) {
                    return Err(format!("{key}: the hardware file has no field {part} here (see hw/hart.toml)"));
                }
                break;
            }
            let Some(next) = table.get_mut(*part) else {
                return Err(format!("{key}: the hardware file has no field {part} here (see hw/hart.toml)"));
            };
            if last {
                let new = toml::Value::try_from(v).map_err(|e| format!("{key}: {e}"))?;
                // An integer where the file has a float is the same setting.
                *next = match (&*next, new) {
                    (toml::Value::Float(_), toml::Value::Integer(n)) => toml::Value::Float(n as f64),
                    (_, new) => new,
                };
                break;
            }
            at = next;
        }
    }
    let text = toml::to_string(&tree).map_err(|e| e.to_string())?;
    Hw::parse(&text, "the point's hardware file")
}

/// Runs one `hardware` or `accuracy` point in this process.
pub fn measure(measure: Measure, p: &PointSettings) -> anyhow::Result<Value> {
    let scene = hart::scene::spec::load(&p.scene).map_err(|e| anyhow::anyhow!("scene {}: {e}", p.scene))?;
    match measure {
        Measure::Hardware => {
            let time = p.frame.map_or(0.5 * scene.duration_s, frame_time);
            let fr = hart::measure::tables::frame_at(&scene, time, p.params().map_err(anyhow::Error::msg)?);
            let mut settings = RenderSettings {
                forced: p.force_reflection.unwrap_or(true),
                ..p.render_settings(KernelKind::Emulate, true)
            };
            // The rows carry the misses' classes, as Table 4's do (the fully associative curve of
            // `l1_curves.png` comes from them).
            settings.unit.classify_misses = true;
            let cycles = (p.timing == hart::measure::Timing::Cycle).then(|| hart::cycle::CycleConfig::of(&p.hw));
            let row = hart::measure::tables::emulated_row(&scene, &fr, &settings, &p.hw, cycles.as_ref())
                .map_err(anyhow::Error::msg)?;
            let mut v = serde_json::to_value(&row)?;
            let o = v.as_object_mut().expect("a row is an object");
            o.retain(|k, _| !k.starts_with("paper_") && !matches!(k.as_str(), "scene" | "depth" | "width" | "height"));
            o.insert("cache_kib".into(), Value::from(cache_kib(&p.hw)));
            Ok(v)
        }
        Measure::Accuracy => {
            let a = BenchSettings {
                width: p.width,
                height: p.height,
                frames: p.frame_count().map_err(anyhow::Error::msg)?,
                depth: p.depth,
                pipeline: true,
            };
            let c = Config {
                kt_ki: p.kt().map_err(anyhow::Error::msg)?,
                prim_aabb: p.prim_aabb,
                stack: p.stack,
                rebuild: p.rebuild.unwrap_or(Rebuild::Sync),
                ist: p.ist,
                offset: p.offset,
            };
            let mut backend: Box<dyn Backend> = if p.backend_kind().map_err(anyhow::Error::msg)? {
                Box::new(hart::gpu::wavefront::GpuBackend::new(hart::gpu::GpuContext::new()?)?)
            } else {
                Box::new(hart::render::cpu::CpuBackend)
            };
            let scene = if p.far != 0.0 { scene.translated(glam::Vec3::splat(p.far))? } else { scene };
            let m = bench::measure(&a, &scene, &c, backend.as_mut(), &mut None)?;
            Ok(serde_json::json!({
                "trv_steps_per_ray": m.trv,
                "ist_steps_per_ray": m.ist,
                "hit_miss": m.acc.hit_miss,
                "id_mismatch": m.acc.id_mismatch,
                "t_rel_err_max": m.acc.t_rel_err_max,
                "rmse": m.img.rmse,
                "psnr": m.img.psnr.is_finite().then_some(m.img.psnr),
                "differing_pixels": m.img.differing_pixels,
                "hw_frame_ms": 1e3 / m.hw.fps,
                "hw_bottleneck": m.hw.bottleneck,
                "frame_ms": m.ms[0],
                "build_ms": m.ms[1],
                "gtu_ms": m.ms[2],
                "trace_ms": m.ms[3],
                "shade_ms": m.ms[4],
                "worker_build_ms": m.ms[5],
            }))
        }
        Measure::Render => unreachable!("a render point runs as its own process"),
    }
}

/// The on-chip cache memory of all T&I units: every TRV's L1, the unit's L2 and IST L1 (KiB),
/// the cost axis of a hardware sweep's Pareto front.
pub fn cache_kib(hw: &Hw) -> f64 {
    let c = &hw.caches;
    let per_unit = c.trv_l1.size_bytes as f64 * hw.tni.trv_per_unit as f64
        + c.trv_l2.size_bytes as f64
        + c.ist_l1.size_bytes as f64 * hw.tni.ist_per_unit as f64;
    per_unit * hw.tni.units as f64 / 1024.0
}

/// The `hart render` arguments of a render point: its settings as flags, its range, and the
/// sweep folder's frames and statistics file.
pub fn render_args(settings: &Map<String, Value>, frames_dir: &Path, stats: &Path) -> Vec<String> {
    let mut args = vec!["render".to_string()];
    for (k, v) in settings {
        let flag = format!("--{}", k.replace('_', "-"));
        match (k.as_str(), v) {
            ("prim_aabb", Value::Bool(false)) => args.push("--no-prim-aabb".into()),
            ("prim_aabb", _) => {}
            (_, Value::Bool(true)) => args.push(flag),
            (_, Value::Bool(false)) => {}
            (_, Value::String(s)) => args.extend([flag, s.clone()]),
            (_, other) => args.extend([flag, other.to_string()]),
        }
    }
    args.extend(["--out".into(), frames_dir.display().to_string(), "--stats".into(), stats.display().to_string()]);
    args
}
