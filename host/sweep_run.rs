//! `hart sweep run`: a shard's points that have no result yet, `--jobs` at a time. Each result
//! (or failure) is written atomically as `results/<id>.json` the moment its point ends, so a
//! killed or pre-empted job loses only the points it was running, and its rerun skips the rest.
//! SIGINT or SIGTERM (Slurm's `scancel`) stops it at once: the points in flight are dropped
//! whole (no result, so they count as missing), a render point's process is told to stop after
//! its frame in flight (its statistics let the rerun resume), and the finished points are kept.

use crate::interrupt::{fault_at, Interrupt, Signal};
use crate::sweep_files::{
    host_name, read_manifest, read_points, read_result, result_path, Manifest, Point, PointResult, Shard, SweepResult,
};
use crate::sweep_point::{self, Measure, PointSettings};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub fn run(dir: &Path, shard: Shard, jobs: usize) -> SweepResult<ExitCode> {
    let interrupt = Interrupt::install().map_err(anyhow::Error::from)?;
    let manifest = read_manifest(dir)?;
    let points = read_points(dir)?;
    if jobs == 0 {
        return crate::sweep_files::usage("--jobs must be at least 1");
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
    // Held while a result is written, and by a stop from then on: no result after the signal.
    let writing = Mutex::new(());
    let children = Children::default();
    let (workers, ended) = (jobs.min(pending.len().max(1)), AtomicUsize::new(0));
    let stall_at = fault_at("HART_STALL_AT_POINT").map(|i| i as usize);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(p) = pending.get(i) else { break };
                    if stall_at == Some(p.index) {
                        crate::interrupt::stall(&interrupt);
                    }
                    if interrupt.stopped().is_some() {
                        break;
                    }
                    let r = run_point(dir, &manifest, p, &children, &interrupt);
                    if !record(dir, p, &r, &interrupt, &writing, &write_error, &pb, &finished) {
                        break;
                    }
                }
                ended.fetch_add(1, Ordering::SeqCst);
            });
        }
        while ended.load(Ordering::SeqCst) < workers && interrupt.stopped().is_none() {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        // A signal that came while the workers were ending counts too: they took no more points.
        if let Some(sig) = interrupt.stopped() {
            stop(sig, &writing, &children, &pb, &finished, shard, dir);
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

/// Writes point `p`'s result `r` atomically, unless a stop holds `writing`; false when the
/// worker should take no more points (the write failed, or a signal came).
#[allow(clippy::too_many_arguments)]
fn record(
    dir: &Path,
    p: &Point,
    r: &PointResult,
    interrupt: &Interrupt,
    writing: &Mutex<()>,
    write_error: &Mutex<Option<String>>,
    pb: &ProgressBar,
    finished: &Mutex<Vec<PointResult>>,
) -> bool {
    let _w = writing.lock().unwrap();
    // A point that failed after a stopping signal may have failed by it (Slurm's scancel signals
    // the render child too, and it can end before the stop takes the lock): it stays missing, to
    // be run again, rather than recorded as failed.
    if !r.ok && interrupt.stopped().is_some() {
        return false;
    }
    let bytes = serde_json::to_string_pretty(r).expect("JSON values");
    if let Err(e) = hart::render::output::write_atomic(&result_path(dir, &p.id), bytes.as_bytes()) {
        *write_error.lock().unwrap() = Some(e);
        return false;
    }
    if let Some(e) = &r.error {
        pb.suspend(|| eprintln!("hart sweep: point {} ({}) failed: {e}", p.index, p.id));
    }
    pb.set_message(format!("{} ({:.1} s)", p.id, r.seconds));
    pb.inc(1);
    finished.lock().unwrap().push(r.clone());
    true
}

/// The render processes of the points in flight, by process id.
#[derive(Default)]
struct Children(Mutex<Vec<u32>>);

/// Ends the run on a stopping signal: no result is written from here on (the points in flight
/// are dropped whole), each render process is told to stop after its frame in flight and is
/// waited for (up to 60 s), and what was kept is said.
fn stop(
    sig: Signal,
    writing: &Mutex<()>,
    children: &Children,
    pb: &ProgressBar,
    finished: &Mutex<Vec<PointResult>>,
    shard: Shard,
    dir: &Path,
) -> ! {
    let _w = writing.lock().unwrap();
    let (t0, mut told) = (Instant::now(), Vec::new());
    loop {
        let now: Vec<u32> = children.0.lock().unwrap().clone();
        if now.is_empty() || t0.elapsed().as_secs() >= 60 {
            break;
        }
        // A worker may start a render just after the signal: each process is told once.
        for pid in now {
            if !told.contains(&pid) {
                #[cfg(unix)]
                crate::interrupt::terminate(pid);
                told.push(pid);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    pb.finish_and_clear();
    let done = finished.lock().unwrap().len();
    eprintln!(
        "hart sweep run: stopped by {}: {done} point{} of shard {}/{} finished in this run {} kept in {}; \
         the points in flight were dropped (a render's finished frames stay, and it resumes); \
         `hart sweep run {} --shard {}/{}` runs the rest",
        sig.name(),
        if done == 1 { "" } else { "s" },
        shard.index,
        shard.count,
        if done == 1 { "is" } else { "are" },
        dir.join("results").display(),
        dir.display(),
        shard.index,
        shard.count
    );
    std::process::exit(sig.status())
}

/// One point, its failure caught (a panic included) and recorded rather than ending the shard.
fn run_point(dir: &Path, m: &Manifest, p: &Point, children: &Children, interrupt: &Interrupt) -> PointResult {
    let t0 = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> anyhow::Result<Value> {
        if m.measure == Measure::Render {
            return render_point(dir, p, children, interrupt);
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
fn render_point(dir: &Path, p: &Point, children: &Children, interrupt: &Interrupt) -> anyhow::Result<Value> {
    let stats = dir.join("results").join(format!("{}.stats.json", p.id));
    let log_path = dir.join("results").join(format!("{}.log", p.id));
    let mut args = sweep_point::render_args(&p.settings, &dir.join("frames"), &stats);
    if stats.exists() {
        args.push("--resume".into());
    }
    let log = std::fs::File::create(&log_path)?;
    let mut child = std::process::Command::new(std::env::current_exe()?)
        .args(&args)
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()?;
    children.0.lock().unwrap().push(child.id());
    let status = child.wait();
    children.0.lock().unwrap().retain(|&c| c != child.id());
    let status = status?;
    // 130 and 143 are a render that a signal stopped after its frame in flight: the sweep stops
    // as if the signal were its own, and the point stays missing, to be resumed.
    if let Some(code @ (130 | 143)) = status.code() {
        interrupt.ask(Signal(code - 128));
    }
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
