//! The benchmark's yardstick kernel (`shaders/plain.wgsl`) against its twin (`golden::plain`)
//! on every built-in scene's 1:1 tree, primary, shadow and reflection rays: on llvmpipe each
//! ray's hit (triangle, t, barycentrics) and counters bit for bit. The twin itself gives the
//! full-stack reference traversal's hits (`golden::reference`, written apart from it).

mod common;

use common::{assert_rays_equal, camera_rays, hit_bits, Frame};
use glam::Vec3;
use hart::bvh::BuildParams;
use hart::golden::{plain, reference, wavefront, Hit, RayKind, RayStats, TniConfig};
use hart::gpu::plain::Plain;
use hart::gpu::tni::{results, Tni};
use hart::scene;

#[test]
fn plain_kernel_equals_its_twin() {
    let Some(ctx) = common::gpu() else { return };
    let exact = common::exact(&ctx);
    let kernel = Plain::new(&ctx).unwrap();
    let tni = Tni::new(&ctx).unwrap();
    let mut hits_per_wave: std::collections::BTreeMap<&str, usize> = Default::default();
    for name in scene::spec::builtin_names() {
        let s = scene::spec::load(name).unwrap();
        let t = 0.5 * s.duration_s;
        let f = Frame::of(&s, t, &BuildParams { parallel: true, ..BuildParams::ratio(1.0) });
        let tree = f.tree();
        let gtree = tni.upload(&ctx, &tree).unwrap();
        let primary = camera_rays(&s, t, 96, 60);
        let first = wavefront::trace_wave(&primary, RayKind::Closest, &tree, &TniConfig::default());
        let (shadow, refl) = wavefront::secondary(&primary, &first, &tree, s.light.map(|l| Vec3::from(l.position)));
        for (wave, kind, rays) in [
            ("primary", RayKind::Closest, primary),
            ("shadow", RayKind::Shadow, shadow),
            ("reflection", RayKind::Closest, refl),
        ] {
            let what = format!("{name} {wave}");
            let twin: Vec<(Option<Hit>, RayStats)> = rays.iter().map(|r| plain::trace(r, kind, &tree)).collect();
            for (i, (r, (h, _))) in rays.iter().zip(&twin).enumerate() {
                // The same depth-first order: even shadow rays find the same first hit.
                let want = reference::trace(r, kind, &tree, false);
                assert_eq!(hit_bits(*h), hit_bits(want), "{what}: ray {i}: the twin against the reference");
            }
            *hits_per_wave.entry(wave).or_default() += twin.iter().filter(|(h, _)| h.is_some()).count();
            let out = kernel.trace(&ctx, &gtree, &rays, kind).unwrap();
            assert_rays_equal(&what, exact, &twin, &results(&out.records), true);
        }
    }
    eprintln!("hits per wave type: {hits_per_wave:?} (exact: {exact})");
    assert!(hits_per_wave.len() == 3 && hits_per_wave.values().all(|&n| n > 0), "{hits_per_wave:?}");
}
