//! `hart tables --table 9`: Fig. 9 of the paper, the cycles a frame needs per scene at D = 0 and
//! 2, split into the BV update (the GTUs) and ray tracing (the T&I units), from the same frames
//! and timing model as Table 4; with `--chart`, a bar chart like the paper's.
//!
//! The paper gives Fig. 9 only as a chart; §4.3 says what it shows: fairy's frame rate at D = 2
//! is 3× lower than at D = 0 (almost every radiance ray hits and spawns more), and lion's is
//! almost the same at both depths, bound by the geometry and tree update. `checks` states both
//! for our figures.

use hart::measure::tables::Fig9Row;
use plotters::prelude::*;
use plotters::style::FontStyle;

pub fn print(rows: &[Fig9Row]) {
    println!(
        "{:<7} {:>2} | {:>14} {:>14} {:>8} {:>7} | paper: {:>5}",
        "scene", "D", "BV update Mcyc", "ray trace Mcyc", "limit", "FPS", "FPS"
    );
    for r in rows {
        println!(
            "{:<7} {:>2} | {:>14.3} {:>14.3} {:>8} {:>7.0} | {:>12}",
            r.scene,
            r.depth,
            r.bv_update_cycles / 1e6,
            r.ray_tracing_cycles / 1e6,
            r.bottleneck,
            r.est_fps,
            crate::table_text::opt(r.paper_est_fps, 0)
        );
    }
    for c in checks(rows) {
        println!("{c}");
    }
}

/// §4.3's two statements about Fig. 9, against our rows (for the scenes present).
pub fn checks(rows: &[Fig9Row]) -> Vec<String> {
    let at = |scene: &str, d: u32| rows.iter().find(|r| r.scene == scene && r.depth == d);
    let mut out = Vec::new();
    if let (Some(a), Some(b)) = (at("fairy", 0), at("fairy", 2)) {
        out.push(format!(
            "§4.3: fairy's frame rate at D = 2 is 3x lower than at D = 0 (paper 109/36 = 3.0); here {:.0}/{:.0} = {:.1}",
            a.est_fps,
            b.est_fps,
            a.est_fps / b.est_fps
        ));
    }
    if let (Some(a), Some(b)) = (at("lion", 0), at("lion", 2)) {
        out.push(format!(
            "§4.3: lion is bound by the BV update at both depths (paper 46/46 FPS); here {} at D = 0, {} at D = 2, {:.0}/{:.0} FPS",
            a.bottleneck, b.bottleneck, a.est_fps, b.est_fps
        ));
    }
    out
}

/// The chart as PNG bytes: per scene and depth, the BV-update and ray-tracing bars side by side.
pub fn chart(rows: &[Fig9Row]) -> Result<Vec<u8>, String> {
    const W: u32 = 1200;
    const H: u32 = 600;
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let mut rgb = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (W, H)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| format!("{x:?}");
        root.fill(&WHITE).map_err(e)?;
        let top = rows.iter().map(|r| r.bv_update_cycles.max(r.ray_tracing_cycles)).fold(1.0, f64::max) / 1e6;
        let n = rows.len() as f64;
        let mut c = ChartBuilder::on(&root)
            .caption("Cycles per frame (Fig. 9): BV update and ray tracing, D = 0 and 2", ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..n, 0.0..top * 1.15)
            .map_err(e)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc("million cycles per frame")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        let (bv, rt) = (RGBColor(70, 110, 190), RGBColor(220, 120, 50));
        for (i, r) in rows.iter().enumerate() {
            let x = i as f64;
            let bar =
                |x0: f64, v: f64, colour: RGBColor| Rectangle::new([(x0, 0.0), (x0 + 0.35, v / 1e6)], colour.filled());
            c.draw_series([bar(x + 0.12, r.bv_update_cycles, bv), bar(x + 0.5, r.ray_tracing_cycles, rt)])
                .map_err(e)?;
            let label = format!("{} D={}", r.scene, r.depth);
            c.draw_series(std::iter::once(Text::new(label, (x + 0.15, -top * 0.04), ("sans-serif", 15)))).map_err(e)?;
        }
        // The legend, drawn by hand at the top right.
        for (k, (name, colour)) in [("BV update (GTUs)", bv), ("ray tracing (T&I units)", rt)].into_iter().enumerate() {
            let y = top * (1.1 - 0.07 * k as f64);
            c.draw_series([Rectangle::new([(n - 2.2, y), (n - 2.05, y - top * 0.04)], colour.filled())]).map_err(e)?;
            c.draw_series(std::iter::once(Text::new(name, (n - 1.95, y), ("sans-serif", 15)))).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    hart::render::output::png_rgb(&rgb, W, H)
}
