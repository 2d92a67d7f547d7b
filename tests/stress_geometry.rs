//! Stress catalogue, geometry: generated scenes with a stated expected outcome, each run
//! on the golden model and on the GPU (emulate and fast), against the f64 watertight oracle.

mod common;

use common::stress::{check, device, golden, icosphere, ist_configs, rays_through, soup, square_rays};
use common::Frame;
use glam::Vec3;
use hart::bvh::{BuildParams, TRAIL_WIDTH};
use hart::golden::{Ist, Ray, RayKind, TniConfig};

fn params() -> BuildParams {
    BuildParams { parallel: true, ..BuildParams::default() }
}

/// Degenerate triangles (a point, three collinear points, a repeated vertex; exact in f32, so
/// their cross products are exactly zero) mixed with a grid of normal ones, lying just in front
/// of it. Expected: the GTU marks them, no ray ever hits one, and every ray hits the grid
/// triangle the oracle hits.
#[test]
fn degenerate_triangles_are_never_hit() {
    let mut tris = Vec::new();
    let mut degenerate = Vec::new();
    let n = 16;
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f32 / 8.0 - 1.0, j as f32 / 8.0 - 1.0);
            let q = |a: f32, b: f32| Vec3::new(x + a / 8.0, y + b / 8.0, 0.0);
            tris.push([q(0., 0.), q(1., 0.), q(1., 1.)]);
            tris.push([q(0., 0.), q(1., 1.), q(0., 1.)]);
            let z = 0.015625;
            let p = Vec3::new(x + 0.0625, y + 0.0625, z);
            let e = Vec3::new(0.03125, 0.0, 0.0);
            for d in [
                [p, p, p],
                [p, p + e, p + e * 2.0],
                [p, p, p + Vec3::Y * 0.03125],
                [p - Vec3::Z * 0.5, p, p + Vec3::Z * 0.25],
            ] {
                degenerate.push(tris.len() as u32);
                tris.push(d);
            }
        }
    }
    let f = Frame::new(tris, &params());
    assert!(degenerate.iter().all(|&id| f.accs[f.bvh.perm.iter().position(|&p| p == id).unwrap()].is_degenerate()));
    let rays = square_rays(Vec3::new(0.1, 0.2, 3.0), Vec3::ZERO, 1.0, 96);
    let mut dev = device();
    for cfg in ist_configs() {
        let (acc, g) = check(&format!("degenerate {:?}", cfg.ist), &f, &rays, RayKind::Closest, &cfg, &mut dev);
        let hit_ids: Vec<u32> = g.iter().filter_map(|(h, _)| h.map(|h| h.id)).collect();
        assert!(hit_ids.len() > rays.len() * 9 / 10, "the grid is hit");
        assert!(hit_ids.iter().all(|id| !degenerate.contains(id)), "{:?}: a degenerate triangle was hit", cfg.ist);
        assert_eq!(acc.id_mismatch_off_edge, 0, "{:?}: {acc:?}", cfg.ist);
        eprintln!("degenerate {:?}: {acc:?}", cfg.ist);
    }
}

/// A sphere of unit-size triangles (radius 8, 1,280 triangles) seen from 3 radii away, placed
/// at offsets 0, 1e5 and 1e7 and scaled to radii 1e-6 and 1e6. Expected, against the oracle on
/// the same f32 vertices and rays:
/// - watertight IST: no disagreement away from edges anywhere, and t within 2^-18 relative: it
///   subtracts the ray origin from the vertices first (exact for nearby f32 values), so its
///   error is a few roundings of the hit distance, at any offset and scale (at 1e7, for 99% of
///   the rays: see below);
/// - Wald's IST: exact as well at the origin at every scale; at an offset its plane equation
///   subtracts numbers of the offset's size, so its t error grows as offset / t (bound below),
///   which the table printed by this test shows.
#[test]
fn far_tiny_and_huge_geometry() {
    let mut dev = device();
    let eps = f32::EPSILON as f64;
    let mut failures = Vec::new();
    for (offset, radius) in [(0.0, 8.0), (1e5, 8.0), (1e7, 8.0), (0.0, 1e-6), (0.0, 1e6)] {
        let c = Vec3::splat(offset);
        let (v, idx) = icosphere(3, c, radius);
        let f = Frame::new(soup(&v, &idx), &params());
        let eye = c + Vec3::new(0.3, 0.2, 3.0) * radius;
        let rays = square_rays(eye, c, 1.2 * radius, 64);
        for cfg in ist_configs() {
            let what = format!("offset {offset:e} radius {radius:e} {:?}", cfg.ist);
            let (acc, g) = check(&what, &f, &rays, RayKind::Closest, &cfg, &mut dev);
            let hits = g.iter().filter(|(h, _)| h.is_some()).count();
            eprintln!("{what}: {hits} hits, {acc:?}");
            assert!(hits > rays.len() / 3, "{what}: the sphere is hit");
            // Every disagreement is at an edge (ties and rounding there are not errors).
            if acc.id_mismatch_off_edge != 0 {
                failures.push(format!("{what}: off-edge disagreements {acc:?}"));
            }
            let (stat, value, bound) = match cfg.ist {
                // At 1e7 an f32 step is a whole unit: the sphere's vertices snap to an integer
                // lattice, faces coincide, and the edge ties among them (hundreds, all at edges)
                // give the largest differences; the bound then holds for 99% of the rays.
                Ist::Watertight if offset >= 1e7 => ("p99", acc.t_rel_err_p99, 1.0 / (1u64 << 18) as f64),
                Ist::Watertight => ("max", acc.t_rel_err_max, 1.0 / (1u64 << 18) as f64),
                // Cancellation of terms of size |offset| + radius in a distance of ~3 radii,
                // times the few roundings of the plane equation; the 1% of rays left out are the
                // grazing ones, where the error grows further as 1 / cos(angle of incidence).
                Ist::Wald => ("p99", acc.t_rel_err_p99, 64.0 * eps * (1.0 + offset as f64 / radius as f64)),
            };
            if value > bound {
                failures.push(format!("{what}: t error {stat} {value:e} over {bound:e}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Rays along the axes (±x, ±y, ±z, with -0.0 in the other components) and in the axis planes,
/// into a closed sphere from outside and from inside. Expected: no NaN anywhere (the slab test
/// handles infinite reciprocals), every ray hits (the sphere is closed around or in front of
/// it), and the hits are the oracle's.
#[test]
fn axis_parallel_rays() {
    let (v, idx) = icosphere(2, Vec3::new(0.25, -0.5, 1.0), 2.0);
    let f = Frame::new(soup(&v, &idx), &params());
    let c = Vec3::new(0.25, -0.5, 1.0);
    let mut rays = Vec::new();
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut d = [-0.0f32; 3];
            d[axis] = sign;
            let dir = Vec3::from(d);
            for k in 0..200 {
                let a = k as f32 * 0.0317;
                let mut off = Vec3::new(a.cos(), a.sin(), (a * 1.7).sin()) * (k as f32 / 200.0);
                off[axis] = 0.0;
                // From outside, in front of the sphere; and from its centre region.
                rays.push(Ray::new(c + off - dir * 5.0, dir, 0.0, f32::INFINITY));
                rays.push(Ray::new(c + off * 0.5, dir, 0.0, f32::INFINITY));
            }
            // In an axis plane: two zero components.
            let mut p = [0.0f32; 3];
            p[(axis + 1) % 3] = sign * 0.7;
            rays.push(Ray::new(c + Vec3::from(p) - dir * 5.0, dir, 0.0, f32::INFINITY));
        }
    }
    let mut dev = device();
    for cfg in ist_configs() {
        for kind in [RayKind::Closest, RayKind::Shadow] {
            let what = format!("axis-parallel {:?} {kind:?}", cfg.ist);
            let (acc, g) = check(&what, &f, &rays, kind, &cfg, &mut dev);
            let misses = g.iter().filter(|(h, _)| h.is_none()).count();
            eprintln!("{what}: {misses} misses, {acc:?}");
            assert_eq!(acc.id_mismatch_off_edge, 0, "{what}: {acc:?}");
            if cfg.ist == Ist::Watertight {
                assert_eq!(misses, 0, "{what}: a ray leaked out of the closed sphere");
            }
        }
    }
}

/// 120 triangles whose sizes halve from one to the next (a binned SAH splits off one or two per
/// level): the unconstrained tree would be about a hundred levels deep, more than the restart trail's
/// 32 bits. Expected: the builder caps every leaf at the trail's width (or a smaller cap asked
/// for), every triangle is in the tree once, and traversal with stacks 0, 1 and 8 gives the
/// oracle's hits.
#[test]
fn a_tree_deeper_than_the_trail_is_capped() {
    let tris: Vec<[Vec3; 3]> = (0..40)
        .map(|i| {
            // Triangle i covers x in [s, 1.4 s] with s = 2^(60 - 3i): no two overlap, and each
            // centroid is 8 times nearer the origin than the last, so the 16 bins split off one
            // or two per level.
            let x = 2f32.powi(60 - 3 * i);
            [Vec3::new(x, 0.0, 0.0), Vec3::new(x * 1.4, 0.0, 0.0), Vec3::new(x, x, 0.0)]
        })
        .collect();
    let mut dev = device();
    for max_depth in [TRAIL_WIDTH, 8] {
        let p = BuildParams { max_depth, ..params() };
        let f = Frame::new(tris.clone(), &p);
        // Equal: the cap was needed (the SAH would have gone deeper), and it held.
        assert_eq!(f.bvh.depth(), max_depth, "depth against the cap");
        let mut seen = f.bvh.perm.clone();
        seen.sort();
        assert!(seen.iter().enumerate().all(|(i, &p)| p == i as u32), "the leaves hold every triangle once");
        let rays = rays_through(Vec3::new(0.3, 0.2, 1.0), Vec3::new(0.0, 0.0, 0.0), Vec3::X * 1.5, Vec3::Y, 64, 64);
        for stack_size in [0, 1, 8] {
            let cfg = TniConfig { stack_size, ..Default::default() };
            let what = format!("deep tree, cap {max_depth}, stack {stack_size}");
            let (acc, _) = check(&what, &f, &rays, RayKind::Closest, &cfg, &mut dev);
            eprintln!("{what}: depth {}, {acc:?}", f.bvh.depth());
            assert_eq!(acc.id_mismatch_off_edge + acc.hit_miss, 0, "{what}: {acc:?}");
        }
    }
}

/// Many overlapping triangles in a slab seen edge-on, so that nearly every inner node has both
/// children hit: a stack of 1 overflows on almost every push. Expected: entries are discarded
/// and the restart trail brings the ray back (restarts), and the hits are those of stack 8 and
/// of the oracle.
#[test]
fn a_stack_of_one_overflows_and_the_trail_recovers() {
    let mut rng = hart::scene::rng::Rng::new(7);
    let tris: Vec<[Vec3; 3]> = (0..4000)
        .map(|_| {
            let c = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            [0, 1, 2].map(|_| c + Vec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.3, 0.3)))
        })
        .collect();
    let f = Frame::new(tris, &params());
    let rays = square_rays(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 1.0, 48);
    let mut dev = device();
    let deep = golden(&f, &rays, RayKind::Closest, &TniConfig::default());
    let cfg = TniConfig { stack_size: 1, ..Default::default() };
    let (acc, one) = check("stack 1", &f, &rays, RayKind::Closest, &cfg, &mut dev);
    let discards: u64 = one.iter().map(|(_, s)| s.discards as u64).sum();
    let restarts: u64 = one.iter().map(|(_, s)| s.restarts as u64).sum();
    let pushes_overflowed = one.iter().filter(|(_, s)| s.discards > 0).count();
    eprintln!(
        "stack 1: {discards} discards, {restarts} restarts, {pushes_overflowed} of {} rays overflowed",
        rays.len()
    );
    assert!(pushes_overflowed * 10 >= rays.len() * 9, "the stack of 1 overflows on (nearly) every ray");
    assert!(restarts > discards / 4, "the trail restarts after discards");
    for (i, ((a, _), (b, _))) in one.iter().zip(&deep).enumerate() {
        assert_eq!(a.map(|h| (h.id, h.t.to_bits())), b.map(|h| (h.id, h.t.to_bits())), "ray {i}: stack 1 vs stack 8");
    }
    assert_eq!(acc.id_mismatch_off_edge, 0, "{acc:?}");
}
