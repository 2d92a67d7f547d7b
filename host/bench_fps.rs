//! `hart bench --fps`: frames per second on the GPU backend with the pipeline off and on
//! (`hart::measure::bench::fps`), the pipelined frame time set against the two bounds of the
//! timing model's overlap assumption. Writes `fps.json` and `fps.png`.

use hart::gpu::wavefront::GpuBackend;
use hart::gpu::GpuContext;
use hart::measure::bench::{fps, FpsRow, FpsSettings, WARM_UP};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::process::ExitCode;

pub struct Args {
    pub scenes: Vec<String>,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub frames: u32,
    pub repeat: u32,
    pub out: std::path::PathBuf,
    pub json: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    if a.frames <= WARM_UP + 1 || a.frames > 10_000 || !(1..=100).contains(&a.repeat) {
        return Ok(crate::usage_error(format!(
            "--fps needs --frames {}..=10000 (the first {WARM_UP} are not timed) and --repeat 1..=100",
            WARM_UP + 2
        )));
    }
    let mut backend = GpuBackend::new(GpuContext::new()?)?;
    let mut scenes = Vec::new();
    for name in &a.scenes {
        match hart::scene::spec::load(name) {
            Ok(s) => scenes.push(s),
            Err(e) => return Ok(crate::usage_error(e)),
        }
    }
    let settings = FpsSettings { width: a.width, height: a.height, depth: a.depth, frames: a.frames, repeat: a.repeat };
    let rows = fps(&settings, &scenes, &mut backend, &mut crate::progress::Bar::new())?;
    let adapter = backend.ctx.summary.to_string();
    std::fs::create_dir_all(&a.out)?;
    let json = serde_json::json!({
        "adapter": adapter, "width": a.width, "height": a.height, "depth": a.depth,
        "repeat": a.repeat, "rows": rows,
    });
    let text = serde_json::to_string_pretty(&json)?;
    hart::render::output::write_atomic(&a.out.join("fps.json"), text.as_bytes()).map_err(anyhow::Error::msg)?;
    let png = chart(&rows).map_err(|e| anyhow::anyhow!("fps.png: {e}"))?;
    hart::render::output::write_atomic(&a.out.join("fps.png"), &png).map_err(anyhow::Error::msg)?;
    if a.json {
        println!("{text}");
    } else {
        print(&rows, &adapter, &a);
        println!("wrote {} and {}", a.out.join("fps.json").display(), a.out.join("fps.png").display());
    }
    Ok(ExitCode::SUCCESS)
}

fn print(rows: &[FpsRow], adapter: &str, a: &Args) {
    println!("adapter: {adapter}; {}x{}, depth {}, fastest of {} runs", a.width, a.height, a.depth, a.repeat);
    println!(
        "{:<8} {:>8} {:>10} {:>7} {:>8} {:>8} | {:>14} {:>14}",
        "scene", "pipeline", "frame ms", "FPS", "GTU ms", "T&I ms", "max(GTU, T&I)", "GTU + T&I"
    );
    for pair in rows.chunks(2) {
        let off = &pair[0];
        for r in pair {
            // The bounds come from the sequential run, where each stage is timed on its own.
            let (hi, lo) = if r.pipeline {
                (format!("{:.1}", off.gtu_ms.max(off.tni_ms)), format!("{:.1}", off.gtu_ms + off.tni_ms))
            } else {
                (String::new(), String::new())
            };
            println!(
                "{:<8} {:>8} {:>10.1} {:>7.2} {:>8.1} {:>8.1} | {:>14} {:>14}",
                r.scene,
                if r.pipeline { "on" } else { "off" },
                r.frame_ms,
                r.fps,
                r.gtu_ms,
                r.tni_ms,
                hi,
                lo
            );
        }
        if let [off, on] = pair {
            println!("{:<8} on/off frame rate {:.2}x", off.scene, on.fps / off.fps);
        }
    }
}

/// Frames per second per scene, pipeline off and on side by side.
fn chart(rows: &[FpsRow]) -> Result<Vec<u8>, String> {
    const W: u32 = 1000;
    const H: u32 = 500;
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let mut rgb = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (W, H)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| format!("{x:?}");
        root.fill(&WHITE).map_err(e)?;
        let top = rows.iter().map(|r| r.fps).fold(1e-3, f64::max);
        let pairs: Vec<&[FpsRow]> = rows.chunks(2).collect();
        let n = pairs.len() as f64;
        let mut c = ChartBuilder::on(&root)
            .caption("Frames per second: tree pipeline off and on (paper Fig. 1)", ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, 0.0..top * 1.2)
            .map_err(e)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc("frames per second")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        let (off_c, on_c) = (RGBColor(150, 150, 150), RGBColor(70, 110, 190));
        for (i, pair) in pairs.iter().enumerate() {
            let x = i as f64;
            for r in pair.iter() {
                let (x0, colour) = if r.pipeline { (x + 0.5, on_c) } else { (x + 0.12, off_c) };
                c.draw_series([Rectangle::new([(x0, 0.0), (x0 + 0.35, r.fps)], colour.filled())]).map_err(e)?;
            }
            c.draw_series(std::iter::once(Text::new(
                pair[0].scene.clone(),
                (x + 0.3, -top * 0.05),
                ("sans-serif", 15),
            )))
            .map_err(e)?;
        }
        for (k, (name, colour)) in [("pipeline off", off_c), ("pipeline on", on_c)].into_iter().enumerate() {
            let y = top * (1.15 - 0.08 * k as f64);
            let x = (n - 0.9).max(0.05);
            c.draw_series([Rectangle::new([(x, y), (x + 0.05, y - top * 0.05)], colour.filled())]).map_err(e)?;
            c.draw_series(std::iter::once(Text::new(name, (x + 0.08, y), ("sans-serif", 15)))).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    hart::render::output::png_rgb(&rgb, W, H)
}

#[cfg(test)]
mod tests {
    /// The chart of two made-up rows decodes as a PNG of the stated size.
    #[test]
    fn the_chart_is_a_png() {
        let row = |pipeline, fps| super::FpsRow {
            scene: "cloth".into(),
            pipeline,
            frames: 4,
            frame_ms: 1e3 / fps,
            fps,
            gtu_ms: 1.0,
            tni_ms: 2.0,
        };
        let png = super::chart(&[row(false, 10.0), row(true, 12.0)]).unwrap();
        let img = image::load_from_memory(&png).unwrap();
        assert_eq!((img.width(), img.height()), (1000, 500));
    }
}
