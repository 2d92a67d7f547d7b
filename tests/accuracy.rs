//! The accuracy harness's first part: the golden model against the f64 watertight oracle on
//! every built-in scene (hits, triangles, t, and the image against an oracle-shaded reference),
//! and the harness itself catching planted errors.

use hart::accuracy::{hit_accuracy, image_error, OracleBackend};
use hart::bvh::BuildParams;
use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
use hart::golden::raygen::{shadow_ray, surface, Pinhole};
use hart::golden::{gtu, tni::trace, Hit, RayKind, TniConfig, Tree};
use hart::render::cpu::CpuBackend;
use hart::render::{shade_materials, Backend, FrameInput, RenderSettings};

/// Wald's t against the f64 oracle, relative: 32 ulps of 1 (3.8e-6). t is a quotient of a plane
/// equation evaluated in f32 at the ray origin, whose terms cancel, so it carries a few ulps of
/// the largest term relative to the result; the scenes' cameras sit a few scene sizes away,
/// which bounds that ratio.
const T_REL_ERR: f64 = 32.0 * f32::EPSILON as f64;

/// Pixels of a 96×60 image that may differ from the oracle's: only where a hit moved by an ulp
/// across a shading boundary (the README lists the measured count per scene).
const ORACLE_PIXELS: u64 = 2;

#[test]
fn golden_hits_agree_with_the_oracle_off_edges() {
    for name in hart::scene::spec::builtin_names() {
        let s = hart::scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let tris = s.triangles_at(t);
        let mut bvh = hart::bvh::build(&tris, &BuildParams::default());
        let (prims, accs) = gtu::update(&mut bvh, &tris);
        let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &[] };
        let (eye, target, up, fov) = s.camera_at(t);
        let rays = Pinhole::new(eye, target, up, fov, 96, 60).rays();
        let cfg = TniConfig::default();
        let hits: Vec<Option<Hit>> = rays.iter().map(|r| trace(*r, RayKind::Closest, &tree, &cfg, &mut ()).0).collect();
        let a = hit_accuracy(&rays, RayKind::Closest, &hits, &bvh.nodes, &bvh.perm, &tris);
        let light = glam::Vec3::from(s.light.unwrap().position);
        let shadows: Vec<_> = rays
            .iter()
            .zip(&hits)
            .filter_map(|(r, h)| {
                h.and_then(|h| {
                    let (p, n) = surface(r, &h, &tree);
                    shadow_ray(p, n, light, Default::default())
                })
            })
            .collect();
        let sh: Vec<Option<Hit>> = shadows.iter().map(|r| trace(*r, RayKind::Shadow, &tree, &cfg, &mut ()).0).collect();
        let b = hit_accuracy(&shadows, RayKind::Shadow, &sh, &bvh.nodes, &bvh.perm, &tris);
        eprintln!("{name}: primary {a:?}\n{name}: shadow {b:?}");
        // The README's figures: no disagreement of any kind at this size (none at an edge
        // either), and t within T_REL_ERR.
        for (what, x) in [("primary", &a), ("shadow", &b)] {
            assert_eq!((x.hit_miss, x.id_mismatch, x.id_mismatch_off_edge), (0, 0, 0), "{name} {what}: {x:?}");
        }
        assert!(a.t_rel_err_max <= T_REL_ERR, "{name}: {}", a.t_rel_err_max);
    }
}

#[test]
fn golden_images_match_the_oracle_reference() {
    let st = RenderSettings {
        width: 96,
        height: 60,
        depth: 2,
        tni: TniConfig::default(),
        kernel: hart::gpu::tni::KernelKind::Fast,
        unit: Default::default(),
        forced: false,
        counters: false,
        offset: Default::default(),
        normals: hart::render::Normals::Flat,
        tile_rays: hart::render::MAX_TILE_RAYS,
    };
    for name in hart::scene::spec::builtin_names() {
        let s = hart::scene::spec::load(name).unwrap();
        let time = frame_time(9);
        let tris = s.triangles_at(time);
        let cfg = SchedulerConfig { policy: Rebuild::Sync, params: BuildParams::default(), heuristic_ratio: 1.2 };
        let plan = Scheduler::new(cfg).frame(9, &tris, &s.signature(time));
        let tables = shade_materials(&s);
        let input = FrameInput::new(&s, time, &tris, &plan.topology, &tables, 96, 60);
        let ours = CpuBackend.render(&input, &st).unwrap();
        let reference = OracleBackend.render(&input, &st).unwrap();
        let e = image_error(&ours, &reference);
        eprintln!("{name}: {e:?}");
        assert!(e.differing_pixels <= ORACLE_PIXELS, "{name}: {e:?}");
        assert!(e.psnr > 35.0, "{name}: {e:?}");
    }
}

/// The harness sees planted errors: a wrong triangle far from any edge, a moved t.
#[test]
fn the_harness_catches_planted_errors() {
    let s = hart::scene::spec::load("cloth").unwrap();
    let tris = s.triangles_at(1.0);
    let mut bvh = hart::bvh::build(&tris, &BuildParams::default());
    let (prims, accs) = gtu::update(&mut bvh, &tris);
    let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &[] };
    let (eye, target, up, fov) = s.camera_at(1.0);
    let rays = Pinhole::new(eye, target, up, fov, 48, 30).rays();
    let cfg = TniConfig::default();
    let mut hits: Vec<Option<Hit>> = rays.iter().map(|r| trace(*r, RayKind::Closest, &tree, &cfg, &mut ()).0).collect();
    let i = hits.iter().position(|h| h.is_some()).unwrap();
    let far = (hits[i].unwrap().id + tris.len() as u32 / 2) % tris.len() as u32;
    hits[i].as_mut().unwrap().id = far;
    let j = hits.iter().rposition(|h| h.is_some()).unwrap();
    hits[j].as_mut().unwrap().t *= 1.01;
    let k = hits.iter().skip(i + 1).position(|h| h.is_some()).unwrap() + i + 1;
    hits[k] = None;
    let a = hit_accuracy(&rays, RayKind::Closest, &hits, &bvh.nodes, &bvh.perm, &tris);
    assert!(a.id_mismatch >= 1 && a.id_mismatch_off_edge >= 1, "{a:?}");
    assert!(a.hit_miss >= 1, "{a:?}");
    assert!((a.t_rel_err_max - 0.01).abs() < 1e-3, "{a:?}");
}
