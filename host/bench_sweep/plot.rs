//! `bench.png`: the sweep of `hart bench` as three scatter plots, each configuration a labelled
//! point: this adapter's frame time and HART's estimated frame time against image error (each
//! with its Pareto front drawn and its points in red), and trace time against the primary rays'
//! disagreements with the oracle.

use super::Row;
use plotters::prelude::*;
use plotters::style::FontStyle;

const W: u32 = 2400;
const H: u32 = 720;

/// The plot as PNG bytes.
pub fn plot(rows: &[Row], title: &str) -> Result<Vec<u8>, String> {
    // Text through ab_glyph needs a registered font: egui's, already a dependency.
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let mut rgb = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (W, H)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| format!("{x:?}");
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
        let areas = root.split_evenly((1, 3));
        let disagreements = |r: &Row| (r.hit_miss + r.id_mismatch) as f64;
        let rmse = "RMSE vs oracle image (8-bit)";
        let emulator = "emulator frame time against image error";
        panel(
            &areas[0],
            rows,
            emulator,
            "frame ms (this adapter)",
            rmse,
            |r| (r.frame_ms, r.rmse),
            |r| Some(r.pareto),
        )?;
        let hart = "HART's estimated frame time against image error";
        let model = "frame ms (timing model, last frame)";
        panel(&areas[1], rows, hart, model, rmse, |r| (r.hw_frame_ms, r.rmse), |r| Some(r.pareto_hw))?;
        let hits = "primary rays disagreeing with the oracle";
        let trace = "trace ms per frame (this adapter)";
        panel(
            &areas[2],
            rows,
            "trace time against hit errors",
            trace,
            hits,
            |r| (r.trace_ms, disagreements(r)),
            |_| None,
        )?;
        root.present().map_err(e)?;
    }
    hart::render::output::png_rgb(&rgb, W, H)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    rows: &[Row],
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    xy: impl Fn(&Row) -> (f64, f64),
    front: impl Fn(&Row) -> Option<bool>,
) -> Result<(), String> {
    let pareto = rows.first().is_some_and(|r| front(r).is_some());
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| format!("{x:?}");
    let pts: Vec<(f64, f64)> = rows.iter().map(&xy).collect();
    let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let pad = |a: f64, b: f64, least: f64| {
        let d = (b - a).max(b.abs() * 0.05).max(least);
        ((a - 0.08 * d).max(0.0), b + 0.7 * d)
    };
    // Errors are often all zero: the y axis then still spans one unit.
    let ((x0, x1), (y0, y1)) = (pad(x0, x1, 1e-3), pad(y0, y1, 1.0));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 13)).draw().map_err(e)?;
    if pareto {
        let mut line: Vec<(f64, f64)> = rows.iter().filter(|r| front(r) == Some(true)).map(&xy).collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart.draw_series(LineSeries::new(line, RED.stroke_width(2))).map_err(e)?;
    }
    // A full sweep has hundreds of points: then only the Pareto front's are labelled.
    let label_all = rows.len() <= 40;
    for (r, &(x, y)) in rows.iter().zip(&pts) {
        let on_front = front(r) == Some(true);
        let colour = if on_front { RED } else { BLUE };
        let label = if label_all || on_front {
            r.label.replace(" (wald)", "").replace(" (watertight)", " [wt]")
        } else {
            String::new()
        };
        // Labels run upwards from their point: points crowd along the time axis, rarely above
        // each other.
        let point = EmptyElement::at((x, y))
            + Circle::new((0, 0), 5, colour.filled())
            + Text::new(label, (-6, -10), ("sans-serif", 12).into_font().transform(FontTransform::Rotate270));
        chart.draw_series(std::iter::once(point)).map_err(e)?;
    }
    Ok(())
}
