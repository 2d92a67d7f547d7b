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

/// A file of `tests/data/` (copied into the repository with its licence: see its README).
pub fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// A file of the project's shared assets (`../shared/assets/`), too large to copy into the
/// repository. Without it the test is skipped with a message — except under `CI=true`, where
/// CI lays the assets beside the clone and a missing one fails the test.
pub fn shared_asset(rel: &str) -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel);
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true and the shared asset {} is missing", p.display());
    }
    eprintln!("skipping: {} is not present", p.display());
    None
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

/// Each built-in scene's middle frame with `w`×`h` camera rays and `n` random rays (as
/// incoherent as secondary rays, seed 7).
pub fn scene_workloads(w: u32, h: u32, n: usize) -> Vec<(String, Frame, Vec<Ray>, Vec<Ray>)> {
    hart::scene::spec::builtin_names()
        .map(|name| {
            let s = hart::scene::spec::load(name).unwrap();
            let t = 0.5 * s.duration_s;
            let f = Frame::of(&s, t, &BuildParams::default());
            let (lo, hi) = f.bounds();
            (name.to_string(), f, camera_rays(&s, t, w, h), random_rays(lo, hi, n, 7))
        })
        .collect()
}

// ---- Comparing the GPU with its twin ----------------------------------------------------------

use hart::golden::{Hit, RayStats};

/// Off llvmpipe, how far a hit's t may be from the twin's, in ulps. WGSL lets a GPU divide within
/// 2.5 ulp of IEEE and fuse a multiply-add (naga emits no NoContraction), and a real GPU's
/// reciprocal and square root may round differently; llvmpipe does none of these to our
/// kernels (every product that feeds an add is kept from contraction, and its divisions are
/// IEEE), so on llvmpipe every comparison is exact. Where a t moved, the traversal may differ
/// from there on, so counters are compared only on the rays whose hits are bit-exact.
pub const OTHER_GPU_T_ULPS: u32 = 4;

/// Whether this adapter must equal the twins bit for bit.
pub fn exact(ctx: &GpuContext) -> bool {
    ctx.summary.is_llvmpipe()
}

fn ulps(a: f32, b: f32) -> u32 {
    (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs() as u32
}

/// A hit's bits: triangle (leaf slot and scene id), t and barycentrics.
pub fn hit_bits(h: Option<Hit>) -> Option<(u32, u32, u32, u32, u32)> {
    h.map(|h| (h.prim, h.id, h.t.to_bits(), h.beta.to_bits(), h.gamma.to_bits()))
}

/// The GPU's hits and counters against the twin's, ray by ray. With `exact`, every hit equals
/// the twin's bit for bit (triangle, t, barycentrics) and, with `counters`, every ray's
/// counters too. Otherwise a hit must be the same triangle with t within
/// [`OTHER_GPU_T_ULPS`], and counters must agree where the hit is bit-exact. Returns whether
/// every ray was bit-exact (then cache counters must agree too).
pub fn assert_rays_equal(
    what: &str,
    exact: bool,
    want: &[(Option<Hit>, RayStats)],
    got: &[(Option<Hit>, RayStats)],
    counters: bool,
) -> bool {
    assert_eq!(want.len(), got.len(), "{what}: ray counts");
    let mut all = true;
    for (i, ((w, ws), (g, gs))) in want.iter().zip(got).enumerate() {
        let bit_exact = hit_bits(*w) == hit_bits(*g);
        if exact {
            assert_eq!(hit_bits(*g), hit_bits(*w), "{what}: ray {i}: gpu {g:?} vs twin {w:?}");
        } else if !bit_exact {
            let close = match (w, g) {
                (None, None) => true,
                (Some(a), Some(b)) => a.id == b.id && ulps(a.t, b.t) <= OTHER_GPU_T_ULPS,
                _ => false,
            };
            assert!(close, "{what}: ray {i}: gpu {g:?} vs twin {w:?}");
        }
        if counters && (exact || bit_exact) {
            assert_eq!(gs, ws, "{what}: ray {i}: counters (hit {w:?})");
        }
        all &= bit_exact;
    }
    all
}

/// The renderer's settings the tests start from: `w` × `h`, `depth` bounces, the `fast`
/// kernel with counters, the default tree and offset, flat normals.
pub fn render_settings(w: u32, h: u32, depth: u32) -> hart::render::RenderSettings {
    hart::render::RenderSettings {
        width: w,
        height: h,
        depth,
        tni: hart::golden::TniConfig::default(),
        kernel: hart::gpu::tni::KernelKind::Fast,
        unit: hart::golden::unit::UnitConfig::default(),
        forced: false,
        counters: true,
        offset: Default::default(),
        normals: hart::render::Normals::Flat,
        tile_rays: hart::render::MAX_TILE_RAYS,
    }
}

/// Renders frame `f` of `scene` on `backend`, with a tree built for that frame.
pub fn render_frame(
    backend: &mut dyn hart::render::Backend,
    scene: &hart::scene::Scene,
    f: u32,
    s: &hart::render::RenderSettings,
) -> hart::render::FrameImage {
    use hart::frame::{frame_time, Rebuild, Scheduler, SchedulerConfig};
    let cfg =
        SchedulerConfig { policy: Rebuild::Sync, params: hart::bvh::BuildParams::default(), heuristic_ratio: 1.2 };
    let time = frame_time(f);
    let tris = scene.triangles_at(time);
    let plan = Scheduler::new(cfg).frame(f, &tris, &scene.signature(time));
    let tables = hart::render::shade_materials(scene);
    let input = hart::render::FrameInput::new(scene, time, &tris, &plan.topology, &tables, s.width, s.height);
    backend.render(&input, s).unwrap()
}

/// Sends signal `sig` (as `-TERM`) to process `pid` alone, with kill(1).
pub fn kill(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill").args([sig, &pid.to_string()]).status().unwrap().success();
    assert!(ok, "kill {sig} {pid}");
}
