//! hart's T&I unit inside another program: load a glTF scene, build HART's tree (5:1 with
//! primAABB tests), run the GTU's records stage, trace a batch of camera rays on the GPU's
//! `fast` kernel or on the golden model, and print what they hit and the steps they took.
//!
//! ```text
//! cargo run --release --example trace -- [SCENE.gltf|.glb] [gpu|cpu]
//! ```
//!
//! Defaults: `tests/data/gltf/Fox.glb` and the GPU when an adapter exists.

use hart::bvh::{self, BuildParams};
use hart::golden::{gtu, raygen::Pinhole, wavefront, RayKind, TniConfig, Tree};
use hart::gpu::tni::{KernelKind, Tni};
use hart::gpu::GpuContext;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gltf/Fox.glb").into());
    let want_gpu = args.next().as_deref() != Some("cpu");

    // The scene at its first key time, as world-space triangles.
    let scene = hart::scene::gltf::load(&path, None)?;
    let tris = scene.triangles_at(0.0);

    // The CPU's part: a shallow binned-SAH tree; the GTU's: primAABBs and TriAccels in leaf order.
    let params = BuildParams::default();
    let mut tree = bvh::build(&tris, &params);
    let (prims, accs) = gtu::update(&mut tree, &tris);
    let view = Tree { nodes: &tree.nodes, prims: &prims, tris: &accs, verts: &[] };

    // A 64×40 batch of camera rays through the scene's own camera.
    let (eye, target, up, fov) = scene.camera_at(0.0);
    let rays = Pinhole::new(eye, target, up, fov, 64, 40).rays();
    let cfg = TniConfig { prim_aabb: params.prim_aabb, ..TniConfig::default() };

    let ctx = if want_gpu { GpuContext::new().ok() } else { None };
    let results = match &ctx {
        Some(ctx) => {
            let mut tni = Tni::new(ctx)?;
            let gpu_tree = tni.upload(ctx, &view)?;
            let out =
                tni.trace(ctx, &gpu_tree, &rays, RayKind::Closest, &cfg, KernelKind::Fast, &Default::default(), true)?;
            out.results()
        }
        None => wavefront::trace_wave(&rays, RayKind::Closest, &view, &cfg),
    };
    let on = ctx.as_ref().map_or("the golden model (CPU)".to_string(), |c| c.summary.name.clone());
    println!("{}: {} triangles, {} rays on {on}", scene.name, tris.len(), rays.len());

    let mut wave = wavefront::WaveStats::default();
    results.iter().for_each(|(h, s)| wave.add(s, h.is_some()));
    println!("{} hits; {:.2} TRV and {:.2} IST steps per ray", wave.hits, wave.trv_per_ray(), wave.ist_per_ray());
    // The ray through the middle of the image.
    let (hit, stats) = results[rays.len() / 2 + 32];
    match hit {
        Some(h) => println!(
            "centre ray: triangle {} at t = {:.4}, {} TRV / {} IST steps",
            h.id, h.t, stats.trv_steps, stats.ist_steps
        ),
        None => println!("centre ray: no hit, {} TRV steps", stats.trv_steps),
    }
    Ok(())
}
