//! `hart sweep merge`: every point's result into `merged.csv` and `merged.json` in the plan's
//! order, the Pareto fronts as `pareto.png`, and a report of the points that are missing, failed
//! or listed twice. A render's frame ranges merge into one `stats.json`. Columns that a point's
//! settings determine are the same however the sweep was split; the timing columns carry the
//! host that measured them.

use crate::sweep_files::{read_manifest, read_points, read_result, Manifest, Point, PointResult, SweepResult};
use crate::sweep_point::Measure;
use hart::render::stats::StatsRecord;
use plotters::prelude::*;
use plotters::style::FontStyle;
use serde::Serialize;
use serde_json::Value;
use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The columns a summary table shows for a measure.
pub fn headline_columns(m: Measure) -> &'static [&'static str] {
    match m {
        Measure::Hardware => &["trv_steps_per_ray", "l1_hit_rate", "est_fps", "bottleneck"],
        Measure::Accuracy => &["rmse", "hit_miss", "hw_frame_ms", "frame_ms"],
        Measure::Render => &["frames"],
    }
}

/// A JSON value as a table cell: numbers to four significant places, strings bare.
pub fn cell(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => "-".into(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(x) if n.is_f64() => format!("{x:.4}"),
            _ => n.to_string(),
        },
        Some(v) => v.to_string(),
    }
}

/// What the merge found.
#[derive(Serialize)]
struct Report {
    name: String,
    measure: Measure,
    axes: Vec<String>,
    points: usize,
    complete: bool,
    /// Points without a result, by index and id.
    missing: Vec<(usize, String)>,
    failed: Vec<Failed>,
    /// Points that `points.jsonl` lists more than once.
    duplicated: Vec<(usize, String)>,
    /// Result files of no planned point (another plan's, or a point removed since).
    stray: Vec<String>,
}

#[derive(Serialize)]
struct Failed {
    index: usize,
    id: String,
    host: String,
    error: String,
}

#[derive(Serialize)]
struct Merged<'a> {
    report: &'a Report,
    results: &'a [Row],
}

/// A merged row: the point's result and whether it is on its group's Pareto front.
#[derive(Clone, Serialize)]
struct Row {
    #[serde(flatten)]
    result: PointResult,
    pareto: bool,
}

pub fn merge(dir: &Path) -> SweepResult<ExitCode> {
    let m = read_manifest(dir)?;
    let points = read_points(dir)?;
    let (mut report, mut rows) = collect(dir, &m, &points);
    if m.measure == Measure::Render {
        if let Err(e) = merge_render(dir, &m, &rows, &mut report) {
            return crate::sweep_files::usage(e);
        }
    } else {
        mark_pareto(m.measure, &mut rows);
        write_csv(dir, &m, &rows)?;
        if !m.variants.is_empty() {
            variants_table(dir, &m, &rows)?;
        }
        if !rows.is_empty() {
            let png = plot(&m, &rows).map_err(anyhow::Error::msg)?;
            hart::render::output::write_atomic(&dir.join("pareto.png"), &png).map_err(anyhow::Error::msg)?;
        }
        if m.measure == Measure::Hardware && crate::sweep_curves::applies(&m.axes) && !rows.is_empty() {
            let points = rows.iter().filter_map(|r| Some((&r.result.settings, r.result.result.as_ref()?)));
            let path = crate::sweep_curves::write(dir, &m.name, points).map_err(anyhow::Error::msg)?;
            println!("wrote {}", path.display());
        }
    }
    report.complete = report.missing.is_empty() && report.failed.is_empty();
    let json = serde_json::to_string_pretty(&Merged { report: &report, results: &rows }).expect("JSON values");
    hart::render::output::write_atomic(&dir.join("merged.json"), json.as_bytes()).map_err(anyhow::Error::msg)?;
    print_merged(&m, &rows);
    print_report(dir, &report, rows.len());
    Ok(if report.complete { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// The results of the plan's points, in its order, and what is missing, failed or stray.
fn collect(dir: &Path, m: &Manifest, points: &[Point]) -> (Report, Vec<Row>) {
    let mut report = Report {
        name: m.name.clone(),
        measure: m.measure,
        axes: m.axes.clone(),
        points: points.len(),
        complete: false,
        missing: vec![],
        failed: vec![],
        duplicated: vec![],
        stray: vec![],
    };
    let mut rows = Vec::new();
    let mut seen = HashSet::new();
    for p in points {
        if !seen.insert(p.id.as_str()) {
            report.duplicated.push((p.index, p.id.clone()));
            continue;
        }
        match read_result(dir, p) {
            Some(r) if r.ok => rows.push(Row { result: r, pareto: false }),
            Some(r) => report.failed.push(Failed {
                index: p.index,
                id: p.id.clone(),
                host: r.host,
                error: r.error.unwrap_or_default(),
            }),
            None => report.missing.push((p.index, p.id.clone())),
        }
    }
    if let Ok(entries) = std::fs::read_dir(dir.join("results")) {
        let mut stray: Vec<String> = entries
            .flatten()
            .filter_map(|e| e.file_name().to_str().map(str::to_string))
            .filter(|n| n.ends_with(".json") && !n.ends_with(".stats.json") && !n.contains(".tmp"))
            .filter(|n| !seen.contains(n.trim_end_matches(".json")))
            .collect();
        stray.sort();
        report.stray = stray;
    }
    (report, rows)
}

/// The Pareto front of each scene's points: cache memory against estimated frame rate
/// (`hardware`), this host's frame time against image error (`accuracy`).
fn mark_pareto(m: Measure, rows: &mut [Row]) {
    let scenes: BTreeSet<String> = rows.iter().map(|r| cell(r.result.settings.get("scene"))).collect();
    for scene in scenes {
        let idx: Vec<usize> =
            (0..rows.len()).filter(|&i| cell(rows[i].result.settings.get("scene")) == scene).collect();
        let pts: Vec<(f64, f64)> = idx.iter().map(|&i| objectives(m, &rows[i].result)).collect();
        for (&i, on) in idx.iter().zip(hart::measure::bench::pareto(&pts)) {
            rows[i].pareto = on;
        }
    }
}

/// Both objectives, smaller better.
fn objectives(m: Measure, r: &PointResult) -> (f64, f64) {
    let get = |k: &str| r.result.as_ref().and_then(|v| v.get(k)).and_then(Value::as_f64).unwrap_or(f64::NAN);
    match m {
        Measure::Hardware => (get("area_mm2"), -get("est_fps")),
        _ => (get("frame_ms"), get("rmse")),
    }
}

/// The columns of `merged.csv`: id and index, the axes, the fixed settings, the deterministic
/// results, `pareto`, then the timing results and the host and seconds they belong to.
fn columns(m: &Manifest, rows: &[Row]) -> (Vec<String>, Vec<String>, Vec<String>) {
    let mut settings: Vec<String> = m.axes.clone();
    let mut results: Vec<String> = Vec::new();
    let mut timing: Vec<String> = Vec::new();
    for r in rows {
        for k in r.result.settings.keys() {
            if !settings.contains(k) {
                settings.push(k.clone());
            }
        }
        for k in r.result.result.iter().flat_map(|v| v.as_object()).flat_map(|o| o.keys()) {
            let list = if m.measure.timing_columns().contains(&k.as_str()) { &mut timing } else { &mut results };
            if !list.contains(k) {
                list.push(k.clone());
            }
        }
    }
    (settings, results, timing)
}

fn write_csv(dir: &Path, m: &Manifest, rows: &[Row]) -> SweepResult<()> {
    let (settings, results, timing) = columns(m, rows);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["index".to_string(), "id".to_string()];
    head.extend(settings.iter().cloned());
    head.extend(results.iter().cloned());
    // Where the front depends on timings, it is a timing column too.
    let pareto_is_timing = m.measure == Measure::Accuracy;
    if !pareto_is_timing {
        head.push("pareto".into());
    }
    head.extend(timing.iter().cloned());
    if pareto_is_timing {
        head.push("pareto".into());
    }
    head.extend(["host".to_string(), "seconds".to_string()]);
    w.write_record(&head).map_err(anyhow::Error::from)?;
    let raw = |v: Option<&Value>| match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    };
    for r in rows {
        let res = r.result.result.as_ref();
        let mut rec = vec![r.result.index.to_string(), r.result.id.clone()];
        rec.extend(settings.iter().map(|k| raw(r.result.settings.get(k))));
        rec.extend(results.iter().map(|k| raw(res.and_then(|v| v.get(k)))));
        if !pareto_is_timing {
            rec.push(r.pareto.to_string());
        }
        rec.extend(timing.iter().map(|k| raw(res.and_then(|v| v.get(k)))));
        if pareto_is_timing {
            rec.push(r.pareto.to_string());
        }
        rec.extend([r.result.host.clone(), format!("{:.3}", r.result.seconds)]);
        w.write_record(&rec).map_err(anyhow::Error::from)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    hart::render::output::write_atomic(&dir.join("merged.csv"), &bytes).map_err(anyhow::Error::msg)?;
    Ok(())
}

/// A render's frame ranges: their statistics merged into `stats.json`, and every frame's PNG
/// checked in `frames/`.
fn merge_render(dir: &Path, m: &Manifest, rows: &[Row], report: &mut Report) -> Result<(), String> {
    let mut parts = Vec::new();
    for r in rows {
        let name = format!("{}.stats.json", r.result.id);
        let p = dir.join("results").join(&name);
        parts.push((p.display().to_string(), StatsRecord::read(&p)?));
    }
    let range = crate::render::FrameRange::parse(m.frames.as_deref().unwrap_or("0"))?;
    let missing_png: Vec<u32> =
        (range.start..range.end).filter(|f| !dir.join("frames").join(format!("frame_{f:04}.png")).exists()).collect();
    if !missing_png.is_empty() {
        eprintln!("hart sweep merge: {} frames have no PNG in {}", missing_png.len(), dir.join("frames").display());
    }
    if report.missing.is_empty() && report.failed.is_empty() {
        let merged = StatsRecord::merge(parts)?;
        merged.write(&dir.join("stats.json"))?;
        println!(
            "wrote the statistics of frames {}..{} to {}",
            range.start,
            range.end,
            dir.join("stats.json").display()
        );
    }
    // Only a render whose every range finished must have every PNG: a missing or failed range
    // leaves its frames out, and the merge already ends as incomplete.
    if !missing_png.is_empty() && report.missing.is_empty() && report.failed.is_empty() {
        return Err(format!("frames {missing_png:?} have a finished range but no PNG"));
    }
    Ok(())
}

/// Merges `hart render --stats` files of one render's frame ranges (`hart sweep merge-stats`).
pub fn merge_stats_files(files: &[PathBuf], out: &Path) -> SweepResult<ExitCode> {
    let mut parts = Vec::new();
    for f in files {
        parts.push((f.display().to_string(), StatsRecord::read(f).map_err(crate::sweep_files::SweepError::Usage)?));
    }
    let merged = StatsRecord::merge(parts).map_err(crate::sweep_files::SweepError::Usage)?;
    merged.write(out).map_err(crate::sweep_files::SweepError::Usage)?;
    println!(
        "merged {} files: frames {}..{} ({} frames) into {}",
        files.len(),
        merged.config.first_frame,
        merged.config.first_frame + merged.config.frames,
        merged.config.frames,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The variant points against their base points (the same settings without the variant): the
/// change of the measure's figure of merit (`est_fps`; for `accuracy`, `hw_frame_ms`), printed
/// and written to `variants.csv`.
fn variants_table(dir: &Path, m: &Manifest, rows: &[Row]) -> SweepResult<()> {
    let metric = if m.measure == Measure::Hardware { "est_fps" } else { "hw_frame_ms" };
    let value = |r: &PointResult| r.result.as_ref().and_then(|v| v.get(metric)).and_then(Value::as_f64);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head: Vec<String> = m.axes.clone();
    head.extend(["setting", "value", metric, &format!("base_{metric}"), "change_percent"].map(String::from));
    w.write_record(&head).map_err(anyhow::Error::from)?;
    println!("{} against the point without the variant:", metric);
    for r in rows {
        let Some(k) = m.variants.iter().find(|k| r.result.settings.contains_key(*k)) else { continue };
        let mut base_settings = r.result.settings.clone();
        base_settings.remove(k);
        let Some(base) = rows.iter().find(|b| b.result.settings == base_settings) else { continue };
        let (Some(v), Some(b)) = (value(&r.result), value(&base.result)) else { continue };
        let change = 100.0 * (v / b - 1.0);
        let mut rec: Vec<String> = m.axes.iter().map(|a| cell(r.result.settings.get(a))).collect();
        rec.extend([
            k.clone(),
            cell(r.result.settings.get(k)),
            format!("{v:.1}"),
            format!("{b:.1}"),
            format!("{change:+.1}"),
        ]);
        println!("  {}", rec.join("  "));
        w.write_record(&rec).map_err(anyhow::Error::from)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    hart::render::output::write_atomic(&dir.join("variants.csv"), &bytes).map_err(anyhow::Error::msg)?;
    Ok(())
}

fn print_merged(m: &Manifest, rows: &[Row]) {
    if m.measure == Measure::Render {
        return;
    }
    let marked: Vec<(&PointResult, String)> =
        rows.iter().map(|r| (&r.result, if r.pareto { "*" } else { "" }.to_string())).collect();
    print_points(m, &marked, "pareto");
}

/// A table of points, a line each: the index, the axes' values, the measure's leading columns
/// and a last column (`last`, with each row's text).
pub fn print_points(m: &Manifest, rows: &[(&PointResult, String)], last: &str) {
    if rows.is_empty() {
        return;
    }
    let cols = headline_columns(m.measure);
    print!("{:>5}", "point");
    for a in &m.axes {
        print!(" {a:>14}");
    }
    for c in cols {
        print!(" {c:>12}");
    }
    println!(" {last:>8}");
    for (r, tail) in rows {
        print!("{:>5}", r.index);
        for a in &m.axes {
            print!(" {:>14}", cell(r.settings.get(a)));
        }
        for c in cols {
            let v = r.result.as_ref().and_then(|v| v.get(*c));
            print!(" {:>12}", if r.ok { cell(v) } else { "failed".into() });
        }
        println!(" {tail:>8}");
    }
}

fn print_report(dir: &Path, r: &Report, done: usize) {
    println!(
        "sweep {:?}: {done} of {} points done, {} missing, {} failed, {} duplicated, {} stray result files",
        r.name,
        r.points,
        r.missing.len(),
        r.failed.len(),
        r.duplicated.len(),
        r.stray.len()
    );
    let list = |v: &[(usize, String)]| v.iter().map(|(i, id)| format!("{i} ({id})")).collect::<Vec<_>>().join(", ");
    if !r.missing.is_empty() {
        println!("missing: points {}", list(&r.missing));
    }
    for f in &r.failed {
        println!("failed: point {} ({}) on {}: {}", f.index, f.id, f.host, f.error);
    }
    if !r.duplicated.is_empty() {
        println!("duplicated in points.jsonl (merged once): points {}", list(&r.duplicated));
    }
    if !r.stray.is_empty() {
        println!("stray results (no planned point; left out): {}", r.stray.join(", "));
    }
    if r.measure != Measure::Render {
        println!(
            "wrote {}, {} and {}",
            dir.join("merged.csv").display(),
            dir.join("merged.json").display(),
            dir.join("pareto.png").display()
        );
    }
    if !r.missing.is_empty() || !r.failed.is_empty() {
        println!("run the missing points with `hart sweep run {}` (done points are skipped)", dir.display());
    }
}

const W: u32 = 1200;
const H: u32 = 720;

/// `pareto.png`: every point of each scene, its front joined and filled.
fn plot(m: &Manifest, rows: &[Row]) -> Result<Vec<u8>, String> {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let (x_desc, y_desc, flip) = match m.measure {
        Measure::Hardware => (
            "area of the GTU and T&I units (mm², Table 3's method at 65 nm)",
            "estimated frames per second (timing model)",
            -1.0,
        ),
        _ => ("frame ms (the host that ran the point)", "RMSE against the oracle image (8-bit)", 1.0),
    };
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| {
            let (x, y) = objectives(m.measure, &r.result);
            (x, flip * y)
        })
        .collect();
    let finite = pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let (x0, x1, y0, y1) = finite.fold((f64::MAX, f64::MIN, f64::MAX, f64::MIN), |(a, b, c, d), p| {
        (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1))
    });
    if x0 > x1 {
        return Err("no point has both objectives".into());
    }
    let pad = |a: f64, b: f64| {
        let d = (b - a).max(b.abs() * 0.05).max(1e-3);
        ((a - 0.1 * d).max(0.0), b + 0.1 * d)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    let mut rgb = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (W, H)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| format!("{x:?}");
        root.fill(&WHITE).map_err(e)?;
        let title = format!("sweep {}: {} points, Pareto front of each scene", m.name, rows.len());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 14)).draw().map_err(e)?;
        let scenes: BTreeSet<String> = rows.iter().map(|r| cell(r.result.settings.get("scene"))).collect();
        for (si, scene) in scenes.iter().enumerate() {
            let colour = Palette99::pick(si).to_rgba();
            let mine: Vec<(usize, &Row)> =
                rows.iter().enumerate().filter(|(_, r)| cell(r.result.settings.get("scene")) == *scene).collect();
            let mut front: Vec<(f64, f64)> = mine.iter().filter(|(_, r)| r.pareto).map(|(i, _)| pts[*i]).collect();
            front.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(front, colour.stroke_width(2)))
                .map_err(e)?
                .label(scene.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            for (i, r) in mine {
                let style = if r.pareto { colour.filled() } else { colour.stroke_width(1) };
                let label = format!("{}", r.result.index);
                let point = EmptyElement::at(pts[i])
                    + Circle::new((0, 0), 5, style)
                    + Text::new(label, (7, -7), ("sans-serif", 12));
                chart.draw_series(std::iter::once(point)).map_err(e)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    hart::render::output::png_rgb(&rgb, W, H)
}
