//! Accuracy against the f64 watertight oracle (`golden::oracle`): the first part of the
//! accuracy harness. Compares a configuration's hits with the oracle's on the same rays
//! (hit/miss and triangle agreement, disagreements near an edge told apart from the others,
//! relative t error), and images with an oracle-shaded reference (RMSE, PSNR, differing pixels)
//! rendered by [`OracleBackend`]: the CPU wavefront with every wave traced by the oracle.

use crate::golden::oracle::{edge_distance, traverse};
use crate::golden::shade::{FrameNormals, Path, ShadeScene};
use crate::golden::unit::UnitReport;
use crate::golden::{Hit, Ray, RayKind, RayStats};
use crate::render::cpu::{wavefront, SHADE_CHUNK};
use crate::render::{Backend, FrameImage, FrameInput, GtuStats, RenderSettings, WaveKind};
use glam::Vec3;
use rayon::prelude::*;

/// How a wave's hits compare with the oracle's.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct HitAccuracy {
    pub rays: u64,
    /// Rays one side hits and the other misses (for shadow rays: occlusion differs).
    pub hit_miss: u64,
    /// Closest-hit rays both hit, on different triangles.
    pub id_mismatch: u64,
    /// Disagreements (either kind) farther than the edge tolerance from every edge involved:
    /// these are errors, not ties or leaks at shared edges.
    pub id_mismatch_off_edge: u64,
    pub t_rel_err_max: f64,
    pub t_rel_err_p99: f64,
}

/// The distance, relative to the hit point's magnitude, under which a disagreement counts as
/// "at an edge": f32 rounding of a point on the triangle is about 2^-24 of its coordinates,
/// and Wald's test adds a few such errors.
pub const EDGE_TOLERANCE: f64 = 1.0 / (1u64 << 19) as f64;

/// Compares `got` (the hits of `rays`) with the oracle's on `tris` (scene order) over a tree.
pub fn hit_accuracy(
    rays: &[Ray],
    kind: RayKind,
    got: &[Option<Hit>],
    nodes: &[crate::bvh::Node],
    perm: &[u32],
    tris: &[[Vec3; 3]],
) -> HitAccuracy {
    let per: Vec<(u8, f64)> = rays
        .par_iter()
        .zip(got)
        .map(|(r, g)| {
            let want = traverse(r, kind, nodes, perm, tris);
            let o = r.o().as_dvec3();
            let d = r.d().as_dvec3();
            let near_edge = |t: f64, id: u32| {
                let p = o + d * t;
                edge_distance(p, tris[id as usize]) <= EDGE_TOLERANCE * p.abs().max_element().max(1.0)
            };
            match (g, want) {
                (None, None) => (0, 0.0),
                // Any-hit rays agree when both are occluded, by whichever triangle.
                (Some(_), Some(_)) if kind == RayKind::Shadow => (0, 0.0),
                (Some(g), Some(w)) => {
                    let rel = ((g.t as f64 - w.t) / w.t.abs().max(1e-30)).abs();
                    if g.id == w.id {
                        (0, rel)
                    } else if near_edge(w.t, w.id) || near_edge(g.t as f64, g.id) {
                        (2, rel)
                    } else {
                        (3, rel)
                    }
                }
                (Some(g), None) => (if near_edge(g.t as f64, g.id) { 1 } else { 4 }, 0.0),
                (None, Some(w)) => (if near_edge(w.t, w.id) { 1 } else { 4 }, 0.0),
            }
        })
        .collect();
    let mut a = HitAccuracy { rays: rays.len() as u64, ..Default::default() };
    let mut errs: Vec<f64> = Vec::with_capacity(per.len());
    for &(code, rel) in &per {
        match code {
            1 => a.hit_miss += 1,
            2 => a.id_mismatch += 1,
            3 => {
                a.id_mismatch += 1;
                a.id_mismatch_off_edge += 1
            }
            4 => {
                a.hit_miss += 1;
                a.id_mismatch_off_edge += 1
            }
            _ => {}
        }
        if code == 0 || code == 2 || code == 3 {
            errs.push(rel);
        }
    }
    errs.sort_by(f64::total_cmp);
    a.t_rel_err_max = errs.last().copied().unwrap_or(0.0);
    a.t_rel_err_p99 = errs.get(errs.len().saturating_sub(1) * 99 / 100).copied().unwrap_or(0.0);
    a
}

/// How two images compare, on their 8-bit sRGB values.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ImageError {
    pub rmse: f64,
    /// Peak signal-to-noise ratio in dB (infinite for equal images).
    pub psnr: f64,
    pub differing_pixels: u64,
}

pub fn image_error(a: &FrameImage, b: &FrameImage) -> ImageError {
    let (pa, pb) = (a.srgb8(), b.srgb8());
    let se: f64 = pa.iter().zip(&pb).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum();
    let mse = se / pa.len().max(1) as f64;
    let differing = pa.chunks_exact(3).zip(pb.chunks_exact(3)).filter(|(x, y)| x != y).count() as u64;
    ImageError {
        rmse: mse.sqrt(),
        psnr: if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() },
        differing_pixels: differing,
    }
}

/// The reference renderer: the CPU wavefront, every wave traced by the f64 watertight oracle
/// on the frame's original triangles (shading reads the same records as every backend).
pub struct OracleBackend;

impl Backend for OracleBackend {
    fn label(&self) -> String {
        "oracle (f64 watertight)".into()
    }

    fn render(&mut self, input: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
        let mut bvh = (*input.topology.bvh).clone();
        let (prims, accs) = crate::golden::gtu::update(&mut bvh, input.tris);
        let mut slot = vec![0u32; bvh.perm.len()];
        for (i, &id) in bvh.perm.iter().enumerate() {
            slot[id as usize] = i as u32;
        }
        let smooth = input.smooth_normals(s.normals);
        let f = ShadeScene {
            tree: crate::golden::Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &[] },
            tri_material: input.tri_material,
            materials: input.materials,
            light: input.light,
            normals: smooth.as_ref().map(FrameNormals::view),
        };
        let (nodes, perm, tris) = (&bvh.nodes, &bvh.perm, input.tris);
        let tracer = |rays: &[Ray], _: &[Path], wave: WaveKind, _: &ShadeScene, _: &RenderSettings| {
            let kind = wave.ray_kind();
            let res: Vec<(Option<Hit>, RayStats)> = rays
                .par_iter()
                .map(|r| {
                    let h = traverse(r, kind, nodes, perm, tris).map(|w| Hit {
                        t: w.t as f32,
                        prim: slot[w.id as usize],
                        id: w.id,
                        beta: w.bary[1] as f32,
                        gamma: w.bary[2] as f32,
                    });
                    (h, RayStats::default())
                })
                .collect();
            (res, None::<UnitReport>)
        };
        let settings = RenderSettings { counters: false, ..*s };
        Ok(wavefront(input, &settings, &f, GtuStats::default(), &tracer, SHADE_CHUNK))
    }
}
