//! Table 1 (the ray-primAABB scheme: triangles per leaf, build time, TRV and IST steps per ray
//! at KT:KI 1, 2, 5 and 10) and Fig. 8 (tree sizes) of the paper, on any scenes.

use super::Progress;
use crate::bvh::{self, BuildParams, TreeReport};
use crate::golden::{gtu, raygen::Pinhole, wavefront, TniConfig, Tree};
use crate::scene::Scene;
use web_time::Instant;

/// What Table 1 is measured with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table1Settings {
    /// The frame's image size (the default: 480×300).
    pub width: u32,
    pub height: u32,
    /// Reflection depth of the frame (the paper: 2).
    pub depth: u32,
    /// Short-stack entries.
    pub stack: usize,
    /// Builds timed per configuration (the median is reported).
    pub builds: usize,
}

impl Default for Table1Settings {
    fn default() -> Self {
        Table1Settings { width: 480, height: 300, depth: 2, stack: 8, builds: 5 }
    }
}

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

/// One row of Table 1: a scene at one KT:KI ratio, its ratios to the 1:1 row, and the paper's.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Table1Row {
    pub scene: String,
    pub kt_ki: f32,
    pub prim_aabb: bool,
    pub avg_tris_per_leaf: f64,
    pub build_ms: f64,
    pub build_threads: usize,
    pub trv_steps_per_ray: f64,
    pub ist_steps_per_ray: f64,
    pub rays: u64,
    pub ratio_tris_per_leaf: f64,
    pub ratio_build_ms: f64,
    pub ratio_trv_steps: f64,
    pub ratio_ist_steps: f64,
    /// The paper's values (`None` for a scene the paper does not have).
    pub paper_avg_tris_per_leaf: Option<f64>,
    pub paper_build_ms: Option<f64>,
    pub paper_trv_steps_per_ray: Option<f64>,
    pub paper_ist_steps_per_ray: Option<f64>,
    pub paper_ratio_build_ms: Option<f64>,
    pub paper_ratio_trv_steps: Option<f64>,
    pub paper_ratio_ist_steps: Option<f64>,
}

/// One row of Fig. 8: a scene's tree at one KT:KI ratio.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Table8Row {
    pub scene: String,
    pub kt_ki: f32,
    pub prim_aabb: bool,
    pub nodes: usize,
    pub leaves: usize,
    pub node_bytes: u64,
    pub prim_aabb_bytes: u64,
    pub index_bytes: u64,
    pub tree_bytes: u64,
    pub tree_mb: f64,
}

/// A tree built `n` times (after one untimed build) and the median build time in ms.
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

/// Table 1: each scene's middle frame on trees of KT:KI 1, 2, 5 and 10.
pub fn table1(a: &Table1Settings, scenes: &[Scene], progress: &mut dyn Progress) -> Vec<Table1Row> {
    let mut rows = Vec::new();
    progress.begin((scenes.len() * 4) as u64);
    for s in scenes {
        let t = 0.5 * s.duration_s; // the middle frame, as in the paper
        let tris = s.triangles_at(t);
        let (eye, target, up, fov) = s.camera_at(t);
        let (w, h) = (a.width, a.height);
        let cam = Pinhole::new(eye, target, up, fov, w, h);
        let light = s.light.map(|l| glam::Vec3::from(l.position));
        let mut base: Option<(f64, f64, f64, f64)> = None;
        for kt in [1.0f32, 2.0, 5.0, 10.0] {
            progress.step(&format!("{} {kt}:1", s.name));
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
        }
    }
    rows
}

/// Fig. 8: each scene's tree at 1:1 and 5:1.
pub fn table8(scenes: &[Scene]) -> Vec<Table8Row> {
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
