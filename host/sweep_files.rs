//! A sweep folder's files (`hart sweep`): `manifest.json`, `points.jsonl` and
//! `results/<id>.json`, read and named here for the commands that plan, run, submit and merge
//! a sweep, and the errors they share.

use crate::sweep_point::Measure;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// `I/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s:?}: expected I/N with 0 <= I < N");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn holds(&self, point_index: usize) -> bool {
        point_index % self.count == self.index
    }
}

/// A bad sweep file or folder (exit code 2, the message names the file and the element), or a
/// failure while running.
pub enum SweepError {
    Usage(String),
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for SweepError {
    fn from(e: anyhow::Error) -> Self {
        SweepError::Failed(e)
    }
}

pub type SweepResult<T> = Result<T, SweepError>;

pub fn usage<T>(m: impl Into<String>) -> SweepResult<T> {
    Err(SweepError::Usage(m.into()))
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    pub measure: Measure,
    /// The axes in the order of the points' loops (the last varies fastest).
    pub axes: Vec<String>,
    /// The settings varied one at a time around each combination of the axes.
    #[serde(default)]
    pub variants: Vec<String>,
    pub points: usize,
    /// The base hardware file, absolute, and its text (a point's `hw.*` settings change it).
    pub hardware: Option<PathBuf>,
    pub hardware_text: Option<String>,
    /// `render`: the frames of the whole render and the frames per point.
    pub frames: Option<String>,
    pub chunk: Option<u32>,
    /// The sweep file's text.
    pub sweep_file: String,
    pub hart_version: String,
}

/// One line of `points.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub id: String,
    pub index: usize,
    pub settings: Map<String, Value>,
}

/// `results/<id>.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointResult {
    pub id: String,
    pub index: usize,
    pub settings: Map<String, Value>,
    pub ok: bool,
    /// The measured columns (`ok`), or what went wrong.
    #[serde(default)]
    pub result: Option<Value>,
    #[serde(default)]
    pub error: Option<String>,
    /// The host that ran the point, which its timing columns belong to, and how long it took.
    pub host: String,
    pub seconds: f64,
}

/// A point's finished result, if it has one for exactly its settings.
pub fn read_result(dir: &Path, p: &Point) -> Option<PointResult> {
    let text = std::fs::read_to_string(result_path(dir, &p.id)).ok()?;
    let r: PointResult = serde_json::from_str(&text).ok()?;
    (r.id == p.id && r.settings == p.settings).then_some(r)
}

pub fn read_manifest(dir: &Path) -> SweepResult<Manifest> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p).or_else(|e| {
        usage(format!("{}: cannot read ({e}); plan the sweep first with `hart sweep plan`", p.display()))
    })?;
    serde_json::from_str(&text).or_else(|e| usage(format!("{}: {e}", p.display())))
}

/// `points.jsonl`, in its order (duplicated lines kept: `merge` reports them).
pub fn read_points(dir: &Path) -> SweepResult<Vec<Point>> {
    let p = dir.join("points.jsonl");
    let text = std::fs::read_to_string(&p).or_else(|e| usage(format!("{}: cannot read: {e}", p.display())))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).or_else(|e| usage(format!("{}: line {}: {e}", p.display(), i + 1))))
        .collect()
}

/// Where a point's result goes.
pub fn result_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("results").join(format!("{id}.json"))
}

/// The name of this machine, which timing columns carry.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}
