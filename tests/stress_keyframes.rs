//! Stress catalogue, animation: key frames that collapse a mesh to a point and that
//! explode it to 1e6 times its size. The topology is built once at t = 0 and refitted to every
//! frame, as the async and refit policies do. Expected: the GTU's records stay finite (a
//! collapsed mesh gives point boxes and degenerate triangles, no NaN), the GPU GTU equals its
//! twin bit for bit, a collapsed mesh is never hit, and the exploded one is hit as the oracle
//! says — on the golden model and the GPU, with both ISTs.

mod common;

use common::stress::{check, device, icosphere, ist_configs, square_rays};
use common::Frame;
use glam::Vec3;
use hart::bvh::{build, BuildParams};
use hart::golden::{gtu, RayKind};
use hart::gpu::gtu::GpuGtu;
use hart::scene::{Camera, Material, Mesh, Scene};
use std::sync::Arc;

fn bits<T: bytemuck::Pod>(v: &[T]) -> &[u32] {
    bytemuck::cast_slice(v)
}

#[test]
fn collapsing_and_exploding_key_frames() {
    let (v, idx) = icosphere(3, Vec3::ZERO, 1.0);
    let point = Vec3::new(0.25, 0.5, -0.125);
    let keys = vec![v.clone(), vec![point; v.len()], v.iter().map(|p| *p * 1e6).collect()];
    let mesh = Mesh {
        name: "sphere".into(),
        indices: idx,
        key_frames: keys,
        times: vec![0.0, 1.0, 2.0],
        material: 0,
        is_static: false,
        skin: None,
        normals: Vec::new(),
    };
    let scene = Scene {
        name: "collapse".into(),
        meshes: vec![mesh],
        materials: vec![("m".into(), Material { base_color: [0.5; 3], reflectivity: 0.0 })],
        camera: Camera { eye: [0.0, 0.0, 3.0], target: [0.0; 3], up: [0.0, 1.0, 0.0], fov_y_deg: 40.0, keys: vec![] },
        light: None,
        duration_s: 2.0,
    };
    scene.validate().unwrap();
    let topology = Arc::new(build(&scene.triangles_at(0.0), &BuildParams::default()));
    let mut dev = device();
    let mut g_gtu = dev.as_ref().map(|(ctx, _)| {
        let mut g = GpuGtu::new(ctx, &scene).unwrap();
        g.set_watertight(true);
        g
    });
    for t in [0.0f32, 0.5, 0.999, 1.0, 1.5, 2.0] {
        let tris = scene.triangles_at(t);
        let mut bvh = (*topology).clone();
        let (prims, accs) = gtu::update(&mut bvh, &tris);
        let verts = gtu::tri_verts(&tris, &bvh.perm, &accs);
        let finite = |x: &[u32]| x.iter().all(|b| f32::from_bits(*b).is_finite());
        let n = bits(&bvh.nodes).chunks(8).all(|c| finite(&c[..6]));
        assert!(n && bits(&prims).chunks(8).all(finite), "t {t}: a node or primAABB is not finite");
        if t == 1.0 {
            assert!(accs.iter().all(|a| a.is_degenerate()), "t 1: the collapsed mesh's triangles are degenerate");
            assert_eq!(bvh.nodes[0].min, point.to_array(), "t 1: the root box is the point");
            assert_eq!(bvh.nodes[0].max, point.to_array());
        }
        if let (Some((ctx, _)), Some(g)) = (dev.as_ref(), g_gtu.as_mut()) {
            g.update(ctx, &scene, t, 0, &topology).unwrap();
            let (gn, gp, ga) = g.read_tree(ctx).unwrap();
            assert_eq!(bits(&gp), bits(&prims), "t {t}: GPU primAABBs");
            assert_eq!(bits(&ga), bits(&accs), "t {t}: GPU triAccels");
            assert_eq!(bits(&g.read_verts(ctx).unwrap()), bits(&verts), "t {t}: GPU triVerts");
            assert_eq!(bits(&gn[..1]), bits(&bvh.nodes[..1]), "t {t}: GPU root");
        }
        let f = Frame { bvh, prims, accs, verts, tris };
        // Rays through a square around the mesh's bounds (one unit across when it is a point).
        let (lo, hi) = f.bounds();
        let (c, r) = ((lo + hi) * 0.5, ((hi - lo) * 0.5).max_element());
        let r = if r > 0.0 { r } else { 1.0 };
        let eye = c + Vec3::new(0.1, 0.2, 3.0) * r;
        let rays = square_rays(eye, c, 1.2 * r, 48);
        for cfg in ist_configs() {
            let what = format!("t {t} {:?}", cfg.ist);
            let (acc, g) = check(&what, &f, &rays, RayKind::Closest, &cfg, &mut dev);
            let hits = g.iter().filter(|(h, _)| h.is_some()).count();
            eprintln!("{what}: {hits} hits, {acc:?}");
            assert_eq!(acc.id_mismatch_off_edge, 0, "{what}: {acc:?}");
            if t == 1.0 {
                assert_eq!(hits, 0, "{what}: the collapsed mesh was hit");
            } else {
                assert!(hits > rays.len() / 10, "{what}: the sphere is hit");
            }
        }
    }
}
