//! Unit tests of the golden model's parts: the slab test, Wald's test against the f64 oracle,
//! the restart trail and the short stack, and the records of degenerate triangles.

use glam::{DVec3, Vec3};
use hart::golden::ray::{inv_dir, ray_box, Ray, ROBUST_FAR};
use hart::golden::trail::{RestartTrail, ShortStack, StackEntry};
use hart::golden::{ist, oracle, raygen};
use hart::records::{records, PrimAabb, TriAccel};
use hart::scene::rng::Rng;

fn slab(o: [f32; 3], d: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> Option<f32> {
    ray_box(o, inv_dir(d), 0.0, f32::INFINITY, lo, hi)
}

#[test]
fn slab_test_handles_axis_parallel_rays_and_signed_zeros() {
    let (lo, hi) = ([0.0; 3], [1.0; 3]);
    // Axis-parallel with ±0 components, inside and outside the slabs, and on a face plane.
    for z in [0.0f32, -0.0] {
        assert_eq!(slab([0.5, 0.5, -1.0], [z, z, 1.0], lo, hi), Some(1.0));
        assert_eq!(slab([0.5, 0.5, 2.0], [z, -z, -1.0], lo, hi), Some(1.0));
        assert_eq!(slab([1.5, 0.5, -1.0], [z, z, 1.0], lo, hi), None, "outside the x slab");
        assert!(slab([0.0, 0.5, -1.0], [z, z, 1.0], lo, hi).is_some(), "on the x = 0 face plane");
        assert!(slab([1.0, 1.0, -1.0], [z, z, 1.0], lo, hi).is_some(), "on an edge line");
        assert_eq!(slab([0.5, 0.5, 2.0], [z, z, 1.0], lo, hi), None, "box behind");
    }
    // Origin inside: entry at tmin.
    assert_eq!(slab([0.5; 3], [0.3, -0.2, 0.9], lo, hi), Some(0.0));
    // Grazing the top face from outside at y = 1 exactly.
    assert!(slab([-1.0, 1.0, 0.5], [1.0, 0.0, 0.0], lo, hi).is_some());
    // Degenerate (flat) box, as for an axis-aligned triangle.
    assert!(slab([0.5, -1.0, 0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 1.0]).is_some());
    // Tiny components are parallel axes too, on every adapter.
    assert!(inv_dir([0.0, -0.0, 1e-38]).iter().all(|x| x.is_infinite()));
    assert_eq!(inv_dir([1e-38, -0.0, 2.0]).map(f32::is_sign_negative), [false, true, false]);
    assert!(slab([1.0, 1.0, -1.0], [1e-38, -1e-38, 1.0], lo, hi).is_some(), "on an edge line, tiny components");
}

#[test]
fn slab_test_is_conservative_against_f64() {
    // Random boxes and rays: whenever the exact (f64) ray meets the box, so does the f32 test.
    let mut rng = Rng::new(3);
    let mut hits = 0;
    for _ in 0..100_000 {
        let c = Vec3::new(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-10.0, 10.0));
        let e = Vec3::new(rng.range(0.0, 2.0), rng.range(0.0, 2.0), rng.range(0.0, 2.0));
        let (lo, hi) = ((c - e).to_array(), (c + e).to_array());
        let o = Vec3::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0), rng.range(-20.0, 20.0));
        // Aim at a point on the box surface or just around it: grazing cases are common.
        let target = c + e * Vec3::new(rng.range(-1.05, 1.05), rng.range(-1.05, 1.05), rng.range(-1.05, 1.05));
        let d = (target - o).normalize();
        let (od, dd) = (o.as_dvec3(), d.as_dvec3());
        let inv = DVec3::ONE / dd;
        let (t0, t1) = ((DVec3::from(lo.map(f64::from)) - od) * inv, (DVec3::from(hi.map(f64::from)) - od) * inv);
        let exact = t0.min(t1).max_element().max(0.0) <= t1.max(t0).min_element();
        let got = slab(o.to_array(), d.to_array(), lo, hi).is_some();
        if exact {
            hits += 1;
            assert!(got, "missed a box the exact ray meets: o {o} d {d} box {lo:?} {hi:?}");
        }
    }
    assert!(hits > 30_000);
    let u = f64::from(f32::EPSILON) / 2.0;
    assert!(f64::from(ROBUST_FAR) >= 1.0 + 2.0 * (3.0 * u / (1.0 - 3.0 * u)), "ROBUST_FAR below 1 + 2γ₃");
}

fn rand_tri(rng: &mut Rng) -> [Vec3; 3] {
    let c = Vec3::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
    [0, 1, 2].map(|_| c + Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)))
}

#[test]
fn wald_matches_the_oracle_away_from_edges() {
    let mut rng = Rng::new(8);
    let (mut hits, mut near_edge) = (0, 0);
    for i in 0..20_000 {
        let v = rand_tri(&mut rng);
        let (p, a) = records(v, i);
        // Aim at a random barycentric point (sometimes outside), from a random origin.
        let (b, g) = (rng.range(-0.2, 1.0), rng.range(-0.2, 1.0));
        let q = v[0] + (v[1] - v[0]) * b + (v[2] - v[0]) * g;
        let o = Vec3::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0), rng.range(-20.0, 20.0));
        let ray = Ray::new(o, (q - o).normalize(), 0.0, f32::INFINITY);
        let w = ist::wald(&ray, f32::INFINITY, &p, &a);
        let x = oracle::watertight(o.as_dvec3(), ray.d().as_dvec3(), 0.0, f64::INFINITY, v.map(|p| p.as_dvec3()));
        let edge = oracle::edge_distance(q.as_dvec3(), v);
        if w.is_some() != x.is_some() {
            near_edge += 1;
            assert!(edge < 1e-4, "tri {i}: disagreement {edge} from an edge");
            continue;
        }
        if let (Some((t, beta, gamma)), Some((tx, bary))) = (w, x) {
            hits += 1;
            // f32 rounding of the plane equation at |o| + t, amplified by 1/cos at grazing incidence.
            let vd = v.map(|p| p.as_dvec3());
            let cos = (vd[1] - vd[0]).cross(vd[2] - vd[0]).normalize().dot(ray.d().as_dvec3().normalize()).abs();
            let tol = 1e-6 * (tx + o.abs().max_element() as f64) / cos.max(1e-3);
            assert!((t as f64 - tx).abs() <= tol, "tri {i}: t {t} vs {tx} (cos {cos})");
            // The barycentrics, compared as the points they name: their error is a position error
            // of the same kind, while in barycentric units it grows as the triangle gets thinner.
            let at = |b: f64, g: f64| vd[0] + (vd[1] - vd[0]) * b + (vd[2] - vd[0]) * g;
            let dp = (at(beta as f64, gamma as f64) - at(bary[1], bary[2])).length();
            assert!(dp <= 4.0 * tol, "tri {i}: barycentric point off by {dp} (cos {cos})");
        }
    }
    assert!(hits > 5000 && near_edge < 50, "hits {hits}, edge cases {near_edge}");
}

#[test]
fn degenerate_triangles_are_never_hit_and_never_nan() {
    let cases = [
        [Vec3::ZERO; 3],
        [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],             // collinear
        [Vec3::ONE, Vec3::ONE, Vec3::new(2.0, 1.0, 1.0)], // repeated vertex
        [Vec3::ZERO, Vec3::X * 1e-30, Vec3::Y * 1e-30],   // area underflows
    ];
    for (i, v) in cases.into_iter().enumerate() {
        let (p, a): (PrimAabb, TriAccel) = records(v, i as u32);
        assert!(a.is_degenerate(), "case {i} not marked");
        assert_eq!(a.id(), i as u32);
        let fields = [p.n_u, p.n_v, a.n_d, a.b_nu, a.b_nv, a.b_d, a.c_nu, a.c_nv, a.c_d];
        assert!(fields.iter().all(|x| x.is_finite()), "case {i}: {fields:?}");
        let ray = Ray::new(Vec3::new(0.5, 0.0, -1.0), Vec3::Z, 0.0, f32::INFINITY);
        assert!(ist::wald(&ray, f32::INFINITY, &p, &a).is_none());
    }
    let (_, a) = records([Vec3::ZERO, Vec3::X, Vec3::Y], 7);
    assert!(!a.is_degenerate() && a.k() == 2);
}

#[test]
fn restart_trail_pops_carry_through_finished_levels() {
    let mut t = RestartTrail::default();
    // Depth 3 finished with its level bit clear: next is the second child at depth 3.
    assert_eq!(t.pop(3), Some(3));
    assert!(t.is_set(3));
    // Finished again at depth 3 (now the second child): carries to depth 2.
    assert_eq!(t.pop(3), Some(2));
    assert!(t.is_set(2) && !t.is_set(3));
    // Bits below the finished level are cleared before the carry.
    t.set(5);
    t.set(6);
    assert_eq!(t.pop(4), Some(4));
    assert!(!t.is_set(5) && !t.is_set(6));
    // All levels finished: carry out of the root.
    let mut full = RestartTrail(u32::MAX);
    assert_eq!(full.pop(32), None);
    let mut one = RestartTrail(RestartTrail::bit(1));
    assert_eq!(one.pop(1), None);
    assert_eq!(RestartTrail::bit(32), 1);
}

#[test]
fn short_stack_discards_its_bottom_entry() {
    let e = |d| StackEntry { link: d * 10, meta: 0, depth: d };
    let mut s = ShortStack::new(2);
    assert!(!s.push(e(1)) && !s.push(e(2)));
    assert!(s.push(e(3)), "third push must discard");
    assert_eq!((s.pop(), s.pop(), s.pop()), (Some(e(3)), Some(e(2)), None));
    let mut z = ShortStack::new(0);
    assert!(z.push(e(1)));
    assert_eq!(z.pop(), None);
    let mut s = ShortStack::new(8);
    for d in 1..=20 {
        s.push(e(d));
    }
    assert_eq!(s.len(), 8);
    assert_eq!(s.pop(), Some(e(20)));
    let mut last = 20;
    while let Some(x) = s.pop() {
        assert_eq!(x.depth, last - 1);
        last = x.depth;
    }
    assert_eq!(last, 13);
}

#[test]
fn secondary_ray_origins_leave_the_surface_at_every_scale() {
    // A triangle in the plane z = c at scales from 1e-6 to 1e7 from the origin: rays leaving
    // from a hit point with the robust offset never hit their own triangle again.
    let mut rng = Rng::new(4);
    for scale in [1e-6f32, 1.0, 1e3, 1e5, 1e7] {
        for _ in 0..2000 {
            let c = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * scale;
            let v =
                [c, c + Vec3::new(scale, 0.1 * scale, 0.2 * scale), c + Vec3::new(0.3 * scale, scale, -0.1 * scale)];
            let (p, a) = records(v, 0);
            let q = v[0] + (v[1] - v[0]) * 0.3 + (v[2] - v[0]) * 0.3;
            // An incoming ray from a random side, the facing normal, and both secondary rays.
            let d_in = rng.unit_vector();
            let n = raygen::facing(raygen::normal(&p, &a), d_in);
            let r = raygen::reflection_ray(q, n, d_in, raygen::Offset::Robust);
            assert!(r.d().dot(n) > 0.0);
            assert!(ist::wald(&r, f32::INFINITY, &p, &a).is_none(), "reflection self-hit at scale {scale}");
            let light = q + (n + rng.in_unit_ball() * 0.5) * (10.0 * scale);
            if let Some(s) = raygen::shadow_ray(q, n, light, raygen::Offset::Robust) {
                assert!(ist::wald(&s, s.tmax, &p, &a).is_none(), "shadow self-hit at scale {scale}");
            }
        }
    }
}
