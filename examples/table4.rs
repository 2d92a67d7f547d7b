//! The paper's Table 4 for a scene of your own, from Rust: the rays, hit rates, steps per ray,
//! memory traffic and estimated frame rate of a frame on the emulated HART, with the cycles the
//! simulated T&I units take, as typed rows (`hart::measure::tables::Table4Row`), the numbers
//! `hart tables --table 4` prints.
//!
//! ```text
//! cargo run --release --example table4 -- [SCENE] [WIDTH HEIGHT]
//! ```
//!
//! `SCENE` is a built-in scene's name or a scene file (default `cloth`); the size defaults to a
//! small 320×200 so that the example takes seconds.

use hart::measure::tables::{table4, TableSettings};
use hart::measure::Timing;
use hart::model::Hw;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "cloth".into());
    let width = args.next().map(|w| w.parse().map_err(|e| format!("width: {e}"))).transpose()?.unwrap_or(320);
    let height = args.next().map(|h| h.parse().map_err(|e| format!("height: {e}"))).transpose()?.unwrap_or(200);
    let scene = hart::scene::spec::load(&name).map_err(|e| e.to_string())?;
    // The paper's hardware (`hw/hart.toml`); `Hw::load` reads another file.
    let hw = Hw::default();
    let settings =
        TableSettings { width: Some(width), height: Some(height), timing: Timing::Cycle, ..TableSettings::default() };
    // `()` ignores the progress a long run reports.
    for row in table4(&settings, &[scene], &hw, &mut ())? {
        println!(
            "{} D={}: {} rays, TRV L1 {:.1}% L2 {:.1}% IST {:.1}%, {:.1} TRV + {:.2} IST steps a ray, {:.0} FPS ({}-bound)",
            row.scene,
            row.depth,
            row.rays_per_frame,
            row.l1_hit_rate * 100.0,
            row.l2_hit_rate * 100.0,
            row.ist_hit_rate * 100.0,
            row.trv_steps_per_ray,
            row.ist_steps_per_ray,
            row.est_fps,
            row.bottleneck,
        );
    }
    Ok(())
}
