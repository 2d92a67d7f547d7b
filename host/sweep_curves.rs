//! `l1_curves.png`: a hardware sweep over the TRV L1's size and ways (`hw.caches.trv_l1.size_bytes`
//! and `hw.caches.trv_l1.ways` among its axes, as `examples/l1_curves.toml`) drawn as the curves a
//! cache designer reads: per scene (a row of panels) and ray type (a column), the TRV L1 hit rate
//! against its size, a line per associativity, and the fully associative LRU cache of each size
//! (from the misses' classes: it misses the compulsory and capacity misses only, on the same
//! accesses).

use hart::render::output::{png_rgb, write_atomic};
use plotters::prelude::*;
use plotters::style::FontStyle;
use serde_json::Map;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

const SIZE: &str = "hw.caches.trv_l1.size_bytes";
const WAYS: &str = "hw.caches.trv_l1.ways";

/// (ways, or `None` for fully associative) → (size in KiB → hit rate) of one panel.
type Panel = BTreeMap<Option<u32>, BTreeMap<u32, f64>>;

/// True when the sweep has both axes the chart needs.
pub fn applies(axes: &[String]) -> bool {
    axes.iter().any(|a| a == SIZE) && axes.iter().any(|a| a == WAYS)
}

/// Per (scene, ray type label) the panel's lines, from each point's settings and its result's
/// `by_ray` rows.
fn panels<'a>(points: impl Iterator<Item = (&'a Map<String, Value>, &'a Value)>) -> BTreeMap<(String, String), Panel> {
    let mut out: BTreeMap<(String, String), Panel> = BTreeMap::new();
    for (settings, result) in points {
        let num = |k: &str| settings.get(k).and_then(Value::as_u64).map(|x| x as u32);
        let (Some(size), Some(ways)) = (num(SIZE), num(WAYS)) else { continue };
        let scene = settings.get("scene").and_then(Value::as_str).unwrap_or("cloth").to_string();
        for t in result.get("by_ray").and_then(Value::as_array).into_iter().flatten() {
            let label = label(t);
            let (Some(rate), Some(rays), Some(per_ray)) = (
                t.get("l1_hit_rate").and_then(Value::as_f64),
                t.get("rays").and_then(Value::as_f64),
                t.get("l1_accesses_per_ray").and_then(Value::as_f64),
            ) else {
                continue;
            };
            let panel = out.entry((scene.clone(), label)).or_default();
            panel.entry(Some(ways)).or_default().insert(size >> 10, rate);
            // The fully associative cache of this size, from the first point of the size that
            // classified its misses (the accesses barely depend on the ways).
            let l1 = t.get("misses").and_then(|m| m.get("trv_l1"));
            if let Some(l1) = l1 {
                let n = |k: &str| l1.get(k).and_then(Value::as_f64).unwrap_or(0.0);
                let accesses = rays * per_ray;
                if accesses > 0.0 {
                    let fa = 1.0 - (n("compulsory") + n("capacity")) / accesses;
                    panel.entry(None).or_default().entry(size >> 10).or_insert(fa);
                }
            }
        }
    }
    out
}

fn label(t: &Value) -> String {
    let kind = t.get("ray_type").and_then(Value::as_str).unwrap_or("?");
    let bounce = t.get("bounce").and_then(Value::as_u64).unwrap_or(0);
    match kind {
        "primary" => "primary".into(),
        k => format!("{k} (bounce {bounce})"),
    }
}

/// Draws the chart of the points into `dir/l1_curves.png`; returns its path.
pub fn write<'a>(
    dir: &Path,
    name: &str,
    points: impl Iterator<Item = (&'a Map<String, Value>, &'a Value)>,
) -> Result<std::path::PathBuf, String> {
    let panels = panels(points);
    if panels.is_empty() {
        return Err("no point has per-ray-type L1 hit rates".into());
    }
    let scenes: Vec<String> =
        panels.keys().map(|k| k.0.clone()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    // Ray types in a frame's order: primary, then by bounce, a bounce's reflection before its shadows.
    let mut types: Vec<String> =
        panels.keys().map(|k| k.1.clone()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    let rank = |l: &str| {
        let b: u32 = l.rsplit(' ').next().and_then(|x| x.trim_end_matches(')').parse().ok()).unwrap_or(0);
        (l != "primary", b, l.starts_with("shadow"))
    };
    types.sort_by_key(|l| rank(l));
    let (pw, ph) = (480u32, 320u32);
    let (w, h) = (pw * types.len() as u32, ph * scenes.len() as u32 + 50);
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| format!("{x:?}");
        root.fill(&WHITE).map_err(e)?;
        let title = format!(
            "sweep {name}: TRV L1 hit rate against its size, a line per associativity (FA: fully associative LRU)"
        );
        let root = root.titled(&title, ("sans-serif", 22)).map_err(e)?;
        let areas = root.split_evenly((scenes.len(), types.len()));
        for (si, scene) in scenes.iter().enumerate() {
            for (ti, ty) in types.iter().enumerate() {
                let Some(panel) = panels.get(&(scene.clone(), ty.clone())) else { continue };
                draw_panel(&areas[si * types.len() + ti], &format!("{scene}: {ty}"), panel)?;
            }
        }
        root.present().map_err(e)?;
    }
    let path = dir.join("l1_curves.png");
    write_atomic(&path, &png_rgb(&rgb, w, h)?)?;
    Ok(path)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    panel: &Panel,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| format!("{x:?}");
    let sizes: Vec<u32> = panel.values().flat_map(|l| l.keys().copied()).collect();
    let (lo, hi) = (*sizes.iter().min().unwrap_or(&1), *sizes.iter().max().unwrap_or(&64));
    let rates: Vec<f64> = panel.values().flat_map(|l| l.values().copied()).collect();
    let y0 = (rates.iter().copied().fold(1.0, f64::min) * 100.0 - 2.0).floor().max(0.0);
    let x = |kib: u32| (kib.max(1) as f64).log2();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(x(lo) - 0.25..x(hi) + 0.25, y0..100.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .max_light_lines(1)
        .x_desc("TRV L1 size (KiB)")
        .y_desc("hit rate (%)")
        // Ticks every quarter octave; only the whole octaves (the sizes) are labelled.
        .x_labels(4 * (x(hi) - x(lo)) as usize + 3)
        .x_label_formatter(&|v| {
            if (v - v.round()).abs() < 1e-6 {
                format!("{:.0}", 2f64.powf(*v))
            } else {
                String::new()
            }
        })
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    for (i, (ways, line)) in panel.iter().enumerate() {
        let colour = match ways {
            None => BLACK.to_rgba(),
            Some(_) => Palette99::pick(i).to_rgba(),
        };
        let pts: Vec<(f64, f64)> = line.iter().map(|(&k, &r)| (x(k), 100.0 * r)).collect();
        let name = ways.map_or("FA".to_string(), |w| format!("{w}-way"));
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled()))).map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    Ok(())
}
