//! Shared pieces of the stress catalogue (`tests/stress_*.rs`): generated meshes, tracing a
//! frame on the golden model and on the GPU, and the comparison of the two.

use super::Frame;
use glam::Vec3;
use hart::accuracy::{hit_accuracy, HitAccuracy};
use hart::golden::{tni, Hit, Ray, RayKind, RayStats, TniConfig};
use hart::gpu::tni::{KernelKind, Tni};
use hart::gpu::GpuContext;
use rayon::prelude::*;
use std::collections::HashMap;

/// A closed icosphere: `subdiv` midpoint subdivisions of an icosahedron, vertices shared (each
/// position is stored once, so neighbouring triangles see bit-identical shared vertices).
pub fn icosphere(subdiv: u32, center: Vec3, radius: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1., t, 0.),
        (1., t, 0.),
        (-1., -t, 0.),
        (1., -t, 0.),
        (0., -1., t),
        (0., 1., t),
        (0., -1., -t),
        (0., 1., -t),
        (t, 0., -1.),
        (t, 0., 1.),
        (-t, 0., -1.),
        (-t, 0., 1.),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdiv {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut m = |a: u32, b: u32, v: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                v.len() as u32 - 1
            })
        };
        f = f
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (m(a, b, &mut v), m(b, c, &mut v), m(c, a, &mut v));
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    (v.iter().map(|p| center + *p * radius).collect(), f)
}

/// The triangles of an indexed mesh.
pub fn soup(v: &[Vec3], f: &[[u32; 3]]) -> Vec<[Vec3; 3]> {
    f.iter().map(|t| t.map(|i| v[i as usize])).collect()
}

pub type Traced = Vec<(Option<Hit>, RayStats)>;

/// The golden model on every ray.
pub fn golden(f: &Frame, rays: &[Ray], kind: RayKind, cfg: &TniConfig) -> Traced {
    let tree = f.tree();
    rays.par_iter().map(|r| tni::trace(*r, kind, &tree, cfg, &mut ())).collect()
}

/// The GPU T&I unit on every ray (`kernel` fast or emulate).
pub fn gpu(
    ctx: &GpuContext,
    tni: &mut Tni,
    f: &Frame,
    rays: &[Ray],
    kind: RayKind,
    cfg: &TniConfig,
    kernel: KernelKind,
) -> Traced {
    let gt = tni.upload(ctx, &f.tree()).unwrap();
    let ucfg = hart::golden::unit::UnitConfig { units: 2, ..Default::default() };
    let out = tni.trace(ctx, &gt, rays, kind, cfg, kernel, &ucfg, true).unwrap();
    out.results()
}

/// The GPU and its T&I unit, when there is an adapter (`super::gpu`'s rules).
pub fn device() -> Option<(GpuContext, Tni)> {
    super::gpu().map(|ctx| {
        let tni = Tni::new(&ctx).unwrap();
        (ctx, tni)
    })
}

/// Traces `rays` on `f` with `cfg` on the golden model, checks the hits are sane and, with a GPU,
/// that emulate and fast give the same; returns the golden hits' accuracy against the oracle.
pub fn check(
    what: &str,
    f: &Frame,
    rays: &[Ray],
    kind: RayKind,
    cfg: &TniConfig,
    dev: &mut Option<(GpuContext, Tni)>,
) -> (HitAccuracy, Traced) {
    let g = golden(f, rays, kind, cfg);
    assert_sane(what, rays, &g);
    if let Some((ctx, tni)) = dev.as_mut() {
        // Both kernels count here, so every ray's hit and counters are compared (exactly on
        // llvmpipe: `super::assert_rays_equal`).
        let exact = super::exact(ctx);
        for kernel in [KernelKind::Emulate, KernelKind::Fast] {
            let got = gpu(ctx, tni, f, rays, kind, cfg, kernel);
            super::assert_rays_equal(&format!("{what} ({kernel:?})"), exact, &g, &got, true);
        }
    }
    let hits: Vec<_> = g.iter().map(|(h, _)| *h).collect();
    (hit_accuracy(rays, kind, &hits, &f.bvh.nodes, &f.bvh.perm, &f.tris), g)
}

/// Every hit has a finite t inside the ray's interval and finite barycentrics in [0, 1].
pub fn assert_sane(what: &str, rays: &[Ray], hits: &Traced) {
    for (i, (r, (h, _))) in rays.iter().zip(hits).enumerate() {
        if let Some(h) = h {
            assert!(h.t.is_finite() && h.t > r.tmin && h.t < r.tmax, "{what}: ray {i}: t {} out of range", h.t);
            let ok = |x: f32| x.is_finite() && (-1e-6..=1.0 + 1e-6).contains(&x);
            assert!(ok(h.beta) && ok(h.gamma), "{what}: ray {i}: barycentrics {} {}", h.beta, h.gamma);
        }
    }
}

/// Rays from `eye` through a `w`×`h` grid on the rectangle `corner + s·du + t·dv`.
pub fn rays_through(eye: Vec3, corner: Vec3, du: Vec3, dv: Vec3, w: u32, h: u32) -> Vec<Ray> {
    let mut rays = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let p = corner + du * ((i as f32 + 0.5) / w as f32) + dv * ((j as f32 + 0.5) / h as f32);
            rays.push(Ray::new(eye, (p - eye).normalize(), 0.0, f32::INFINITY));
        }
    }
    rays
}

/// `n`×`n` rays from `eye` through the square of half-size `half` around `c` in the plane
/// z = c.z (the view of a sphere or a box the tests place there).
pub fn square_rays(eye: Vec3, c: Vec3, half: f32, n: u32) -> Vec<Ray> {
    rays_through(eye, c - Vec3::new(half, half, 0.0), Vec3::X * (2.0 * half), Vec3::Y * (2.0 * half), n, n)
}

/// Both ISTs with the default traversal.
pub fn ist_configs() -> [TniConfig; 2] {
    [TniConfig::default(), TniConfig { ist: hart::golden::Ist::Watertight, ..Default::default() }]
}
