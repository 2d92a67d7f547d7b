//! Stress catalogue, rays that start on a surface: a mirror sphere (convex, so no
//! reflection ray and no shadow ray towards a light it faces can meet it again: any hit is a
//! self-intersection, the cause of acne) at radii 1e-4, 1, 1e4 and 1e6 and far from the origin.
//! Expected: with the robust origin offset (Wächter and Binder) no secondary ray hits the
//! sphere at any scale, with either IST, on the golden model and the GPU; a fixed epsilon of
//! 1e-4 does self-intersect once an ulp of the coordinates exceeds it (radius 1e4 and up, or
//! far from the origin) — the reason the robust offset is the default. The GPU renderer's
//! images equal the CPU's, so its shading makes the same origins.

mod common;

use common::stress::{golden, gpu, icosphere, ist_configs, soup, square_rays};
use common::Frame;
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::frame::{Rebuild, Scheduler, SchedulerConfig};
use hart::golden::raygen::{reflection_ray, shadow_ray, surface, Offset};
use hart::golden::{Ray, RayKind};
use hart::gpu::tni::{KernelKind, Tni};
use hart::gpu::wavefront::GpuBackend;
use hart::render::cpu::CpuBackend;
use hart::render::{pixel_differences, shade_materials, Backend, FrameInput, RenderSettings};
use hart::scene::{Camera, Material, Mesh, PointLight, Scene};

const PLACES: [(f32, f32); 5] = [(0.0, 1e-4), (0.0, 1.0), (0.0, 1e4), (0.0, 1e6), (1e5, 8.0)];

fn sphere_scene(offset: f32, radius: f32) -> Scene {
    let c = Vec3::splat(offset);
    let (v, idx) = icosphere(3, c, radius);
    let eye = c + Vec3::new(0.4, 0.3, 3.0) * radius;
    Scene {
        name: format!("mirror sphere r={radius:e} at {offset:e}"),
        meshes: vec![Mesh::new_static("sphere", idx, v, 0)],
        materials: vec![("mirror".into(), Material { base_color: [0.7, 0.6, 0.5], reflectivity: 0.5 })],
        camera: Camera { eye: eye.into(), target: c.into(), up: [0.0, 1.0, 0.0], fov_y_deg: 50.0, keys: vec![] },
        light: Some(PointLight { position: (c + Vec3::new(2.0, 3.0, 2.5) * radius).into(), intensity: 1.0 }),
        duration_s: 1.0,
    }
}

#[test]
fn secondary_rays_never_meet_their_own_convex_surface_with_the_robust_offset() {
    let dev = common::gpu();
    let mut tni = dev.as_ref().map(|ctx| Tni::new(ctx).unwrap());
    let mut table = Vec::new();
    for (offset, radius) in PLACES {
        let s = sphere_scene(offset, radius);
        let c = Vec3::splat(offset);
        let (v, idx) = icosphere(3, c, radius);
        let f = Frame::new(soup(&v, &idx), &BuildParams::default());
        let eye = Vec3::from(s.camera.eye);
        let light = Vec3::from(s.light.as_ref().unwrap().position);
        let primary = square_rays(eye, c, 1.1 * radius, 64);
        for cfg in ist_configs() {
            let hits = golden(&f, &primary, RayKind::Closest, &cfg);
            // Only primary hits on the oracle's triangle are followed: far from the origin
            // Wald's test also leaks through a front face to the sphere's back (the leak and
            // accuracy entries count that), and a ray leaving a back face inwards is no acne.
            let oracle: Vec<Option<u32>> = primary
                .iter()
                .map(|r| {
                    hart::golden::oracle::traverse(r, RayKind::Closest, &f.bvh.nodes, &f.bvh.perm, &f.tris)
                        .map(|o| o.id)
                })
                .collect();
            for method in [Offset::Robust, Offset::Epsilon] {
                let (mut refl, mut shadow) = (Vec::new(), Vec::new());
                for ((r, (h, _)), want) in primary.iter().zip(&hits).zip(&oracle) {
                    if let Some(h) = h.filter(|h| Some(h.id) == *want) {
                        let (p, n) = surface(r, &h, &f.tree());
                        refl.push(reflection_ray(p, n, r.d(), method));
                        shadow.extend(shadow_ray(p, n, light, method));
                    }
                }
                assert!(refl.len() > 1000 && shadow.len() > 300, "the sphere is hit and partly lit");
                let mut count = |rays: &[Ray], kind: RayKind| -> (usize, Option<usize>) {
                    let g = golden(&f, rays, kind, &cfg).iter().filter(|x| x.0.is_some()).count();
                    let on_gpu = dev.as_ref().zip(tni.as_mut()).map(|(ctx, t)| {
                        gpu(ctx, t, &f, rays, kind, &cfg, KernelKind::Fast).iter().filter(|x| x.0.is_some()).count()
                    });
                    (g, on_gpu)
                };
                let (rh, rg) = count(&refl, RayKind::Closest);
                let (sh, sg) = count(&shadow, RayKind::Shadow);
                if let (Some(a), Some(b)) = (rg, sg) {
                    assert_eq!(
                        (a, b),
                        (rh, sh),
                        "r {radius:e} at {offset:e} {:?} {method:?}: GPU self-hits vs golden",
                        cfg.ist
                    );
                }
                table.push(format!(
                    "r {radius:>6e} at {offset:>4e} {:>10} {:>7}: {rh:>5} of {:>5} reflection, {sh:>5} of {:>5} shadow rays self-intersect",
                    cfg.ist.name(),
                    method.name(),
                    refl.len(),
                    shadow.len()
                ));
                match method {
                    Offset::Robust => assert_eq!((rh, sh), (0, 0), "r {radius:e} at {offset:e} {:?}: acne", cfg.ist),
                    // An ulp of the coordinates is over the fixed step: the origins stay on the
                    // surface and about half the rays meet it.
                    Offset::Epsilon if (offset + radius) >= 1e4 => {
                        assert!(
                            rh + sh > refl.len() / 10,
                            "r {radius:e} at {offset:e}: the fixed epsilon should fail here"
                        )
                    }
                    Offset::Epsilon => {}
                }
            }
        }
    }
    eprintln!("{}", table.join("\n"));
}

/// The GPU renderer shades the mirror sphere as the CPU does, pixel for pixel, at every scale
/// and with both offset methods: its secondary rays start where the golden model's do.
#[test]
fn gpu_and_cpu_images_of_the_mirror_sphere_agree() {
    let Some(ctx) = common::gpu() else { return };
    let mut gpu_b = GpuBackend::new(ctx).unwrap();
    for (offset, radius) in PLACES {
        let s = sphere_scene(offset, radius);
        let tris = s.triangles_at(0.0);
        let plan = Scheduler::new(SchedulerConfig {
            policy: Rebuild::Sync,
            params: BuildParams::default(),
            heuristic_ratio: 1.2,
        })
        .frame(0, &tris, &s.signature(0.0));
        let tables = shade_materials(&s);
        let input = FrameInput::new(&s, 0.0, &tris, &plan.topology, &tables, 96, 96);
        for method in [Offset::Robust, Offset::Epsilon] {
            for cfg in ist_configs() {
                let st = RenderSettings {
                    width: 96,
                    height: 96,
                    depth: 2,
                    tni: cfg,
                    kernel: KernelKind::Fast,
                    unit: Default::default(),
                    forced: false,
                    counters: false,
                    offset: method,
                    normals: hart::render::Normals::Flat,
                    tile_rays: hart::render::MAX_TILE_RAYS,
                };
                let a = CpuBackend.render(&input, &st).unwrap();
                let b = gpu_b.render(&input, &st).unwrap();
                let (n, worst) = pixel_differences(&a, &b);
                assert_eq!(
                    n, 0,
                    "r {radius:e} at {offset:e} {method:?} {:?}: {n} pixels differ (worst {worst})",
                    cfg.ist
                );
            }
        }
    }
}
