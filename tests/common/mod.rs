//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod stress;

use hart::gpu::GpuContext;

/// A fresh folder under the target directory for one test's outputs.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The GPU context for a GPU test. Without an adapter the test is skipped with a message —
/// except under `CI=true`, where a missing adapter fails it (tools/test.sh installs lavapipe).
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

use glam::Vec3;
use hart::bvh::{self, BuildParams, Bvh};
use hart::golden::{gtu, raygen, Ray};
use hart::records::{PrimAabb, TriAccel, TriVerts};
use hart::scene::{rng::Rng, Scene};

/// A scene frame ready for the T&I unit: the tree (refitted), its records, and the scene-order
/// triangles it was made from.
pub struct Frame {
    pub bvh: Bvh,
    pub prims: Vec<PrimAabb>,
    pub accs: Vec<TriAccel>,
    /// The watertight IST's vertex records (tests make them for every frame).
    pub verts: Vec<TriVerts>,
    pub tris: Vec<[Vec3; 3]>,
}

impl Frame {
    pub fn new(tris: Vec<[Vec3; 3]>, p: &BuildParams) -> Frame {
        let mut bvh = bvh::build(&tris, p);
        let (prims, accs) = gtu::update(&mut bvh, &tris);
        let verts = gtu::tri_verts(&tris, &bvh.perm, &accs);
        Frame { bvh, prims, accs, verts, tris }
    }

    pub fn of(scene: &Scene, t: f32, p: &BuildParams) -> Frame {
        Frame::new(scene.triangles_at(t), p)
    }

    pub fn tree(&self) -> hart::golden::Tree<'_> {
        hart::golden::Tree { nodes: &self.bvh.nodes, prims: &self.prims, tris: &self.accs, verts: &self.verts }
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::from(self.bvh.nodes[0].min), Vec3::from(self.bvh.nodes[0].max))
    }
}

/// Camera rays of a scene at time t, `w`×`h`.
pub fn camera_rays(scene: &Scene, t: f32, w: u32, h: u32) -> Vec<Ray> {
    let (eye, target, up, fov) = scene.camera_at(t);
    raygen::Pinhole::new(eye, target, up, fov, w, h).rays()
}

/// Random rays: origins in the scene's bounds (enlarged by half), uniform directions.
pub fn random_rays(lo: Vec3, hi: Vec3, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    let (c, e) = ((lo + hi) * 0.5, (hi - lo) * 0.75);
    (0..n)
        .map(|_| {
            let o = c + e * Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            Ray::new(o, rng.unit_vector(), 0.0, f32::INFINITY)
        })
        .collect()
}
