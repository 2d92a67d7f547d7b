//! `hart sweep run`: a shard's points that have no result yet, `--jobs` at a time. Each result
//! (or failure) is written atomically as `results/<id>.json` the moment its point ends, so a
//! killed or pre-empted job loses only the points it was running, and its rerun skips the rest.

use crate::sweep::{host_name, read_manifest, read_points, result_path, Manifest, Point, Shard, SweepResult};
use crate::sweep_point::{self, Measure, PointSettings};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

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

pub fn run(dir: &Path, shard: Shard, jobs: usize) -> SweepResult<ExitCode> {
    let manifest = read_manifest(dir)?;
    let points = read_points(dir)?;
    if jobs == 0 {
        return crate::sweep::usage("--jobs must be at least 1");
    }
    let mine: Vec<&Point> = points.iter().filter(|p| shard.holds(p.index)).collect();
    let pending: Vec<&Point> = mine.iter().copied().filter(|p| read_result(dir, p).is_none_or(|r| !r.ok)).collect();
    eprintln!(
        "hart sweep run: {} ({}), shard {}/{}: {} points, {} done before, {} to run, {} at a time, on {}",
        manifest.name,
        manifest.measure.name(),
        shard.index,
        shard.count,
        mine.len(),
        mine.len() - pending.len(),
        pending.len(),
        jobs,
        host_name()
    );
    let pb = ProgressBar::new(pending.len() as u64);
    pb.set_style(ProgressStyle::with_template("{bar:30} point {pos}/{len} {msg} [{elapsed} < {eta}]").unwrap());
    let next = AtomicUsize::new(0);
    let finished: Mutex<Vec<PointResult>> = Mutex::new(Vec::new());
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(pending.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = pending.get(i) else { break };
                let r = run_point(dir, &manifest, p);
                let path = result_path(dir, &p.id);
                let bytes = serde_json::to_string_pretty(&r).expect("JSON values");
                if let Err(e) = hart::render::output::write_atomic(&path, bytes.as_bytes()) {
                    *write_error.lock().unwrap() = Some(e);
                    break;
                }
                if let Some(e) = &r.error {
                    pb.suspend(|| eprintln!("hart sweep: point {} ({}) failed: {e}", p.index, p.id));
                }
                pb.set_message(format!("{} ({:.1} s)", p.id, r.seconds));
                pb.inc(1);
                finished.lock().unwrap().push(r);
            });
        }
    });
    pb.finish_and_clear();
    if let Some(e) = write_error.into_inner().unwrap() {
        return Err(anyhow::anyhow!("cannot write a result: {e}").into());
    }
    let mut done = finished.into_inner().unwrap();
    done.sort_by_key(|r| r.index);
    print_table(&manifest, &done);
    let failed = done.iter().filter(|r| !r.ok).count();
    println!(
        "shard {}/{}: {} points run ({} failed), {} skipped as done; results in {}",
        shard.index,
        shard.count,
        done.len(),
        failed,
        mine.len() - pending.len(),
        dir.join("results").display()
    );
    Ok(if failed > 0 { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

/// One point, its failure caught (a panic included) and recorded rather than ending the shard.
fn run_point(dir: &Path, m: &Manifest, p: &Point) -> PointResult {
    let t0 = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> anyhow::Result<Value> {
        if m.measure == Measure::Render {
            return render_point(dir, p);
        }
        let s = PointSettings::check(m.measure, &p.settings, m.hardware_text.as_deref()).map_err(anyhow::Error::msg)?;
        sweep_point::measure(m.measure, &s)
    }))
    .unwrap_or_else(|panic| {
        let msg =
            panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(anyhow::anyhow!("panicked: {}", msg.unwrap_or_default()))
    });
    let (ok, result, error) = match outcome {
        Ok(v) => (true, Some(v), None),
        Err(e) => (false, None, Some(format!("{e:#}"))),
    };
    PointResult {
        id: p.id.clone(),
        index: p.index,
        settings: p.settings.clone(),
        ok,
        result,
        error,
        host: host_name(),
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// A frame range of a render: `hart render` as a child process into the sweep's `frames/`, its
/// statistics in `results/<id>.stats.json` (resumed from there when an earlier job was killed),
/// its output in `results/<id>.log`.
fn render_point(dir: &Path, p: &Point) -> anyhow::Result<Value> {
    let stats = dir.join("results").join(format!("{}.stats.json", p.id));
    let log_path = dir.join("results").join(format!("{}.log", p.id));
    let mut args = sweep_point::render_args(&p.settings, &dir.join("frames"), &stats);
    if stats.exists() {
        args.push("--resume".into());
    }
    let log = std::fs::File::create(&log_path)?;
    let status = std::process::Command::new(std::env::current_exe()?)
        .args(&args)
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()?;
    if !status.success() {
        let text = std::fs::read_to_string(&log_path).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(3).collect();
        anyhow::bail!(
            "hart {} ended with {status}: {}",
            args.join(" "),
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        );
    }
    let frames = p.settings.get("frames").cloned().unwrap_or(Value::Null);
    Ok(serde_json::json!({ "frames": frames, "stats": stats.file_name().map(|f| f.to_string_lossy().to_string()) }))
}

/// The points this run finished, a line each, with the seconds each took.
fn print_table(m: &Manifest, rows: &[PointResult]) {
    let timed: Vec<(&PointResult, String)> = rows.iter().map(|r| (r, format!("{:.1}", r.seconds))).collect();
    crate::sweep_merge::print_points(m, &timed, "seconds");
}
