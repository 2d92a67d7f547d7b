//! The ray-generation kernel against its Rust twin (`Pinhole::ray`) on every built-in camera.

mod common;

use hart::golden::raygen::Pinhole;
use hart::scene;

/// The direction is a multiply-add per component and a reciprocal square root: a GPU may fuse
/// the multiply-adds (WGSL permits it; llvmpipe does) and round sqrt differently, a few ulps.
const DIR_ULPS: u32 = 4;

#[test]
fn raygen_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let (mut exact, mut total) = (0usize, 0usize);
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let (eye, target, up, fov) = s.camera_at(0.5 * s.duration_s);
        let cam = Pinhole::new(eye, target, up, fov, 257, 161);
        let gpu = hart::gpu::raygen::primary_rays(&ctx, &cam).unwrap();
        let cpu = cam.rays();
        assert_eq!(gpu.len(), cpu.len());
        for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
            assert_eq!(g.origin, c.origin, "{name} ray {i}");
            assert_eq!((g.tmin, g.tmax), (c.tmin, c.tmax), "{name} ray {i}");
            for a in 0..3 {
                let d = (g.dir[a].to_bits() as i64 - c.dir[a].to_bits() as i64).unsigned_abs() as u32;
                let tiny = (g.dir[a] - c.dir[a]).abs() < 1e-6; // around zero, ulps mean little
                assert!(d <= DIR_ULPS || tiny, "{name} ray {i}: {:?} vs {:?}", g.dir, c.dir);
            }
            exact += (g.dir == c.dir) as usize;
            total += 1;
        }
    }
    eprintln!("raygen: {exact} of {total} directions bit-exact");
    assert!(exact * 2 > total, "most directions should be bit-exact: {exact} of {total}");
}
