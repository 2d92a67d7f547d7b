//! A scene past one storage binding: 8M generated triangles (a cloth of 2 · 2000² plus its
//! sphere), whose records, nodes and indices need two to four bindings each at lavapipe's
//! 128 MiB, rendered on the GPU at a small resolution and compared with the CPU backend: the
//! same pixels, rays and counters on llvmpipe (elsewhere the same rays where the images agree).

mod common;

use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
use hart::gpu::wavefront::GpuBackend;
use hart::render::cpu::CpuBackend;
use hart::render::{pixel_differences, shade_materials, Backend, FrameInput, Normals, RenderSettings};

const SCENE: &str = r#"
name = "cloth 8M"
generator = "cloth"
seed = 3
key_frames = 2
duration_s = 1.0
[params]
grid = 2000
sphere_segments = 32
sphere_rings = 16
[camera]
eye = [0.0, 1.7, 3.7]
target = [0.0, -0.25, 0.0]
fov_y_deg = 45.0
[light]
position = [2.0, 4.0, 3.0]
[materials.sheet]
base_color = [0.75, 0.2, 0.2]
[materials.sphere]
base_color = [0.9, 0.9, 0.95]
reflectivity = 0.8
"#;

#[test]
fn eight_million_triangles_render_across_bindings() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let page_bytes = ctx.page_bytes;
    let scene = hart::scene::spec::SceneSpec::parse(SCENE, "cloth 8M").unwrap().generate().unwrap();
    let t = scene.triangle_count();
    assert!(t > 8_000_000, "{t} triangles");
    let s = RenderSettings { normals: Normals::Smooth, ..common::render_settings(64, 40, 1) };
    let cfg = SchedulerConfig { policy: Rebuild::Refit, params: BuildParams::default(), heuristic_ratio: 1.2 };
    let mut sched = Scheduler::new(cfg);
    let tables = shade_materials(&scene);
    let mut gpu = GpuBackend::new(ctx).unwrap();
    for f in [0u32, 15] {
        let time = frame_time(f);
        let tris = scene.triangles_at(time);
        let plan = sched.frame(f, &tris, &scene.signature(time));
        let input = FrameInput::new(&scene, time, &tris, &plan.topology, &tables, s.width, s.height);
        let a = CpuBackend.render(&input, &s).unwrap();
        let b = gpu.render(&input, &s).unwrap();
        let (n, max) = pixel_differences(&a, &b);
        eprintln!("frame {f}: {n} pixels differ (max {max}), {} rays, {} records", a.rays(), b.gtu.records);
        assert!(a.rays_of(hart::render::WaveKind::Primary) == 64 * 40);
        if exact || n == 0 {
            assert_eq!(n, 0, "frame {f}");
            assert_eq!(a.linear, b.linear, "frame {f}");
            for (wa, wb) in a.waves.iter().zip(&b.waves) {
                assert_eq!((wa.rays, wa.stats), (wb.rays, wb.stats), "frame {f} {:?}", wa.kind);
            }
        }
    }
    // 32-byte records of every triangle: more than one binding wherever a page is under 256 MiB.
    let pages = gpu.tree_pages().expect("a frame was rendered");
    let want = (32 * t as u64).div_ceil(page_bytes).max(1) as u32;
    assert!(pages >= want, "{pages} pages for {t} triangles in pages of {page_bytes} bytes");
    eprintln!("{t} triangles: the largest array in {pages} bindings of {page_bytes} bytes");
}
