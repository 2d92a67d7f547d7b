//! The CPU backend: the golden model's wavefront on all threads. It is the specification of the
//! GPU backend (`gpu::wavefront`): the same waves, queues in the same order, the same shading.

use super::KernelKind;
use super::{Backend, FrameImage, FrameInput, GtuStats, RenderSettings, WaveKind, WaveReport};
use crate::cycle::WaveRays;
use crate::golden::gtu;
use crate::golden::shade::{
    count_skips, shade_hit, shade_shadow, Emit, FrameNormals, Path, ShadeRules, ShadeScene, Skips,
};
use crate::golden::unit::{emulate_in, FrameCaches, UnitReport};
use crate::golden::wavefront::{trace_wave, WaveStats};
use crate::golden::{Hit, Ray, RayKind, RayStats};
use rayon::prelude::*;
use std::cell::RefCell;
use web_time::Instant;

pub struct CpuBackend;

/// Traces one wave (its rays, their paths, which wave it is): hits and counters, and the
/// caches' counters when emulated.
pub type TraceFn<'t> = dyn Fn(&[Ray], &[Path], WaveKind, &ShadeScene, &RenderSettings) -> (Vec<(Option<Hit>, RayStats)>, Option<UnitReport>)
    + 't;

/// A wave as the frame traced it: its rays and each ray's pixel, in order (what the cycle-level
/// simulation needs to let a ray's children follow it, [`cycle_waves`]).
#[derive(Clone, Debug)]
pub struct TracedWave {
    pub wave: WaveKind,
    pub rays: Vec<Ray>,
    pub pixels: Vec<u32>,
}

/// The waves a frame traced, each ray of a secondary wave tied to its parent by pixel (one ray
/// a pixel in every wave: one primary ray, one reflection and one shadow ray per hit): a shadow
/// wave's parents are the closest-hit wave traced just before it, a reflection wave's the
/// closest-hit wave before it, within each tile (a primary wave starts a tile).
pub fn cycle_waves(traced: &[TracedWave]) -> Result<Vec<WaveRays<'_>>, String> {
    let mut out = Vec::with_capacity(traced.len());
    let mut closest: Option<usize> = None;
    let mut index: Vec<u32> = Vec::new();
    for (i, w) in traced.iter().enumerate() {
        let parent = match (w.wave, closest) {
            (WaveKind::Primary, _) => None,
            (_, None) => return Err(format!("wave {i} ({:?}) has no closest-hit wave before it", w.wave)),
            (_, Some(p)) => {
                let parents = w
                    .pixels
                    .iter()
                    .map(|&px| match index.get(px as usize) {
                        Some(&j) if j != u32::MAX => Ok(j),
                        _ => Err(format!("wave {i}: pixel {px} has no ray in wave {p}")),
                    })
                    .collect::<Result<Vec<u32>, String>>()?;
                Some((p, parents))
            }
        };
        if w.wave != WaveKind::Shadow {
            closest = Some(i);
            index.clear();
            let len = w.pixels.iter().max().map_or(0, |&m| m as usize + 1);
            index.resize(len, u32::MAX);
            for (j, &px) in w.pixels.iter().enumerate() {
                if std::mem::replace(&mut index[px as usize], j as u32) != u32::MAX {
                    return Err(format!("wave {i}: pixel {px} has two rays; the mixed order needs one a pixel"));
                }
            }
        }
        out.push(WaveRays { kind: w.wave.ray_kind(), rays: &w.rays, parent });
    }
    Ok(out)
}

/// Traces one wave of a frame on the golden model: with `emulate`, on the emulated units (cache
/// counters), whose caches `frame` keeps between the waves when they stay warm.
fn trace(
    frame: &RefCell<FrameCaches>,
    rays: &[Ray],
    kind: RayKind,
    f: &ShadeScene,
    s: &RenderSettings,
) -> (Vec<(Option<Hit>, RayStats)>, Option<UnitReport>) {
    if s.kernel == KernelKind::Emulate {
        let (r, rep) = emulate_in(&mut frame.borrow_mut(), rays, kind, &f.tree, &s.tni, &s.unit);
        (r, Some(rep))
    } else {
        (trace_wave(rays, kind, &f.tree, &s.tni), None)
    }
}

fn report(
    kind: WaveKind,
    bounce: u32,
    res: &[(Option<Hit>, RayStats)],
    caches: Option<UnitReport>,
    s: &RenderSettings,
    ms: f64,
) -> WaveReport {
    let stats = s.counters.then(|| {
        let mut w = WaveStats::default();
        for (h, st) in res {
            w.add(st, h.is_some());
        }
        w
    });
    WaveReport { kind, bounce, rays: res.len() as u64, stats, caches, trace_ms: ms }
}

impl Backend for CpuBackend {
    fn label(&self) -> String {
        format!("cpu (golden model, {} threads)", rayon::current_num_threads())
    }

    fn render(&mut self, input: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
        Ok(self.render_in_chunks(input, s, SHADE_CHUNK))
    }
}

impl CpuBackend {
    /// A frame with its waves shaded in tasks of `shade_chunk` rays ([`shade_wave`]): the image,
    /// queues and counters do not depend on it (the tests render with several).
    pub fn render_in_chunks(&self, input: &FrameInput, s: &RenderSettings, shade_chunk: usize) -> FrameImage {
        self.render_then(input, s, shade_chunk, false, |_, _| ()).0
    }

    /// A frame as [`CpuBackend::render_in_chunks`] makes it, then `then` on the frame's tree and,
    /// with `record`, every wave the frame traced ([`TracedWave`], in the order traced).
    pub fn render_then<T>(
        &self,
        input: &FrameInput,
        s: &RenderSettings,
        shade_chunk: usize,
        record: bool,
        then: impl FnOnce(&crate::golden::Tree, Vec<TracedWave>) -> T,
    ) -> (FrameImage, T) {
        // The GTU's twin: records in leaf order and the refit of the frame's topology.
        let tg = Instant::now();
        let mut bvh = (*input.topology.bvh).clone();
        let (prims, accs) = gtu::geometry(input.tris, &bvh.perm);
        let verts = gtu::verts_for(s.tni.ist, input.tris, &bvh.perm, &accs);
        let tr = Instant::now();
        crate::bvh::refit(&mut bvh, &prims);
        let gtu = GtuStats {
            ms: tg.elapsed().as_secs_f64() * 1e3,
            refit_ms: tr.elapsed().as_secs_f64() * 1e3,
            records: prims.len() as u32,
            nodes_refit: bvh.node_count() as u32,
            levels: bvh.levels.len() as u32,
            upload_bytes: 0,
            copied_bytes: 0,
        };
        let smooth = input.smooth_normals(s.normals);
        let f = &ShadeScene {
            tree: crate::golden::Tree { nodes: &bvh.nodes, prims: &prims, tris: &accs, verts: &verts },
            tri_material: input.tri_material,
            materials: input.materials,
            light: input.light,
            normals: smooth.as_ref().map(FrameNormals::view),
        };
        // A frame starts with empty caches.
        let frame = RefCell::new(FrameCaches::default());
        let traced = RefCell::new(Vec::new());
        let tracer = |rays: &[Ray], paths: &[Path], wave: WaveKind, f: &ShadeScene, s: &RenderSettings| {
            if record {
                let pixels = paths.iter().map(|p| p.pixel).collect();
                traced.borrow_mut().push(TracedWave { wave, rays: rays.to_vec(), pixels });
            }
            trace(&frame, rays, wave.ray_kind(), f, s)
        };
        let img = wavefront(input, s, f, gtu, &tracer, shade_chunk);
        let out = then(&f.tree, traced.into_inner());
        (img, out)
    }
}

/// Rays shaded per task of [`shade_wave`]: large enough that the tasks' own vectors cost
/// little, small enough that both threads get work on a short wave.
pub const SHADE_CHUNK: usize = 4096;

/// The part of a wave that one task shades: what it adds to which pixel, in ray order, its skip
/// counts, and the shadow and reflection rays it emits, in ray order.
#[derive(Default)]
struct ShadedChunk {
    adds: Vec<(u32, glam::Vec3)>,
    out: Emitted,
}

/// A queue of rays and their paths.
type Queue = (Vec<Ray>, Vec<Path>);

/// What shading emits: the shadow and reflection queues, and the counts of the rays it did not
/// emit, by reason.
#[derive(Default)]
struct Emitted {
    shadow: Queue,
    reflection: Queue,
    skips: Skips,
}

fn emit(queue: &mut Queue, e: Emit) {
    if e.is_some() {
        queue.0.push(e.ray);
        queue.1.push(e.path);
    }
}

/// Shades a wave's closest hits in chunks of `chunk` rays on all threads, then, chunk by chunk,
/// adds their light to `image` and gathers their emitted rays: in ray order, so the queues come
/// out as `golden::shade::compact` (the twin of compact.wgsl) makes them from the whole wave's
/// slots, without a wave-long vector of every ray's `Shaded` and two of its emitted-ray slots.
fn shade_wave(
    rays: &[Ray],
    res: &[(Option<Hit>, RayStats)],
    paths: &[Path],
    f: &ShadeScene,
    rules: ShadeRules,
    chunk: usize,
    image: &mut [[f32; 4]],
) -> Emitted {
    let chunks: Vec<ShadedChunk> = rays
        .par_chunks(chunk)
        .zip(res.par_chunks(chunk))
        .zip(paths.par_chunks(chunk))
        .map(|((rays, res), paths)| {
            let mut c = ShadedChunk { adds: Vec::with_capacity(rays.len()), ..Default::default() };
            for ((r, (h, _)), p) in rays.iter().zip(res).zip(paths) {
                let sh = shade_hit(r, *h, *p, f, rules);
                c.adds.push((p.pixel, sh.add));
                count_skips(&mut c.out.skips, sh.skips);
                emit(&mut c.out.shadow, sh.shadow);
                emit(&mut c.out.reflection, sh.reflection);
            }
            c
        })
        .collect();
    let len = |q: fn(&Emitted) -> &Queue| chunks.iter().map(|c| q(&c.out).0.len()).sum::<usize>();
    let (ns, nr) = (len(|e| &e.shadow), len(|e| &e.reflection));
    let mut out = Emitted {
        shadow: (Vec::with_capacity(ns), Vec::with_capacity(ns)),
        reflection: (Vec::with_capacity(nr), Vec::with_capacity(nr)),
        skips: Skips::default(),
    };
    for c in chunks {
        for (pixel, a) in c.adds {
            add_light(image, pixel, a);
        }
        out.skips.merge(&c.out.skips);
        out.shadow.0.extend(c.out.shadow.0);
        out.shadow.1.extend(c.out.shadow.1);
        out.reflection.0.extend(c.out.reflection.0);
        out.reflection.1.extend(c.out.reflection.1);
    }
    out
}

fn add_light(image: &mut [[f32; 4]], pixel: u32, c: glam::Vec3) {
    let p = &mut image[pixel as usize];
    p[0] += c.x;
    p[1] += c.y;
    p[2] += c.z;
}

/// The frame's waves on the CPU with `tracer`: the golden model, or the f64 oracle for a
/// reference image (`crate::accuracy`); tile by tile ([`super::tiles`]), shaded in tasks of
/// `shade_chunk` rays.
pub fn wavefront(
    input: &FrameInput,
    s: &RenderSettings,
    f: &ShadeScene,
    gtu: GtuStats,
    tracer: &TraceFn,
    shade_chunk: usize,
) -> FrameImage {
    let t0 = Instant::now();
    let mut image = vec![[0.0f32; 4]; s.pixels()];
    let mut waves = Vec::new();
    let mut skips = Skips::default();
    let mut trace_ms = 0.0;
    let tiles = s.tiles();
    for tile in &tiles {
        let (rays, pixels) = input.cam.rays_of(s.unit.order, tile.clone());
        // Each primary ray's path adds to its slot of `image`.
        let trace = |slots: Vec<u32>, image: &mut [[f32; 4]]| {
            let paths = slots.into_iter().map(|pixel| Path { weight: [1.0; 3], pixel }).collect();
            tile_waves(rays, paths, s, f, tracer, shade_chunk, image, &mut waves, &mut skips, &mut trace_ms)
        };
        if tiles.len() == 1 {
            trace(pixels, &mut image);
        } else {
            let mut t = vec![[0.0f32; 4]; pixels.len()];
            trace((0..pixels.len() as u32).collect(), &mut t);
            super::tiles::scatter(&mut image, &t, &pixels);
        }
    }
    let total = t0.elapsed().as_secs_f64() * 1e3;
    FrameImage {
        width: s.width,
        height: s.height,
        linear: image,
        waves: super::tiles::merge_waves(waves),
        skips,
        gtu,
        trace_ms,
        shade_ms: total - trace_ms,
        slot: None,
    }
}

/// One tile's waves from its primary rays and their paths, into `image` (at the paths'
/// `pixel`); its waves, skips and trace time added to the frame's.
#[allow(clippy::too_many_arguments)]
fn tile_waves(
    mut rays: Vec<Ray>,
    mut paths: Vec<Path>,
    s: &RenderSettings,
    f: &ShadeScene,
    tracer: &TraceFn,
    shade_chunk: usize,
    image: &mut [[f32; 4]],
    waves: &mut Vec<WaveReport>,
    skips: &mut Skips,
    trace_ms: &mut f64,
) {
    for bounce in 0..=s.depth {
        let last = bounce == s.depth;
        let t = Instant::now();
        let kind = if bounce == 0 { WaveKind::Primary } else { WaveKind::Reflection };
        let (res, caches) = tracer(&rays, &paths, kind, f, s);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        *trace_ms += ms;
        waves.push(report(kind, bounce, &res, caches, s, ms));
        let rules = ShadeRules { last, forced: s.forced, offset: s.offset };
        let e = shade_wave(&rays, &res, &paths, f, rules, shade_chunk, image);
        skips.merge(&e.skips);
        let ((srays, spaths), (rrays, rpaths)) = (e.shadow, e.reflection);
        if !srays.is_empty() {
            let t = Instant::now();
            let (sres, caches) = tracer(&srays, &spaths, WaveKind::Shadow, f, s);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            *trace_ms += ms;
            waves.push(report(WaveKind::Shadow, bounce, &sres, caches, s, ms));
            for ((h, _), p) in sres.iter().zip(&spaths) {
                add_light(image, p.pixel, shade_shadow(h.is_some(), *p));
            }
        }
        if last || rrays.is_empty() {
            break;
        }
        rays = rrays;
        paths = rpaths;
    }
}
