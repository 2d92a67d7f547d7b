//! `hart tables`: the paper's tables on the built-in scenes. Table 1 (the ray-primAABB scheme:
//! tris per leaf, build time, TRV/IST steps per ray for KT:KI = 1, 2, 5, 10) and Fig. 8 (tree
//! sizes, `--table 8`).

use crate::progress::Bar;
use crate::table_text::opt;
use hart::measure::tables::{self as measured, TableSettings};
use hart::measure::trees::{table1, table8, Table1Row, Table1Settings, Table8Row};
use hart::measure::Timing;
use hart::scene;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart tables --table 1 --scene cloth                    Table 1 (the ray-primAABB scheme) on cloth
  hart tables --table 4 --width 480 --height 300         Table 4 (estimated FPS) at a quarter of the paper's size
  hart tables --table 7 --scene fairy --json             Table 7 (cache-data reuse) as JSON
  hart tables --table 9 --chart fig9.png                 Fig. 9 (cycles per frame) and its bar chart
  hart tables --table 4 --timing cycle --json            Table 4 from the cycle-level simulation
  hart tables --table 3 --hw my.toml                     Table 3 (area) of another hardware file")]
pub struct Args {
    /// Which table: 1, 2, 3, 4, 6 or 7 (the paper's Tables), 8 or 9 (its Figs. 8 and 9).
    #[arg(long, default_value_t = 1)]
    table: u32,
    /// `--table 9`: also write the bar chart of Fig. 9 to this PNG file.
    #[arg(long)]
    chart: Option<std::path::PathBuf>,
    /// One scene (name or .toml); all four built-ins when left out.
    #[arg(long)]
    scene: Option<String>,
    #[arg(long)]
    json: bool,
    /// Image size (default: 480×300 for Table 1, 1920×1200 for Table 4 and Fig. 9, 1024×768 for
    /// Tables 6 and 7, the paper's).
    #[arg(long)]
    pub width: Option<u32>,
    #[arg(long)]
    pub height: Option<u32>,
    /// Reflection depth of the Table 1 frame (the paper: 2).
    #[arg(long, default_value_t = 2)]
    depth: u32,
    /// Hardware settings for Tables 4, 6 and 7 (default: the paper's, `hw/hart.toml`).
    #[arg(long)]
    pub hw: Option<String>,
    /// Samples per pixel of the ambient-occlusion and diffuse rays of Tables 6 and 7 (paper: 32).
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// Short-stack entries.
    #[arg(long, default_value_t = 8)]
    pub stack: usize,
    /// Tables 4, 6 and 7: under each row, its misses by class (compulsory, capacity, conflict;
    /// hits in flight) and, in Table 4, its counters per ray type (primary, shadow and reflection
    /// rays by bounce). The JSON always has them (`by_ray`, `misses`).
    #[arg(long)]
    by_ray: bool,
    /// Builds timed per configuration (the median is reported).
    #[arg(long, default_value_t = 5)]
    builds: usize,
    /// Tables 4, 6, 7 and 9: frame rates and utilisation from the cycle-level simulation of the
    /// T&I units (`cycle`, `hart::cycle`) or from the timing model's bounds (`bounds`). With
    /// `cycle` the rows keep the bounds' figures beside (`bounds` in the JSON).
    #[arg(long, value_parser = crate::named::<Timing>(), default_value = "cycle")]
    pub timing: Timing,
}

impl Args {
    /// What the library's tables are measured with.
    fn settings(&self) -> TableSettings {
        TableSettings {
            width: self.width,
            height: self.height,
            stack: self.stack,
            spp: self.spp,
            timing: self.timing,
            hw_file: self.hw.is_some(),
        }
    }
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let (w, h) = a.settings().size((1, 1));
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Ok(crate::usage_error(format!("resolution {w}x{h} out of range (1..=16384)")));
    }
    if a.spp == 0 || a.spp > 1024 {
        return Ok(crate::usage_error(format!("--spp {} out of range (1..=1024)", a.spp)));
    }
    let hw = match &a.hw {
        Some(p) => match hart::model::Hw::load(p) {
            Ok(h) => h,
            Err(e) => return Ok(crate::usage_error(e)),
        },
        None => hart::model::Hw::default(),
    };
    if a.stack > hart::golden::trail::MAX_STACK || a.builds == 0 {
        return Ok(crate::usage_error("--stack must be 0..=16 and --builds at least 1"));
    }
    // Tables 2 and 3 describe the hardware file alone: no scene.
    let names: Vec<String> = match (&a.scene, a.table) {
        (_, 2 | 3) => Vec::new(),
        (Some(s), _) => vec![s.clone()],
        (None, _) => scene::spec::builtin_names().map(String::from).collect(),
    };
    let mut scenes = Vec::new();
    for n in &names {
        match scene::spec::load(n) {
            Ok(s) => scenes.push(s),
            Err(e) => return Ok(crate::usage_error(e)),
        }
    }
    let rows = match a.table {
        1 => {
            let (width, height) = a.settings().size((480, 300));
            let t1 = Table1Settings { width, height, depth: a.depth, stack: a.stack, builds: a.builds };
            TableRows::Table1(table1(&t1, &scenes, &mut Bar::new()))
        }
        2 => TableRows::Table2(hart::model::area::table2(&hw)),
        3 => TableRows::Table3(Box::new(hart::model::area::area(&hw))),
        8 => TableRows::Table8(table8(&scenes)),
        4 => TableRows::Table4(
            measured::table4(&a.settings(), &scenes, &hw, &mut Bar::new()).map_err(anyhow::Error::msg)?,
        ),
        6 => TableRows::Waves(
            measured::table6(&a.settings(), &scenes, &hw, &mut Bar::new()).map_err(anyhow::Error::msg)?,
        ),
        7 => TableRows::Waves(
            measured::table7(&a.settings(), &scenes, &hw, &mut Bar::new()).map_err(anyhow::Error::msg)?,
        ),
        9 => {
            let t4 = measured::table4(&a.settings(), &scenes, &hw, &mut Bar::new()).map_err(anyhow::Error::msg)?;
            TableRows::Fig9(t4.iter().map(Into::into).collect())
        }
        t => return Ok(crate::usage_error(format!("no table {t}: choose 1, 2, 3, 4, 6, 7, 8 or 9"))),
    };
    if let (TableRows::Fig9(rows), Some(path)) = (&rows, &a.chart) {
        let png = crate::fig9::chart(rows).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if let Err(e) = hart::render::output::write_atomic(path, &png) {
            return Ok(crate::usage_error(e));
        }
        eprintln!("wrote {}", path.display());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&TablesJson { table: a.table, rows: &rows })?);
    } else {
        match &rows {
            TableRows::Table1(r) => print_table1(r),
            TableRows::Table8(r) => print_table8(r),
            TableRows::Table4(r) => crate::tables_print::print_table4(r, a.by_ray),
            TableRows::Waves(r) => crate::tables_print::print_waves(r, a.by_ray),
            TableRows::Fig9(r) => crate::fig9::print(r),
            TableRows::Table2(r) => crate::tables_area::print_table2(r),
            TableRows::Table3(r) => crate::tables_area::print_table3(r),
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `hart tables --json`: the table's number and its rows.
#[derive(serde::Serialize)]
struct TablesJson<'a> {
    table: u32,
    rows: &'a TableRows,
}

/// The rows of each table, one type per table (6 and 7 share the wave row).
#[derive(serde::Serialize)]
#[serde(untagged)]
enum TableRows {
    Table1(Vec<Table1Row>),
    Table2(Vec<hart::model::area::Component>),
    Table3(Box<hart::model::area::AreaReport>),
    Table4(Vec<measured::Table4Row>),
    Waves(Vec<measured::WaveRow>),
    Table8(Vec<Table8Row>),
    Fig9(Vec<measured::Fig9Row>),
}

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

fn print_table1(rows: &[Table1Row]) {
    println!(
        "{:<7} {:>6} {:>5} | {:>12} {:>16} {:>16} {:>14} | paper: {:>5} {:>12} {:>14} {:>12}",
        "scene",
        "KT:KI",
        "prim",
        "tris/leaf",
        "build ms",
        "TRV steps/ray",
        "IST steps/ray",
        "tris",
        "build",
        "TRV",
        "IST"
    );
    // A paper figure with its ratio to the paper's 1:1 row.
    let paper = |x: Option<f64>, r: Option<f64>, d: usize| format!("{} ({}x)", opt(x, d), opt(r, 2));
    for r in rows {
        println!(
            "{:<7} {:>6} {:>5} | {:>5.2} ({:>4.2}x) {:>7.1} ({:>4.2}x) {:>7.2} ({:>4.2}x) {:>6.2} ({:>4.2}x) | {:>12} {:>12} {:>14} {:>12}",
            r.scene,
            format!("{}:1", r.kt_ki),
            on_off(r.prim_aabb),
            r.avg_tris_per_leaf,
            r.ratio_tris_per_leaf,
            r.build_ms,
            r.ratio_build_ms,
            r.trv_steps_per_ray,
            r.ratio_trv_steps,
            r.ist_steps_per_ray,
            r.ratio_ist_steps,
            opt(r.paper_avg_tris_per_leaf, 2),
            paper(r.paper_build_ms, r.paper_ratio_build_ms, 0),
            paper(r.paper_trv_steps_per_ray, r.paper_ratio_trv_steps, 2),
            paper(r.paper_ist_steps_per_ray, r.paper_ratio_ist_steps, 2),
        );
    }
}

fn print_table8(rows: &[Table8Row]) {
    println!("{:<7} {:>6} {:>5} {:>10} {:>10} {:>10}", "scene", "KT:KI", "prim", "nodes", "tree MB", "vs 1:1");
    let mut base = f64::NAN;
    for r in rows {
        if r.kt_ki == 1.0 {
            base = r.tree_mb;
        }
        println!(
            "{:<7} {:>6} {:>5} {:>10} {:>10.2} {:>9.2}x",
            r.scene,
            format!("{}:1", r.kt_ki),
            on_off(r.prim_aabb),
            r.nodes,
            r.tree_mb,
            r.tree_mb / base
        );
    }
}
