//! `hart tables`: the paper's tables on the built-in scenes. Table 1 (the ray-primAABB scheme:
//! tris per leaf, build time, TRV/IST steps per ray for KT:KI = 1, 2, 5, 10) and Fig. 8 (tree
//! sizes, `--table 8`).

use hart::bvh::{self, BuildParams, TreeReport};
use hart::golden::{gtu, raygen::Pinhole, wavefront, TniConfig, Tree};
use hart::scene::{self, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use std::process::ExitCode;
use std::time::Instant;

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
    #[arg(long, value_enum, default_value_t = Timing::Cycle)]
    pub timing: Timing,
}

/// Where the tables' (and a hardware sweep point's) frame rates come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Timing {
    /// The analytical model's per-resource bounds (`hart::model::timing`).
    #[default]
    Bounds,
    /// The cycle-level simulation (`hart::cycle`).
    Cycle,
}

hart::named_enum!(Timing { Bounds => "bounds", Cycle => "cycle" });

/// Table 1 of the paper: (scene, KT, avg tris per leaf, build ms, TRV steps, IST steps).
const PAPER_TABLE1: [(&str, f64, f64, f64, f64, f64); 16] = [
    ("cloth", 1.0, 1.75, 65.0, 33.46, 1.93),
    ("cloth", 2.0, 2.84, 52.0, 33.00, 1.37),
    ("cloth", 5.0, 7.45, 36.0, 34.87, 1.38),
    ("cloth", 10.0, 14.49, 33.0, 40.04, 1.38),
    ("fairy", 1.0, 2.06, 120.0, 64.99, 6.82),
    ("fairy", 2.0, 3.17, 100.0, 63.73, 5.68),
    ("fairy", 5.0, 7.35, 77.0, 66.40, 5.72),
    ("fairy", 10.0, 14.50, 65.0, 78.90, 5.74),
    ("dragon", 1.0, 1.72, 178.0, 51.63, 1.36),
    ("dragon", 2.0, 2.80, 142.0, 51.31, 0.98),
    ("dragon", 5.0, 6.47, 105.0, 52.63, 0.99),
    ("dragon", 10.0, 12.24, 88.0, 57.04, 1.00),
    ("lion", 1.0, 1.80, 474.0, 85.39, 11.68),
    ("lion", 2.0, 2.82, 390.0, 84.97, 8.86),
    ("lion", 5.0, 7.30, 287.0, 91.27, 8.90),
    ("lion", 10.0, 14.40, 246.0, 108.17, 8.94),
];

impl Args {
    /// The image size, with the table's default.
    pub fn size(&self, default: (u32, u32)) -> (u32, u32) {
        (self.width.unwrap_or(default.0), self.height.unwrap_or(default.1))
    }
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let (w, h) = a.size((1, 1));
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
        1 => TableRows::Table1(table1(&a, &scenes)),
        2 => TableRows::Table2(hart::model::area::table2(&hw)),
        3 => TableRows::Table3(Box::new(hart::model::area::area(&hw))),
        8 => TableRows::Table8(table8(&scenes)),
        4 => TableRows::Table4(crate::tables_model::table4(&a, &scenes, &hw)?),
        6 => TableRows::Waves(crate::tables_model::table6(&a, &scenes, &hw)?),
        7 => TableRows::Waves(crate::tables_model::table7(&a, &scenes, &hw)?),
        9 => TableRows::Fig9(crate::tables_model::table4(&a, &scenes, &hw)?.iter().map(Into::into).collect()),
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
            TableRows::Table4(r) => crate::tables_model::print_table4(r, a.by_ray),
            TableRows::Waves(r) => crate::tables_model::print_waves(r, a.by_ray),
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
    Table4(Vec<crate::tables_model::Table4Row>),
    Waves(Vec<crate::tables_model::WaveRow>),
    Table8(Vec<Table8Row>),
    Fig9(Vec<crate::fig9::Fig9Row>),
}

/// One row of Table 1: a scene at one KT:KI ratio, its ratios to the 1:1 row, and the paper's.
#[derive(serde::Serialize)]
pub struct Table1Row {
    scene: String,
    kt_ki: f32,
    prim_aabb: bool,
    avg_tris_per_leaf: f64,
    build_ms: f64,
    build_threads: usize,
    trv_steps_per_ray: f64,
    ist_steps_per_ray: f64,
    rays: u64,
    ratio_tris_per_leaf: f64,
    ratio_build_ms: f64,
    ratio_trv_steps: f64,
    ratio_ist_steps: f64,
    /// The paper's values (`None` for a scene the paper does not have).
    paper_avg_tris_per_leaf: Option<f64>,
    paper_build_ms: Option<f64>,
    paper_trv_steps_per_ray: Option<f64>,
    paper_ist_steps_per_ray: Option<f64>,
    paper_ratio_build_ms: Option<f64>,
    paper_ratio_trv_steps: Option<f64>,
    paper_ratio_ist_steps: Option<f64>,
}

/// One row of Fig. 8: a scene's tree at one KT:KI ratio.
#[derive(serde::Serialize)]
pub struct Table8Row {
    scene: String,
    kt_ki: f32,
    prim_aabb: bool,
    nodes: usize,
    leaves: usize,
    node_bytes: u64,
    prim_aabb_bytes: u64,
    index_bytes: u64,
    tree_bytes: u64,
    tree_mb: f64,
}

pub fn progress_bar(len: usize) -> ProgressBar {
    progress(len)
}

fn progress(len: usize) -> ProgressBar {
    let pb = ProgressBar::new(len as u64);
    pb.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").unwrap());
    pb
}

fn median_build_ms(tris: &[[glam::Vec3; 3]], p: &BuildParams, n: usize) -> (bvh::Bvh, f64) {
    let mut times = Vec::with_capacity(n);
    // One untimed build first: page faults and a cold cache are not the builder's speed.
    let mut out = Some(bvh::build(tris, p));
    for _ in 0..n {
        let t0 = Instant::now();
        out = Some(bvh::build(tris, p));
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    (out.unwrap(), times[times.len() / 2])
}

fn table1(a: &Args, scenes: &[Scene]) -> Vec<Table1Row> {
    let mut rows = Vec::new();
    let pb = progress(scenes.len() * 4);
    for s in scenes {
        let t = 0.5 * s.duration_s; // the middle frame, as in the paper
        let tris = s.triangles_at(t);
        let (eye, target, up, fov) = s.camera_at(t);
        let (w, h) = a.size((480, 300));
        let cam = Pinhole::new(eye, target, up, fov, w, h);
        let light = s.light.map(|l| glam::Vec3::from(l.position));
        let mut base: Option<(f64, f64, f64, f64)> = None;
        for kt in [1.0f32, 2.0, 5.0, 10.0] {
            pb.set_message(format!("{} {kt}:1", s.name));
            let mut p = BuildParams::ratio(kt);
            // One thread, as in the paper; the 1.6M-triangle scene on all threads.
            p.parallel = s.triangle_count() > 1_000_000;
            let (mut tree, build_ms) = median_build_ms(&tris, &p, a.builds);
            let rep = TreeReport::of(&tree, &p);
            let (prims, accs) = gtu::update(&mut tree, &tris);
            let view = Tree { nodes: &tree.nodes, prims: &prims, tris: &accs, verts: &[] };
            let cfg = TniConfig { stack_size: a.stack, prim_aabb: p.prim_aabb, ..Default::default() };
            let st = wavefront::frame(&view, &cfg, &cam, light, a.depth, wavefront::Reflect::Forced).total();
            let (trv, ist) = (st.trv_per_ray(), st.ist_per_ray());
            let b = *base.get_or_insert((rep.avg_tris_per_leaf, build_ms, trv, ist));
            let paper = PAPER_TABLE1.iter().find(|r| r.0 == s.name && r.1 == kt as f64);
            let pbase = PAPER_TABLE1.iter().find(|r| r.0 == s.name && r.1 == 1.0);
            let ratio = |x: f64, y: f64| x / y;
            rows.push(Table1Row {
                scene: s.name.clone(),
                kt_ki: kt,
                prim_aabb: p.prim_aabb,
                avg_tris_per_leaf: rep.avg_tris_per_leaf,
                build_ms,
                build_threads: if p.parallel { rayon::current_num_threads() } else { 1 },
                trv_steps_per_ray: trv,
                ist_steps_per_ray: ist,
                rays: st.rays,
                ratio_tris_per_leaf: ratio(rep.avg_tris_per_leaf, b.0),
                ratio_build_ms: ratio(build_ms, b.1),
                ratio_trv_steps: ratio(trv, b.2),
                ratio_ist_steps: ratio(ist, b.3),
                paper_avg_tris_per_leaf: paper.map(|r| r.2),
                paper_build_ms: paper.map(|r| r.3),
                paper_trv_steps_per_ray: paper.map(|r| r.4),
                paper_ist_steps_per_ray: paper.map(|r| r.5),
                paper_ratio_build_ms: paper.zip(pbase).map(|(r, b)| r.3 / b.3),
                paper_ratio_trv_steps: paper.zip(pbase).map(|(r, b)| r.4 / b.4),
                paper_ratio_ist_steps: paper.zip(pbase).map(|(r, b)| r.5 / b.5),
            });
            pb.inc(1);
        }
    }
    pb.finish_and_clear();
    rows
}

fn table8(scenes: &[Scene]) -> Vec<Table8Row> {
    let mut rows = Vec::new();
    for s in scenes {
        let tris = s.triangles_at(0.5 * s.duration_s);
        for kt in [1.0f32, 5.0] {
            let mut p = BuildParams::ratio(kt);
            p.parallel = true;
            let rep = TreeReport::of(&bvh::build(&tris, &p), &p);
            rows.push(Table8Row {
                scene: s.name.clone(),
                kt_ki: kt,
                prim_aabb: p.prim_aabb,
                nodes: rep.nodes,
                leaves: rep.leaves,
                node_bytes: rep.node_bytes,
                prim_aabb_bytes: rep.prim_aabb_bytes,
                index_bytes: rep.index_bytes,
                tree_bytes: rep.tree_bytes,
                tree_mb: rep.tree_bytes as f64 / (1 << 20) as f64,
            });
        }
    }
    rows
}

/// An optional figure, or "-" where the paper has none.
pub fn opt(x: Option<f64>, decimals: usize) -> String {
    x.map_or("-".to_string(), |x| format!("{x:.decimals$}"))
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
