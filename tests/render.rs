//! The renderer: the GPU backend against the CPU backend (its twin) on every built-in scene,
//! known answers on hand-built scenes (a mirror, a shadow), the skip rules through ray counts,
//! and the compaction and counter kernels against their twins.

mod common;

use glam::{DVec3, Vec3};
use hart::golden::raygen::{Pinhole, RayOrder};
use hart::golden::shade::{compact, Emit, Path, AMBIENT, NO_PIXEL};
use hart::golden::unit::UnitConfig;
use hart::golden::Ray;
use hart::gpu::tni::KernelKind;
use hart::gpu::wavefront::GpuBackend;
use hart::render::cpu::CpuBackend;
use hart::render::{pixel_differences, Backend, FrameImage, FrameInput, Normals, RenderSettings, WaveKind};
use hart::scene::{rng::Rng, Camera, Material, Mesh, PointLight, Scene};

fn settings(w: u32, h: u32, depth: u32) -> RenderSettings {
    common::render_settings(w, h, depth)
}

fn render(backend: &mut dyn Backend, scene: &Scene, f: u32, s: &RenderSettings) -> FrameImage {
    common::render_frame(backend, scene, f, s)
}

/// Off llvmpipe, the share of pixels that may differ between the GPU and CPU images: a GPU may
/// move a hit by an ulp (`common::OTHER_GPU_T_ULPS`), which can change a shadow or reflection ray
/// and its pixel. On llvmpipe none may: every kernel equals its twin bit for bit.
const OTHER_GPU_PIXELS_PER_MILLE: usize = 1;

/// GPU and CPU images agree pixel for pixel, with the same rays per wave and the same counter
/// totals (on llvmpipe exactly; elsewhere within `OTHER_GPU_PIXELS_PER_MILLE`), flat-shaded on
/// every built-in scene and smooth-shaded on the drape (computed normals), on a glTF whose
/// morph targets carry normals, and on a skinned glTF.
#[test]
fn gpu_images_equal_cpu_images_on_every_scene() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let flat = settings(160, 100, 2);
    let smooth = RenderSettings { normals: Normals::Smooth, ..flat };
    let cases = hart::scene::spec::builtin_names()
        .map(|n| (n, flat))
        .chain(["drape", "tests/data/gltf/MorphStressTest.gltf", "tests/data/gltf/Fox.glb"].map(|n| (n, smooth)));
    for (name, s) in cases {
        let scene = hart::scene::spec::load(name).unwrap();
        let name = format!("{name} ({} normals)", s.normals);
        for f in [0, 9] {
            let a = render(&mut CpuBackend, &scene, f, &s);
            let b = render(&mut gpu, &scene, f, &s);
            let (n, max) = pixel_differences(&a, &b);
            eprintln!("{name} frame {f}: {n} pixels differ (max {max}), {} rays", a.rays());
            assert_eq!(a.waves.len(), b.waves.len(), "{name} frame {f}: waves");
            assert_eq!(a.skips, b.skips, "{name} frame {f}: skipped rays");
            if exact {
                assert_eq!(n, 0, "{name} frame {f}: {n} pixels differ on llvmpipe");
                assert_eq!(a.linear, b.linear, "{name} frame {f}: linear colours");
            } else {
                assert!(n * 1000 <= OTHER_GPU_PIXELS_PER_MILLE * s.pixels(), "{name} frame {f}: {n} pixels differ");
            }
            for (wa, wb) in a.waves.iter().zip(&b.waves) {
                assert_eq!((wa.kind, wa.bounce), (wb.kind, wb.bounce));
                if exact || n == 0 {
                    assert_eq!(wa.rays, wb.rays, "{name} frame {f} {:?}: rays", wa.kind);
                    assert_eq!(wa.stats, wb.stats, "{name} frame {f} {:?}: counters", wa.kind);
                }
            }
        }
    }
}

/// The emulate kernel renders the same image as the fast one, and its caches equal the CPU
/// model of the same caches (on llvmpipe always; elsewhere when the images agree).
#[test]
fn emulate_renders_the_same_image_with_caches() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let scene = hart::scene::spec::load("cloth").unwrap();
    let fast = render(&mut gpu, &scene, 3, &settings(96, 60, 2));
    let s = RenderSettings { kernel: KernelKind::Emulate, ..settings(96, 60, 2) };
    let emu = render(&mut gpu, &scene, 3, &s);
    let cpu = render(&mut CpuBackend, &scene, 3, &s);
    assert_eq!(fast.srgb8(), emu.srgb8());
    let (g, c) = (emu.caches().unwrap(), cpu.caches().unwrap());
    if exact || pixel_differences(&emu, &cpu).0 == 0 {
        assert_eq!(g, c, "the GPU's caches against the CPU model of the same caches");
    }
    for r in [g.trv_l1.hit_rate(), g.trv_l2.hit_rate(), g.ist_l1.hit_rate()] {
        assert!((0.0..=1.0).contains(&r) && r > 0.0, "{g:?}");
    }
    assert!(fast.caches().is_none());
}

/// Warm caches on both backends: the frames' waves carry their caches over on the GPU as on the
/// CPU (each wave's counters equal), and a frame starts cold again: the first wave of each of
/// three frames equals its cold render's.
#[test]
fn warm_caches_render_alike_on_both_backends() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let scene = hart::scene::spec::load("cloth").unwrap();
    let mut s = RenderSettings { kernel: KernelKind::Emulate, ..settings(96, 60, 2) };
    let cold = render(&mut CpuBackend, &scene, 3, &s);
    s.unit.warm_caches = true;
    let (emu, cpu) = (render(&mut gpu, &scene, 3, &s), render(&mut CpuBackend, &scene, 3, &s));
    if exact || pixel_differences(&emu, &cpu).0 == 0 {
        let per_wave = |f: &hart::render::FrameImage| f.waves.iter().map(|w| w.caches).collect::<Vec<_>>();
        assert_eq!(per_wave(&emu), per_wave(&cpu), "the GPU's warm caches against the CPU's");
    }
    assert_eq!(cpu.waves[0].caches, cold.waves[0].caches, "a frame's first wave starts cold");
    assert!(cpu.waves.iter().zip(&cold.waves).skip(1).any(|(w, c)| w.caches != c.caches), "no wave warmed");
}

/// The CPU backend shades each wave in tasks on all threads and gathers their emitted rays in
/// ray order: tasks of one ray, of a few, of the default size and one task for the whole wave
/// give the same image, skip counts, rays and counters per wave, and emulated caches, which
/// see the order of every queue (the units are dealt rays by their place in it).
#[test]
fn cpu_shading_tasks_keep_the_queues_in_order() {
    use hart::render::cpu::SHADE_CHUNK;
    struct Chunked(usize);
    impl Backend for Chunked {
        fn label(&self) -> String {
            format!("cpu, shading tasks of {} rays", self.0)
        }
        fn render(&mut self, f: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
            Ok(CpuBackend.render_in_chunks(f, s, self.0))
        }
    }
    let scene = hart::scene::spec::load("cloth").unwrap();
    let s = RenderSettings { kernel: KernelKind::Emulate, ..settings(96, 60, 2) };
    let want = render(&mut Chunked(usize::MAX), &scene, 3, &s);
    assert!(
        want.waves.len() >= 3 && want.waves.iter().all(|w| w.rays > 0),
        "a frame of several waves: {:?}",
        want.waves.iter().map(|w| (w.kind, w.rays)).collect::<Vec<_>>()
    );
    for chunk in [1, 7, SHADE_CHUNK] {
        let got = render(&mut Chunked(chunk), &scene, 3, &s);
        assert_eq!(got.linear, want.linear, "tasks of {chunk} rays: linear colours");
        assert_eq!(got.skips, want.skips, "tasks of {chunk} rays: skips");
        for (a, b) in got.waves.iter().zip(&want.waves) {
            assert_eq!((a.kind, a.bounce, a.rays), (b.kind, b.bounce, b.rays), "tasks of {chunk} rays");
            assert_eq!((a.stats, a.caches), (b.stats, b.caches), "tasks of {chunk} rays: {:?} counters", a.kind);
        }
        assert_eq!(got.waves.len(), want.waves.len());
    }
}

/// The ray order (`[tni] ray_order`) changes what the emulated caches see, not the image: each
/// pixel's ray and its contributions are the same in any order. GPU and CPU caches agree in
/// each order.
#[test]
fn ray_order_changes_the_caches_not_the_image() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let scene = hart::scene::spec::load("cloth").unwrap();
    let base = RenderSettings { kernel: KernelKind::Emulate, ..settings(96, 60, 2) };
    let mut images = Vec::new();
    let mut caches = Vec::new();
    for order in [RayOrder::Scanline, RayOrder::Tiles(16), RayOrder::Morton(8)] {
        let s = RenderSettings { unit: UnitConfig { order, ..base.unit }, ..base };
        let g = render(&mut gpu, &scene, 3, &s);
        let c = render(&mut CpuBackend, &scene, 3, &s);
        if exact || pixel_differences(&g, &c).0 == 0 {
            assert_eq!(g.caches(), c.caches(), "{order:?}: the GPU's caches against the CPU's");
        }
        eprintln!("{order:?}: L1 {:.4}", c.caches().unwrap().trv_l1.hit_rate());
        images.push(c.linear.clone());
        caches.push(c.caches().unwrap());
    }
    assert!(images.windows(2).all(|w| w[0] == w[1]), "the image depends on the ray order");
    assert_ne!(caches[0], caches[1], "tiles reach the units in another order");
}

/// A frame traced in tiles of its ray order (`RenderSettings::tile_rays`) has the image, skips,
/// rays and per-ray counters of the frame in one tile, in tiles of any size and in a ray order
/// whose tiles are scattered over the image; both backends tile alike, so their images and
/// emulated caches agree. The caches, which see each tile as a sequence of its own, differ
/// from the one-tile frame's (the tiles were traced apart).
#[test]
fn frames_in_tiles_render_the_image_of_one_tile() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let scene = hart::scene::spec::load("cloth").unwrap();
    let base = settings(96, 61, 2);
    let base = RenderSettings { forced: true, unit: UnitConfig { order: RayOrder::Morton(8), ..base.unit }, ..base };
    for kernel in [KernelKind::Fast, KernelKind::Emulate] {
        let one = RenderSettings { kernel, ..base };
        assert_eq!(one.tiles().len(), 1);
        let want = render(&mut CpuBackend, &scene, 3, &one);
        assert_eq!(want.waves.len(), 6, "{kernel:?}: a frame of every wave");
        // In scanline order a tile's slots are its pixels: the Morton tiles' image goes to them.
        let scan = RenderSettings { unit: UnitConfig { order: RayOrder::Scanline, ..one.unit }, ..one };
        assert_eq!(render(&mut CpuBackend, &scene, 3, &scan).linear, want.linear, "{kernel:?}: Morton order");
        for tile_rays in [1000, 96 * 61 - 1] {
            let s = RenderSettings { tile_rays, ..one };
            let what = format!("{kernel:?}, {} tiles of up to {tile_rays} rays", s.tiles().len());
            let c = render(&mut CpuBackend, &scene, 3, &s);
            let g = render(&mut gpu, &scene, 3, &s);
            assert_eq!(c.linear, want.linear, "{what}: the CPU's image");
            assert_eq!(c.skips, want.skips, "{what}: the CPU's skips");
            assert_eq!(c.waves.len(), want.waves.len(), "{what}: waves");
            for (a, b) in c.waves.iter().zip(&want.waves) {
                assert_eq!((a.kind, a.bounce, a.rays, a.stats), (b.kind, b.bounce, b.rays, b.stats), "{what}");
            }
            if kernel == KernelKind::Emulate {
                assert_ne!(c.caches(), want.caches(), "{what}: the units saw one sequence of rays");
            }
            let (n, _) = pixel_differences(&g, &c);
            if exact {
                assert_eq!(g.linear, c.linear, "{what}: the GPU's image");
            }
            if exact || n == 0 {
                assert_eq!(g.skips, c.skips, "{what}: the GPU's skips");
                assert_eq!(g.waves.len(), c.waves.len(), "{what}: the GPU's waves");
                for (a, b) in g.waves.iter().zip(&c.waves) {
                    let key = |w: &hart::render::WaveReport| (w.kind, w.bounce, w.rays, w.stats, w.caches);
                    assert_eq!(key(a), key(b), "{what}: the GPU's wave");
                }
            }
        }
    }
}

/// A 3840×2160 frame at the default tile size: three tiles of 2,764,800 rays, whose hit records
/// (48 bytes a ray) come within 3% of the 128 MiB binding that lavapipe and every WebGPU device
/// offer; the GPU's image and waves equal the CPU's.
#[test]
fn a_4k_frame_renders_in_tiles_of_the_default_size() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    let scene = hart::scene::spec::load("cloth").unwrap();
    let s = RenderSettings { counters: false, ..settings(3840, 2160, 1) };
    assert_eq!(s.tiles().iter().map(|t| t.len()).collect::<Vec<_>>(), [2_764_800; 3]);
    let (a, b) = (render(&mut CpuBackend, &scene, 5, &s), render(&mut gpu, &scene, 5, &s));
    let (n, max) = pixel_differences(&a, &b);
    eprintln!("4K: {n} pixels differ (max {max}), {} rays", a.rays());
    if exact {
        assert_eq!(a.linear, b.linear, "linear colours");
    } else {
        assert!(n * 1000 <= OTHER_GPU_PIXELS_PER_MILLE * s.pixels(), "{n} pixels differ");
    }
    let rays = |f: &FrameImage| f.waves.iter().map(|w| (w.kind, w.bounce, w.rays)).collect::<Vec<_>>();
    if exact || n == 0 {
        assert_eq!((rays(&a), a.skips), (rays(&b), b.skips));
    }
    assert_eq!(a.rays_of(WaveKind::Primary), s.pixels() as u64);
}

// ---- Hand-built scenes with known answers -------------------------------------------------

fn quad(name: &str, corners: [Vec3; 4], material: usize) -> Mesh {
    Mesh::new_static(name, vec![[0, 1, 2], [0, 2, 3]], corners.to_vec(), material)
}

fn cuboid(name: &str, lo: Vec3, hi: Vec3, material: usize) -> Mesh {
    let v: Vec<Vec3> =
        (0..8).map(|i| Vec3::new([lo.x, hi.x][i & 1], [lo.y, hi.y][i >> 1 & 1], [lo.z, hi.z][i >> 2 & 1])).collect();
    let faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
    let idx = faces.iter().flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]).collect();
    Mesh::new_static(name, idx, v, material)
}

fn scene(meshes: Vec<Mesh>, materials: Vec<Material>, eye: Vec3, target: Vec3, up: Vec3, light: Option<Vec3>) -> Scene {
    Scene {
        name: "test".into(),
        meshes,
        materials: materials.into_iter().enumerate().map(|(i, m)| (format!("m{i}"), m)).collect(),
        camera: Camera { eye: eye.into(), target: target.into(), up: up.into(), fov_y_deg: 40.0, keys: vec![] },
        light: light.map(|p| PointLight { position: p.into(), intensity: 1.0 }),
        duration_s: 1.0,
    }
}

const RED: [f32; 3] = [0.5, 0.1, 0.1];
const GREY: [f32; 3] = [0.6, 0.6, 0.6];

/// A mirror facing the camera, a red quad behind the camera facing the mirror, the light at
/// the eye: at depth 1 the mirror shows the quad lit head-on (base × (ambient + cos ≈ 1)); at
/// depth 0 it is shaded as the grey diffuse surface it is then treated as.
fn mirror_scene() -> Scene {
    let mirror = quad("mirror", [(-4., -4., -5.), (4., -4., -5.), (4., 4., -5.), (-4., 4., -5.)].map(Vec3::from), 0);
    let red = quad("red", [(-20., -20., 5.), (-20., 20., 5.), (20., 20., 5.), (20., -20., 5.)].map(Vec3::from), 1);
    scene(
        vec![mirror, red],
        vec![Material { base_color: GREY, reflectivity: 1.0 }, Material { base_color: RED, reflectivity: 0.0 }],
        Vec3::ZERO,
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::Y,
        Some(Vec3::ZERO),
    )
}

fn backends() -> Vec<Box<dyn Backend>> {
    let mut v: Vec<Box<dyn Backend>> = vec![Box::new(CpuBackend)];
    if let Some(ctx) = common::gpu() {
        v.push(Box::new(GpuBackend::new(ctx).unwrap()));
    }
    v
}

#[test]
fn a_mirror_shows_the_quad_it_faces() {
    let sc = mirror_scene();
    for mut b in backends() {
        let s = settings(64, 64, 1);
        let img = render(b.as_mut(), &sc, 0, &s);
        // The mirror fills the view (half-width 4 at distance 5 against tan 20° · 5 = 1.8). A
        // pixel ray at angle θ off the axis meets the quad at 15 tan θ off its centre, where the
        // light (at the eye, 5 away) falls in at cos = 1 / sqrt(9 tan²θ + 1).
        let cam = Pinhole::new(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 40.0, s.width, s.height);
        for (i, p) in img.linear.iter().enumerate() {
            let d = cam.ray(i as u32 % s.width, i as u32 / s.width).d().as_dvec3();
            let tan2 = (d.x * d.x + d.y * d.y) / (d.z * d.z);
            let cos = 1.0 / (9.0 * tan2 + 1.0).sqrt();
            let want = Vec3::from(RED) * (AMBIENT + cos as f32);
            assert!(
                (Vec3::new(p[0], p[1], p[2]) - want).abs().max_element() < 1e-4,
                "{}: pixel {i} is {p:?}, want about {want}",
                b.label()
            );
        }
        assert_eq!(img.rays_of(WaveKind::Reflection), s.pixels() as u64, "one reflection ray per mirror pixel");
        // A perfect mirror has no diffuse share: its shadow rays would carry nothing.
        assert_eq!(img.skips.shadow_zero_weight, s.pixels() as u64);

        let img0 = render(b.as_mut(), &sc, 0, &settings(64, 64, 0));
        let p = img0.linear[32 * 64 + 32];
        assert!((p[0] - p[1]).abs() < 1e-6 && p[0] > 0.6, "{}: depth 0 shows the mirror as grey: {p:?}", b.label());
        assert_eq!(img0.rays_of(WaveKind::Reflection), 0);
        assert_eq!(img0.skips.reflection_depth, s.pixels() as u64);
    }
}

/// A box floating over a floor under a point light, seen from above at an angle: every pixel's
/// expected class (sky, box, lit floor, shadowed floor) comes from an f64 computation, and the
/// rendered colour must match it. Only pixels whose centre ray passes within 1e-4 of an edge
/// may differ.
#[test]
fn a_box_casts_a_shadow_of_the_right_shape() {
    let (lo, hi) = (Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
    let light = Vec3::new(4.0, 8.0, 1.0);
    let floor = quad("floor", [(-8., 0., -8.), (-8., 0., 8.), (8., 0., 8.), (8., 0., -8.)].map(Vec3::from), 0);
    let sc = scene(
        vec![floor, cuboid("box", lo, hi, 1)],
        vec![
            Material { base_color: GREY, reflectivity: 0.0 },
            Material { base_color: [0.1, 0.2, 0.7], reflectivity: 0.0 },
        ],
        Vec3::new(-3.0, 9.0, 7.0),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::Y,
        Some(light),
    );
    let s = settings(120, 90, 0);
    let (eye, target, up, fov) = sc.camera_at(0.0);
    let cam = Pinhole::new(eye, target, up, fov, s.width, s.height);
    let slab = |o: DVec3, d: DVec3, lo: DVec3, hi: DVec3| -> Option<(f64, f64)> {
        let (a, b) = ((lo - o) / d, (hi - o) / d);
        let (n, f) = (a.min(b).max_element(), a.max(b).min_element());
        (n <= f && f > 0.0).then_some((n.max(0.0), f))
    };
    let (dlo, dhi) = (lo.as_dvec3(), hi.as_dvec3());
    for mut b in backends() {
        let img = render(b.as_mut(), &sc, 0, &s);
        let (mut shadowed, mut wrong) = (0, 0);
        for y in 0..s.height {
            for x in 0..s.width {
                let r = cam.ray(x, y);
                let (o, d) = (r.o().as_dvec3(), r.d().as_dvec3());
                let p = img.linear[(y * s.width + x) as usize];
                let on_box = slab(o, d, dlo, dhi);
                let t_floor = -o.y / d.y;
                let expect_shadow = if on_box.is_some() || t_floor.is_nan() || t_floor <= 0.0 {
                    continue;
                } else {
                    let q = o + d * t_floor;
                    if q.x.abs() > 8.0 || q.z.abs() > 8.0 {
                        continue;
                    }
                    let l = light.as_dvec3();
                    match slab(q, l - q, dlo, dhi) {
                        Some((n, f)) if f - n > 1e-4 && n < 1.0 => true,
                        Some(_) => continue, // grazes an edge
                        None => false,
                    }
                };
                // Shadowed floor: only the ambient term.
                let is_shadow = (p[0] - GREY[0] * AMBIENT).abs() < 1e-5;
                shadowed += expect_shadow as usize;
                wrong += (is_shadow != expect_shadow) as usize;
            }
        }
        eprintln!("{}: {shadowed} shadowed floor pixels, {wrong} wrong", b.label());
        assert!(shadowed > 400, "the shadow is on the floor in view: {shadowed} pixels");
        assert!(wrong <= 10, "{}: {wrong} floor pixels are wrongly lit or shadowed", b.label());
    }
}

/// The skip rules, through ray counts: no light → no shadow rays; non-reflective surfaces → no
/// reflection rays unless forced, and forcing them changes no pixel; depth 0 → no reflection.
#[test]
fn skip_rules_show_in_the_ray_counts() {
    let mut sc = mirror_scene();
    sc.materials[0].1.reflectivity = 0.0; // no mirror any more
    for mut b in backends() {
        let s = settings(48, 32, 2);
        let plain = render(b.as_mut(), &sc, 0, &s);
        let hits = plain.rays_of(WaveKind::Primary) - plain.skips.shadow_facing;
        assert_eq!(plain.rays_of(WaveKind::Reflection), 0, "nothing reflects");
        assert_eq!(plain.skips.reflection_not_reflective, s.pixels() as u64);
        assert_eq!(plain.rays_of(WaveKind::Shadow), hits);
        let forced = render(b.as_mut(), &sc, 0, &RenderSettings { forced: true, ..s });
        assert!(forced.rays_of(WaveKind::Reflection) >= s.pixels() as u64, "forced reflection rays");
        assert_eq!(plain.srgb8(), forced.srgb8(), "forced rays of zero weight change nothing");
        let mut dark = sc.clone();
        dark.light = None;
        let unlit = render(b.as_mut(), &dark, 0, &s);
        assert_eq!(unlit.rays_of(WaveKind::Shadow), 0);
        assert_eq!(unlit.skips.shadow_no_light, s.pixels() as u64);
        assert!(unlit.totals().is_some());
        let off = render(b.as_mut(), &sc, 0, &RenderSettings { counters: false, ..s });
        assert!(off.totals().is_none(), "no counters unless asked");
    }
}

// ---- Kernel twins ---------------------------------------------------------------------------

/// Compaction keeps the emitted rays in slot order, on random sparse inputs of awkward sizes:
/// blocks of one run an invocation (as many blocks as slots / 256, so that the top scan carries
/// over several chunks of 256 blocks) and of the renderer's runs (sizes about one block, and one
/// of over 256 blocks).
#[test]
fn compaction_kernel_matches_its_twin() {
    use hart::gpu::wavefront::COMPACT_RUN;
    let Some(ctx) = common::gpu() else { return };
    let mut rng = Rng::new(5);
    let small: &[(usize, f32)] = &[(1, 1.0), (255, 0.5), (256, 1.0), (257, 0.3), (70_001, 0.1), (70_001, 0.0)];
    let big: &[(usize, f32)] = &[(1, 1.0), (4095, 0.5), (4096, 1.0), (4097, 0.3), (70_001, 0.1), (1_100_001, 0.02)];
    for (run, sizes) in [(1u32, small), (COMPACT_RUN, big)] {
        let constants = [("RUN", run as f64)];
        let k = |e: &str| hart::gpu::Kernel::new(&ctx, e, &hart::gpu::shaders::compact(), e, &constants).unwrap();
        let (scan_blocks, scan_tops, scatter) = (k("scan_blocks"), k("scan_tops"), k("scatter"));
        for &(n, density) in sizes {
            check_compaction(&ctx, [&scan_blocks, &scan_tops, &scatter], run, n, density, &mut rng);
        }
    }
}

/// One pass of the three compaction kernels (`run` slots an invocation) over `n` random slots,
/// `density` of them emitting, against the twin.
fn check_compaction(
    ctx: &hart::gpu::GpuContext,
    [scan_blocks, scan_tops, scatter]: [&hart::gpu::Kernel; 3],
    run: u32,
    n: usize,
    density: f32,
    rng: &mut Rng,
) {
    use hart::gpu::wavefront::compact_blocks;
    use hart::gpu::Binding::*;
    let emits: Vec<Emit> = (0..n)
        .map(|i| {
            if rng.f32() < density {
                let v = rng.f32();
                Emit { ray: Ray::new(Vec3::splat(v), Vec3::X, 0.0, v), path: Path { weight: [v; 3], pixel: i as u32 } }
            } else {
                Emit::NONE
            }
        })
        .collect();
    let blocks = compact_blocks(n as u32, run);
    let params: [u32; 4] = [n as u32, blocks, 0, 0];
    let u = bytemuck::cast_slice(&params);
    let e = bytemuck::cast_slice(&emits);
    let r1 = scan_blocks
        .run(
            ctx,
            &[Read(u), Read(e), ReadWrite(&vec![0u8; n * 4]), ReadWrite(&vec![0u8; blocks as usize * 4])],
            [blocks, 1, 1],
        )
        .unwrap();
    let r2 = scan_tops
        .run(ctx, &[Read(u), Unused, Unused, ReadWrite(&r1[1]), Unused, Unused, ReadWrite(&[0u8; 4])], [1, 1, 1])
        .unwrap();
    let r3 = scatter
        .run(
            ctx,
            &[
                Read(u),
                Read(e),
                Read(&r1[0]),
                Read(&r2[0]),
                ReadWrite(&vec![0u8; n * 32]),
                ReadWrite(&vec![0u8; n * 16]),
            ],
            [n.div_ceil(256) as u32, 1, 1],
        )
        .unwrap();
    let (rays, paths) = compact(&emits);
    let count = bytemuck::cast_slice::<u8, u32>(&r2[1])[0] as usize;
    assert_eq!(count, rays.len(), "n {n}, run {run}");
    assert_eq!(&bytemuck::cast_slice::<u8, Ray>(&r3[0])[..count], &rays[..], "n {n}, run {run}");
    assert_eq!(&bytemuck::cast_slice::<u8, Path>(&r3[1])[..count], &paths[..], "n {n}, run {run}");
    assert!(paths.iter().all(|p| p.pixel != NO_PIXEL));
}

/// Statistics per ray type (`render::ray_types`) add up to the frame's: rays, TRV and IST steps,
/// L1 accesses and hits, reuse hits and waits, on two frames of cloth with forced reflections at
/// depth 2 under `emulate`; the types come in trace order, and two frames' waves group into the
/// same types with the counts added.
#[test]
fn statistics_per_ray_type_add_up_to_the_frame() {
    use hart::render::ray_types::by_ray_type;
    let scene = hart::scene::spec::load("cloth").unwrap();
    let s = RenderSettings { kernel: KernelKind::Emulate, forced: true, ..settings(96, 60, 2) };
    let imgs = [render(&mut CpuBackend, &scene, 3, &s), render(&mut CpuBackend, &scene, 9, &s)];
    for img in &imgs {
        let types = by_ray_type(&img.waves);
        // Trace order: primary, then per bounce its reflection rays before their shadow rays.
        let order: Vec<(u32, u32)> =
            types.iter().map(|t| (t.bounce, matches!(t.ray_type, hart::render::WaveKind::Shadow) as u32)).collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "{:?}", types.iter().map(|t| t.label()).collect::<Vec<_>>());
        assert_eq!(types[0].label(), "primary");
        assert!(types.iter().any(|t| t.label() == "reflection (bounce 2)"), "depth 2 reflects twice");
        let (t, c) = (img.totals().unwrap(), img.caches().unwrap());
        let sum = |f: &dyn Fn(&hart::render::ray_types::RayTypeStats) -> f64| types.iter().map(f).sum::<f64>();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.max(1.0);
        assert_eq!(types.iter().map(|x| x.rays).sum::<u64>(), img.rays());
        assert!(close(sum(&|x| x.trv_steps_per_ray.unwrap() * x.rays as f64), t.trv_steps as f64));
        assert!(close(sum(&|x| x.ist_steps_per_ray.unwrap() * x.rays as f64), t.ist_steps as f64));
        let l1 = sum(&|x| x.l1_accesses_per_ray.unwrap() * x.rays as f64);
        assert!(close(l1, c.trv_l1.accesses() as f64));
        let hits = sum(&|x| x.l1_hit_rate.unwrap() * x.l1_accesses_per_ray.unwrap() * x.rays as f64);
        assert!(close(hits, c.trv_l1.hits as f64), "{hits} {}", c.trv_l1.hits);
        assert_eq!(types.iter().map(|x| x.reuse_hits.unwrap()).sum::<u64>(), c.reuse_hits);
        assert!(close(sum(&|x| x.memory_waits_per_ray.unwrap() * x.rays as f64), c.memory_waits as f64));
        // Secondary rays make more L1 accesses per ray than primary rays.
        assert!(types[1..].iter().all(|x| x.l1_accesses_per_ray > types[0].l1_accesses_per_ray));
    }
    let both = by_ray_type(imgs.iter().flat_map(|i| &i.waves));
    let one = [by_ray_type(&imgs[0].waves), by_ray_type(&imgs[1].waves)];
    for t in &both {
        let rays = |v: &[hart::render::ray_types::RayTypeStats]| {
            v.iter().filter(|x| x.label() == t.label()).map(|x| x.rays).sum::<u64>()
        };
        assert_eq!(t.rays, rays(&one[0]) + rays(&one[1]), "{}", t.label());
    }
    assert_eq!(both.iter().map(|t| t.rays).sum::<u64>(), imgs[0].rays() + imgs[1].rays());
    // `fast` without counters: the types are there, their counters are not.
    let fast = RenderSettings { counters: false, ..settings(96, 60, 2) };
    let img = render(&mut CpuBackend, &scene, 3, &fast);
    let types = by_ray_type(&img.waves);
    assert!(types.iter().all(|t| t.trv_steps_per_ray.is_none() && t.l1_hit_rate.is_none()));
}
