//! `--backend auto` on a software adapter: a start-up probe traces the same rays on the GPU
//! kernel the render asked for and on the CPU backend (the golden model on all threads) and
//! picks the faster. On lavapipe the CPU usually wins: llvmpipe runs a kernel's every branch
//! for each SIMD batch, the golden model only the taken one. A hardware adapter is used
//! without a probe.

use hart::bvh::{build, BuildParams};
use hart::golden::{gtu, raygen, unit, wavefront, Ray, RayKind, Tree};
use hart::gpu::tni::{KernelKind, Tni};
use hart::gpu::GpuContext;
use hart::render::RenderSettings;
use std::time::Instant;

/// The probe's view: the built-in cloth's first frame, large enough that a wave's fixed costs
/// do not decide, small enough to take a tenth of a second on lavapipe.
const PROBE_SCENE: &str = "cloth";
const PROBE_SIZE: (u32, u32) = (480, 300);
/// Runs per side; the fastest counts (the first GPU run also compiles its pipeline).
const RUNS: usize = 3;

/// What the probe measured, in Mrays/s.
pub struct Probe {
    pub gpu_mrays: f64,
    pub cpu_mrays: f64,
}

impl Probe {
    pub fn cpu_is_faster(&self) -> bool {
        self.cpu_mrays > self.gpu_mrays
    }
}

/// Traces the probe's primary rays with the settings' kernel on `ctx` and on the CPU.
pub fn run(ctx: &GpuContext, settings: &RenderSettings) -> anyhow::Result<Probe> {
    let s = hart::scene::spec::load(PROBE_SCENE)?;
    let tris = s.triangles_at(0.0);
    let mut bvh =
        build(&tris, &BuildParams { parallel: true, prim_aabb: settings.tni.prim_aabb, ..Default::default() });
    let (prims, accs) = gtu::update(&mut bvh, &tris);
    let verts = gtu::verts_for(settings.tni.ist, &tris, &bvh.perm, &accs);
    let tree = Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &verts };
    let (eye, target, up, fov) = s.camera_at(0.0);
    let rays = raygen::Pinhole::new(eye, target, up, fov, PROBE_SIZE.0, PROBE_SIZE.1).rays();
    let mut tni = Tni::new(ctx)?;
    let gtree = tni.upload(ctx, &tree)?;
    let best = |f: &mut dyn FnMut() -> anyhow::Result<()>| -> anyhow::Result<f64> {
        let mut ms = f64::MAX;
        for _ in 0..RUNS {
            let t0 = Instant::now();
            f()?;
            ms = ms.min(t0.elapsed().as_secs_f64() * 1e3);
        }
        Ok(ms)
    };
    let (tni_cfg, unit_cfg, kernel) = (settings.tni, settings.unit, settings.kernel);
    let gpu_ms = best(&mut || {
        tni.trace(ctx, &gtree, &rays, RayKind::Closest, &tni_cfg, kernel, &unit_cfg, settings.counters)?;
        Ok(())
    })?;
    let cpu_ms = best(&mut || {
        cpu_trace(&rays, &tree, settings);
        Ok(())
    })?;
    let mrays = |ms: f64| rays.len() as f64 / ms / 1e3;
    Ok(Probe { gpu_mrays: mrays(gpu_ms), cpu_mrays: mrays(cpu_ms) })
}

/// The CPU backend's trace of one wave, as `render::cpu` does it.
fn cpu_trace(rays: &[Ray], tree: &Tree, settings: &RenderSettings) {
    if settings.kernel == KernelKind::Emulate {
        let _ = unit::emulate(rays, RayKind::Closest, tree, &settings.tni, &settings.unit);
    } else {
        let _ = wavefront::trace_wave(rays, RayKind::Closest, tree, &settings.tni);
    }
}
