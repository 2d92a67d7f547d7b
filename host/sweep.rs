//! `hart sweep` (DESIGN §10): a design-space sweep or a long animation split into independent
//! points, each run and written on its own so that shards of it run as Slurm array tasks (or as
//! jobs on the cores of one machine) and a merge puts them together.
//!
//! A sweep folder holds `manifest.json` (the sweep file and what `plan` made of it),
//! `points.jsonl` (one point a line: its stable id, index and settings), `results/<id>.json`
//! (one per finished or failed point, written atomically) and, after `merge`, `merged.csv`,
//! `merged.json` and `pareto.png` (or, for a render, `stats.json` over all frames).

use crate::sweep_files::{read_points, usage, Manifest, Point, Shard, SweepError, SweepResult};
use crate::sweep_point::{Measure, PointSettings};
use serde::Deserialize;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart sweep plan examples/sweep.toml --out sweep     the points of a 3-axis sweep
  hart sweep run sweep --jobs 2                        all of them on this machine's two cores
  hart sweep run sweep --shard 3/8                     the fourth of eight shards (Slurm: one array task)
  hart sweep merge sweep                               merged.csv, merged.json, pareto.png and a report
  hart sweep submit sweep --slurm --array-size 8       the shards as a Slurm job array, the merge after it")]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Write a sweep file's points (`points.jsonl`, one stable id each) and its manifest.
    Plan {
        /// The sweep file (TOML): `name`, `measure`, `[settings]`, `[axes]`.
        file: PathBuf,
        /// The sweep's folder, made if missing.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run this shard's points that have no result yet; each result is written atomically.
    Run {
        /// The planned sweep's folder.
        dir: PathBuf,
        /// `I/N`: the points whose index is I modulo N (I from 0, as `SLURM_ARRAY_TASK_ID`).
        #[arg(long, default_value = "0/1", value_parser = Shard::parse)]
        shard: Shard,
        /// Points run at once (threads on this machine).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
    },
    /// Merge the results: CSV and JSON over all points, Pareto-front plots, and a report of the
    /// missing, failed and duplicated points (exit code 1 while any point is missing or failed).
    Merge {
        /// The planned sweep's folder.
        dir: PathBuf,
    },
    /// Submit the sweep's shards as a Slurm job array and its merge as a job that depends on it.
    Submit(crate::slurm::SubmitArgs),
    /// Merge `hart render --stats` files of frame ranges of one render into one file.
    MergeStats {
        /// The merged file.
        #[arg(long)]
        out: PathBuf,
        /// The ranges' `--stats` files, in any order.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let r = match a.command {
        Command::Plan { file, out } => plan(&file, &out),
        Command::Run { dir, shard, jobs } => crate::sweep_run::run(&dir, shard, jobs),
        Command::Merge { dir } => crate::sweep_merge::merge(&dir),
        Command::Submit(s) => crate::slurm::submit(&s),
        Command::MergeStats { out, files } => crate::sweep_merge::merge_stats_files(&files, &out),
    };
    match r {
        Ok(code) => Ok(code),
        Err(SweepError::Usage(m)) => Ok(crate::usage_error(m)),
        Err(SweepError::Failed(e)) => Err(e),
    }
}

/// The sweep file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    measure: Measure,
    /// The hardware file the `hw.*` settings change (default: hart's, `hw/hart.toml`); relative
    /// to the sweep file.
    #[serde(default)]
    hardware: Option<PathBuf>,
    /// `render`: frames per point.
    #[serde(default)]
    chunk: Option<u32>,
    /// Settings of every point.
    #[serde(default)]
    settings: toml::Table,
    /// Each axis a setting and its values; the points are every combination.
    #[serde(default)]
    axes: toml::Table,
    /// Settings varied one at a time around each combination of the axes (a sensitivity study):
    /// a point with none of them, then one per value of each.
    #[serde(default)]
    variants: toml::Table,
}

/// A point's stable id: a hash of its measure, settings and base hardware, the same on every
/// machine and in every later plan of the same sweep.
fn point_id(measure: Measure, settings: &Map<String, Value>, hardware_text: Option<&str>) -> String {
    // Ordered by key, whatever order the sweep file gave: the text is canonical.
    let sorted: std::collections::BTreeMap<&String, &Value> = settings.iter().collect();
    let text = serde_json::to_string(&(measure, sorted, hardware_text)).expect("JSON values");
    format!("{:016x}", hart::scene::hash::fnv1a(0xcbf2_9ce4_8422_2325, text.as_bytes()))
}

fn to_json(v: &toml::Value, what: &str) -> SweepResult<Value> {
    serde_json::to_value(v).or_else(|e| usage(format!("{what}: {e}")))
}

/// The `[axes]` or `[variants]` table: each key a setting with a non-empty list of values.
fn value_lists(
    what: &str,
    table_name: &str,
    table: &toml::Table,
    fixed: &Map<String, Value>,
) -> SweepResult<Vec<(String, Vec<Value>)>> {
    let mut out = Vec::new();
    for (k, v) in table {
        let values = match v {
            toml::Value::Array(vs) if !vs.is_empty() => vs,
            _ => return usage(format!("{what}: {table_name}.{k} must be a non-empty array of values")),
        };
        if fixed.contains_key(k) {
            return usage(format!("{what}: {k} is both a setting and one of the {table_name}"));
        }
        let vals =
            values.iter().map(|x| to_json(x, &format!("{what}: {table_name}.{k}"))).collect::<SweepResult<Vec<_>>>()?;
        out.push((k.clone(), vals));
    }
    Ok(out)
}

/// Each point, then (with variants) one more per variant value with that one setting changed.
fn with_variants(points: Vec<Map<String, Value>>, variants: &[(String, Vec<Value>)]) -> Vec<Map<String, Value>> {
    points
        .into_iter()
        .flat_map(|base| {
            let one_at_a_time = variants.iter().flat_map(|(k, vs)| vs.iter().map(move |v| (k, v)));
            let changed: Vec<_> = one_at_a_time
                .map(|(k, v)| {
                    let mut m = base.clone();
                    m.insert(k.clone(), v.clone());
                    m
                })
                .collect();
            std::iter::once(base).chain(changed)
        })
        .collect()
}

/// Every combination of the axes' values over the fixed settings, the last axis fastest.
fn combinations(fixed: &Map<String, Value>, axes: &[(String, Vec<Value>)]) -> Vec<Map<String, Value>> {
    let mut out = vec![fixed.clone()];
    for (key, values) in axes {
        out = out
            .into_iter()
            .flat_map(|base| {
                values.iter().map(move |v| {
                    let mut m = base.clone();
                    m.insert(key.clone(), v.clone());
                    m
                })
            })
            .collect();
    }
    out
}

/// `hart sweep plan`.
fn plan(file: &Path, out: &Path) -> SweepResult<ExitCode> {
    let what = file.display().to_string();
    let text = std::fs::read_to_string(file).or_else(|e| usage(format!("{what}: cannot read: {e}")))?;
    let sf: SweepFile = toml::from_str(&text).or_else(|e| usage(format!("{what}: {e}")))?;
    let mut fixed = Map::new();
    for (k, v) in &sf.settings {
        fixed.insert(k.clone(), to_json(v, &format!("{what}: settings.{k}"))?);
    }
    let axes = value_lists(&what, "axes", &sf.axes, &fixed)?;
    let variants = value_lists(&what, "variants", &sf.variants, &fixed)?;
    if let Some((k, _)) = variants.iter().find(|(k, _)| axes.iter().any(|(a, _)| a == k)) {
        return usage(format!("{what}: {k} is both an axis and a variant"));
    }
    let base_dir = file.parent().unwrap_or(Path::new("."));
    let (hardware, hardware_text) = match &sf.hardware {
        Some(h) => {
            let p = base_dir.join(h);
            let p = p.canonicalize().or_else(|e| usage(format!("{what}: hardware = {}: {e}", h.display())))?;
            let t = std::fs::read_to_string(&p).or_else(|e| usage(format!("{}: cannot read: {e}", p.display())))?;
            hart::model::Hw::parse(&t, &p.display().to_string()).map_err(SweepError::Usage)?;
            (Some(p), Some(t))
        }
        None => (None, None),
    };
    let mut settings = with_variants(combinations(&fixed, &axes), &variants);
    let (mut frames, mut chunk) = (None, None);
    if sf.measure == Measure::Render {
        (settings, frames, chunk) = render_ranges(&what, &sf, &fixed, !axes.is_empty() || !variants.is_empty())?;
    } else if sf.chunk.is_some() {
        return usage(format!("{what}: chunk is a setting of measure = \"render\" only"));
    }
    let mut points = Vec::new();
    for (index, s) in settings.into_iter().enumerate() {
        // Every point's settings checked now, not when a job on a cluster reaches it.
        PointSettings::check(sf.measure, &s, hardware_text.as_deref())
            .map_err(|e| SweepError::Usage(format!("{what}: point {index}: {e}")))?;
        let id = point_id(sf.measure, &s, hardware_text.as_deref());
        points.push(Point { id, index, settings: s });
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(p) = points.iter().find(|p| !seen.insert(p.id.clone())) {
        return usage(format!(
            "{what}: point {} repeats an earlier point's settings (an axis or variant lists a value twice, or a \
             variant the shared value)",
            p.index
        ));
    }
    let manifest = Manifest {
        name: sf.name.clone(),
        measure: sf.measure,
        axes: axes.iter().map(|a| a.0.clone()).collect(),
        variants: variants.iter().map(|a| a.0.clone()).collect(),
        points: points.len(),
        hardware,
        hardware_text,
        frames,
        chunk,
        sweep_file: text.clone(),
        hart_version: env!("CARGO_PKG_VERSION").into(),
    };
    write_plan(out, &manifest, &points)?;
    println!(
        "planned {} points of sweep {:?} ({}) in {}; run them with `hart sweep run {}`",
        points.len(),
        sf.name,
        sf.measure.name(),
        out.display(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// A render's points: its `frames` split into ranges of `chunk` frames.
#[allow(clippy::type_complexity)]
fn render_ranges(
    what: &str,
    sf: &SweepFile,
    fixed: &Map<String, Value>,
    has_axes: bool,
) -> SweepResult<(Vec<Map<String, Value>>, Option<String>, Option<u32>)> {
    if has_axes {
        return usage(format!("{what}: a render sweep splits one render by frame ranges and has no axes"));
    }
    let frames = match fixed.get("frames") {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => n.to_string(),
        _ => return usage(format!("{what}: settings.frames (N or \"A..B\") is required for a render")),
    };
    let range = crate::render::FrameRange::parse(&frames).map_err(|e| SweepError::Usage(format!("{what}: {e}")))?;
    let chunk = sf.chunk.unwrap_or(range.len());
    if chunk == 0 {
        return usage(format!("{what}: chunk must be at least 1"));
    }
    let mut out = Vec::new();
    let mut a = range.start;
    while a < range.end {
        let b = (a + chunk).min(range.end);
        let mut m = fixed.clone();
        m.insert("frames".into(), Value::String(format!("{a}..{b}")));
        out.push(m);
        a = b;
    }
    Ok((out, Some(frames), Some(chunk)))
}

/// Writes the manifest and points, or checks that a folder planned before holds the same ones.
fn write_plan(out: &Path, manifest: &Manifest, points: &[Point]) -> SweepResult<()> {
    let what = out.display();
    if let Ok(old) = read_points(out) {
        if old != points {
            return usage(format!(
                "{what} holds another sweep's points; plan into a new folder (results there would not match)"
            ));
        }
    }
    std::fs::create_dir_all(out.join("results")).or_else(|e| usage(format!("{what}: cannot create: {e}")))?;
    let mut lines = String::new();
    for p in points {
        lines.push_str(&serde_json::to_string(p).expect("JSON values"));
        lines.push('\n');
    }
    let write = |name: &str, bytes: &[u8]| {
        hart::render::output::write_atomic(&out.join(name), bytes).map_err(SweepError::Usage)
    };
    write("points.jsonl", lines.as_bytes())?;
    write("manifest.json", serde_json::to_string_pretty(manifest).expect("JSON values").as_bytes())?;
    Ok(())
}
