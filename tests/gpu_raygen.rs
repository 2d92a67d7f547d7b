//! The ray-generation kernel against its Rust twin (`Pinhole::ray`) on every built-in camera:
//! bit for bit on llvmpipe (the kernel keeps its products out of FMA contraction); elsewhere a
//! GPU's square root and division may round differently, within `DIR_ULPS`.

mod common;

use hart::golden::raygen::Pinhole;
use hart::scene;

/// Off llvmpipe: WGSL's sqrt and division need not be correctly rounded, so a direction
/// component may be a few ulps off (or, around zero, a few 1e-7 absolute).
const DIR_ULPS: u32 = 4;

#[test]
fn raygen_matches_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let mut total = 0usize;
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        for (w, h) in [(257, 161), (64, 480)] {
            let (eye, target, up, fov) = s.camera_at(0.5 * s.duration_s);
            let cam = Pinhole::new(eye, target, up, fov, w, h);
            let gpu = hart::gpu::raygen::primary_rays(&ctx, &cam).unwrap();
            let cpu = cam.rays();
            assert_eq!(gpu.len(), cpu.len());
            for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
                let bits = |r: &hart::golden::Ray| {
                    [r.origin, r.dir]
                        .map(|v| v.map(f32::to_bits))
                        .concat()
                        .into_iter()
                        .chain([r.tmin.to_bits(), r.tmax.to_bits()])
                        .collect::<Vec<u32>>()
                };
                if exact {
                    assert_eq!(bits(g), bits(c), "{name} {w}x{h} ray {i}: {g:?} vs {c:?}");
                    continue;
                }
                assert_eq!((g.origin, g.tmin, g.tmax), (c.origin, c.tmin, c.tmax), "{name} ray {i}");
                for a in 0..3 {
                    let d = (g.dir[a].to_bits() as i64 - c.dir[a].to_bits() as i64).unsigned_abs() as u32;
                    let tiny = (g.dir[a] - c.dir[a]).abs() < 1e-6;
                    assert!(d <= DIR_ULPS || tiny, "{name} ray {i}: {:?} vs {:?}", g.dir, c.dir);
                }
            }
            total += cpu.len();
        }
    }
    eprintln!("raygen: {total} rays compared (exact: {exact})");
}
