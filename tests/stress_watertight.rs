//! Stress catalogue, leaks: rays through the shared edges and vertices of closed
//! meshes. A ray from outside aimed at a point of a closed surface must hit it (at that point
//! or before), and so must a ray from inside; a miss is a leak. Expected: the watertight IST
//! leaks nowhere (golden model and GPU); Wald's test leaks where rounding opens a gap between
//! two triangles, and the count is reported — the same on the GPU as on the golden model.

mod common;

use common::stress::{golden, gpu, icosphere, soup};
use common::Frame;
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::golden::{Ist, Ray, RayKind, TniConfig};
use hart::gpu::tni::{KernelKind, Tni};
use hart::scene::rng::Rng;

/// A closed box of `n`×`n` quads per face (shared vertices), centre `c`, half-size `h`.
fn box_mesh(n: u32, c: Vec3, h: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v: Vec<Vec3> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut f = Vec::new();
    let mut id = |p: [i32; 3], v: &mut Vec<Vec3>| -> u32 {
        *index.entry(p).or_insert_with(|| {
            v.push(c + Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) * (h / n as f32));
            v.len() as u32 - 1
        })
    };
    let n = n as i32;
    for axis in 0..3 {
        for side in [-n, n] {
            for i in -n..n {
                for j in -n..n {
                    let q = |a: i32, b: i32| {
                        let mut p = [0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = a;
                        p[(axis + 2) % 3] = b;
                        p
                    };
                    let (a, b, cc, d) = (q(i, j), q(i + 1, j), q(i + 1, j + 1), q(i, j + 1));
                    let (a, b, cc, d) = (id(a, &mut v), id(b, &mut v), id(cc, &mut v), id(d, &mut v));
                    f.push([a, b, cc]);
                    f.push([a, cc, d]);
                }
            }
        }
    }
    (v, f)
}

/// Rays at the mesh's vertices, edge midpoints and random points of its edges: a quarter from
/// the centre, the others from outside, from a point 3 bounding radii out along the direction
/// from the centre tilted by up to about 27 degrees. Both kinds cross the surface at a steep
/// angle, so a miss is a leak: a ray that only grazes the surface at a silhouette may miss it in
/// f32 without any gap between triangles (the rounding decides which side of the silhouette it
/// passes), and such rays are not made here.
fn edge_rays(v: &[Vec3], f: &[[u32; 3]], c: Vec3, r: f32, seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    let mut targets: Vec<Vec3> = v.to_vec();
    for t in f {
        for k in 0..3 {
            let (a, b) = (v[t[k] as usize], v[t[(k + 1) % 3] as usize]);
            targets.push((a + b) * 0.5);
            targets.push(a + (b - a) * rng.f32());
        }
    }
    targets
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let out = ((p - c).normalize() + rng.unit_vector() * 0.5).normalize();
            let o = if i % 4 == 3 { c } else { p + out * (3.0 * r) };
            Ray::new(o, (p - o).normalize(), 0.0, f32::INFINITY)
        })
        .collect()
}

#[test]
fn rays_through_shared_edges_and_vertices_leak_only_with_wald() {
    let dev = common::gpu();
    let mut tni = dev.as_ref().map(|ctx| Tni::new(ctx).unwrap());
    let c = Vec3::new(0.3, -0.2, 0.1);
    let meshes = [
        ("icosphere", icosphere(4, c, 1.0), 1.0),
        ("box", box_mesh(12, c, 0.8), 0.8 * 3f32.sqrt()),
        ("far icosphere", icosphere(3, c + Vec3::splat(1000.0), 1.0), 1.0),
    ];
    let mut report = Vec::new();
    for (name, (v, f), r) in meshes {
        let center = v.iter().copied().sum::<Vec3>() / v.len() as f32;
        let frame = Frame::new(soup(&v, &f), &BuildParams { parallel: true, ..BuildParams::default() });
        let rays = edge_rays(&v, &f, center, r, 11);
        for ist in [Ist::Wald, Ist::Watertight] {
            for kind in [RayKind::Closest, RayKind::Shadow] {
                let cfg = TniConfig { ist, ..Default::default() };
                let g = golden(&frame, &rays, kind, &cfg);
                let leaks = g.iter().filter(|(h, _)| h.is_none()).count();
                let gpu_leaks = match (dev.as_ref(), tni.as_mut()) {
                    (Some(ctx), Some(t)) => {
                        let em = gpu(ctx, t, &frame, &rays, kind, &cfg, KernelKind::Emulate);
                        let fast = gpu(ctx, t, &frame, &rays, kind, &cfg, KernelKind::Fast);
                        let (a, b) = (
                            em.iter().filter(|x| x.0.is_none()).count(),
                            fast.iter().filter(|x| x.0.is_none()).count(),
                        );
                        assert_eq!(
                            (a, b),
                            (leaks, leaks),
                            "{name} {ist:?} {kind:?}: GPU leaks (emulate, fast) vs golden"
                        );
                        Some(a)
                    }
                    _ => None,
                };
                report.push(format!(
                    "{name:>14} {:>10} {kind:?}: {leaks} leaks of {} rays (GPU {gpu_leaks:?})",
                    ist.name(),
                    rays.len()
                ));
                match ist {
                    Ist::Watertight => assert_eq!(leaks, 0, "{name} {kind:?}: the watertight IST leaked"),
                    // The rays are hard enough to show the difference.
                    Ist::Wald => {
                        assert!(leaks > 0, "{name} {kind:?}: Wald's test leaked nowhere; the rays test nothing")
                    }
                }
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}
