//! The golden T&I unit: the short-stack restart-trail FSM against an independent full-stack
//! traversal (bit-identical closest hits for every stack size), and against the f64 watertight
//! oracle (hit/miss and triangle agreement, disagreements only next to edges).

mod common;

use common::{camera_rays, random_rays, Frame};
use glam::Vec3;
use hart::bvh::{BuildParams, Preset};
use hart::golden::{oracle, reference, tni, wavefront, Ray, RayKind, TniConfig};
use hart::scene;
use rayon::prelude::*;

/// Camera rays, shadow rays from their hits, and random rays: at least 100K in all.
fn ray_mix(s: &scene::Scene, f: &Frame, t: f32) -> (Vec<Ray>, Vec<Ray>) {
    let cam = camera_rays(s, t, 240, 160);
    let (lo, hi) = f.bounds();
    let mut closest = cam.clone();
    closest.extend(random_rays(lo, hi, 70_000, 11));
    let light = Vec3::from(s.light.unwrap().position);
    let cfg = TniConfig::default();
    let hits = wavefront::trace_wave(&cam, RayKind::Closest, &f.tree(), &cfg);
    let (shadow, _) = wavefront::secondary(&cam, &hits, &f.tree(), Some(light));
    (closest, shadow)
}

#[test]
fn restart_trail_equals_full_stack_for_every_stack_size() {
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let presets: &[Preset] = if name == "lion" { &[Preset::Hart] } else { &[Preset::Hart, Preset::Baseline] };
        for &preset in presets {
            let p = BuildParams { parallel: true, ..BuildParams::preset(preset) };
            let f = Frame::of(&s, t, &p);
            let tree = f.tree();
            let (closest, shadow) = ray_mix(&s, &f, t);
            assert!(closest.len() + shadow.len() >= 100_000);
            let want_c: Vec<_> =
                closest.par_iter().map(|r| reference::trace(r, RayKind::Closest, &tree, p.prim_aabb)).collect();
            let want_s: Vec<_> =
                shadow.par_iter().map(|r| reference::trace(r, RayKind::Shadow, &tree, p.prim_aabb)).collect();
            for stack_size in [0, 1, 2, 8] {
                let cfg = TniConfig { stack_size, prim_aabb: p.prim_aabb, ..Default::default() };
                let restarts: u64 = closest
                    .par_iter()
                    .zip(&want_c)
                    .enumerate()
                    .map(|(i, (r, want))| {
                        let (got, st) = tni::trace(*r, RayKind::Closest, &tree, &cfg, &mut ());
                        let same = match (got, want) {
                            (None, None) => true,
                            (Some(a), Some(b)) => a.t.to_bits() == b.t.to_bits() && a.id == b.id,
                            _ => false,
                        };
                        assert!(same, "{name} {preset:?} stack {stack_size}: closest ray {i} {r:?}: {got:?} vs full stack {want:?}");
                        st.restarts as u64
                    })
                    .sum();
                shadow.par_iter().zip(&want_s).enumerate().for_each(|(i, (r, want))| {
                    let (got, _) = tni::trace(*r, RayKind::Shadow, &tree, &cfg, &mut ());
                    assert_eq!(got.is_some(), want.is_some(), "{name} stack {stack_size}: shadow ray {i}");
                    assert_eq!(got.map(|h| h.id), want.map(|h| h.id), "{name} stack {stack_size}: shadow ray {i}");
                });
                if stack_size == 0 {
                    assert!(restarts > 0, "{name}: a stack of 0 must restart");
                }
            }
        }
    }
}

/// Rays that disagree with the oracle must pass within this distance of an edge of the triangle
/// either side hit, relative to the size of the hit point's coordinates and scaled by the cosine
/// of the incidence angle: Wald's test computes t, then the hit point and its barycentrics in
/// f32 from coordinates of that size, a few roundings each, and an error in t moves the hit
/// point along the ray by 1/cos as much across the triangle. 2^-19 allows a condition factor
/// of 16 over one ulp (the worst seen on the built-in scenes is about 4). The one
/// other legitimate disagreement is a tie in depth — two surfaces crossing at the hit point
/// (tumbling fragments interpenetrate) — where f32 rounding of t picks the winner.
const EDGE_TOL: f64 = 1.0 / (1 << 19) as f64;

#[test]
fn golden_agrees_with_the_f64_oracle_on_primary_rays() {
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let p = BuildParams { parallel: true, ..BuildParams::default() };
        let f = Frame::of(&s, t, &p);
        let mut rays = camera_rays(&s, t, 320, 200);
        let primary = rays.len();
        // And rays from the eye aimed exactly at edge midpoints and vertices of the mesh: where
        // Wald's test and the watertight one may differ.
        let eye = s.camera_at(t).0;
        rays.extend(f.tris.iter().step_by(f.tris.len() / 8000 + 1).flat_map(|v| {
            [(v[0] + v[1]) * 0.5, v[2]].map(|q| Ray::new(eye, (q - eye).normalize(), 0.0, f32::INFINITY))
        }));
        let cfg = TniConfig::default();
        // Each disagreement: (relative edge distance, whether both hit at the same depth).
        let res: Vec<Option<(f64, bool)>> = rays
            .par_iter()
            .map(|r| {
                let (g, _) = tni::trace(*r, RayKind::Closest, &f.tree(), &cfg, &mut ());
                let o = oracle::traverse(r, RayKind::Closest, &f.bvh.nodes, &f.bvh.perm, &f.tris);
                if g.map(|h| h.id) == o.map(|h| h.id) {
                    return None;
                }
                // Each side's hit point and its distance to the nearest edge of its triangle;
                // the side that is wrong hit (or missed) next to an edge, so take the smaller.
                let side = |t: f64, id: u32| {
                    let pt = r.o().as_dvec3() + r.d().as_dvec3() * t;
                    let v = f.tris[id as usize].map(|p| p.as_dvec3());
                    let cos =
                        (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero().dot(r.d().as_dvec3().normalize()).abs();
                    oracle::edge_distance(pt, f.tris[id as usize]) * cos.max(1e-3) / pt.abs().max_element().max(1.0)
                };
                let dg = g.map(|h| side(h.t as f64, h.id)).unwrap_or(f64::INFINITY);
                let dor = o.map(|h| side(h.t, h.id)).unwrap_or(f64::INFINITY);
                let tie = match (g, o) {
                    (Some(a), Some(b)) => (a.t as f64 - b.t).abs() <= 1e-5 * b.t,
                    _ => false,
                };
                Some((dg.min(dor), tie))
            })
            .collect();
        let bad_primary = res[..primary].iter().filter(|r| r.is_some()).count();
        let frac = 1.0 - bad_primary as f64 / primary as f64;
        let bad: Vec<(f64, bool)> = res.iter().flatten().copied().collect();
        let ties = bad.iter().filter(|b| b.0 > EDGE_TOL && b.1).count();
        let worst = bad.iter().filter(|b| !b.1).map(|b| b.0).fold(0.0, f64::max);
        eprintln!(
            "{name}: {bad_primary} of {primary} primary rays disagree with the oracle ({:.4}% agree); \
             {} of {} rays aimed at edges and vertices, {ties} of them two surfaces at one depth \
             away from edges; worst relative edge distance of the rest {worst:.3e}",
            100.0 * frac,
            bad.len() - bad_primary,
            rays.len() - primary
        );
        assert!(frac >= 0.9999, "{name}: only {:.4}% agree", 100.0 * frac);
        assert!(worst <= EDGE_TOL, "{name}: a disagreement {worst:.3e} from an edge (> {EDGE_TOL:.3e})");
    }
}

#[test]
fn oracle_traversal_equals_brute_force() {
    let s = scene::spec::load("cloth").unwrap();
    let f = Frame::of(&s, 1.0, &BuildParams::default());
    let (lo, hi) = f.bounds();
    let mut rays = camera_rays(&s, 1.0, 80, 50);
    rays.extend(random_rays(lo, hi, 1000, 5));
    let n = rays
        .par_iter()
        .filter(|r| {
            let a = oracle::traverse(r, RayKind::Closest, &f.bvh.nodes, &f.bvh.perm, &f.tris);
            let b = oracle::brute_force(r, RayKind::Closest, &f.tris);
            assert_eq!(a.map(|h| (h.id, h.t.to_bits())), b.map(|h| (h.id, h.t.to_bits())), "{r:?}");
            a.is_some()
        })
        .count();
    assert!(n > 300, "too few hits to mean anything: {n}");
}
