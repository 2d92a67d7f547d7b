//! The GPU backend of the renderer: the wavefront of `render::cpu` with every stage a kernel and
//! every queue on the GPU. Per bounce: trace (tni.wgsl) → counter totals (wave_stats.wgsl, only
//! when counting) → shade (shade.wgsl) → compact the shadow and reflection slots into queues
//! (compact.wgsl) → trace the shadow queue → add the unshadowed light. Only the queue lengths
//! (4 bytes each), the counter partials and the final image come back to the host.

use super::gtu::GpuGtu;
use super::pages::Paging;
use super::raygen::CameraParams;
use super::slots::{SlotRing, Stage};
use super::tni::{hit_buffer, read_async, read_at_async, GpuTree, Tni};
use super::{buffer_init, shaders, storage_buffer, GpuContext, GpuError, Kernel, StageScope};
use crate::golden::shade::{Emit, Path, ShadeMaterial, Skips, TriShade};
const _: () = assert!(std::mem::size_of::<TriShade>() == 64);
use crate::golden::wavefront::WaveStats;
use crate::golden::{Ray, RayKind};
#[cfg(not(target_arch = "wasm32"))]
use crate::render::Backend;
use crate::render::{FrameImage, FrameInput, GtuStats, RenderSettings, WaveKind, WaveReport};
use web_time::Instant;

/// Rays per workgroup of the shading, compaction and counting kernels.
const WG: u32 = 256;

/// Slots each invocation of compact.wgsl's `scan_blocks` counts (its `RUN`).
pub const COMPACT_RUN: u32 = 16;

/// The shading workgroups of a tile of `tile_rays`, each with its skip counters in the image.
fn skip_words(tile_rays: u32) -> u64 {
    tile_rays.div_ceil(WG) as u64
}

/// `scan_blocks`' workgroups (the scan's blocks) for `count` slots in runs of `run`.
pub fn compact_blocks(count: u32, run: u32) -> u32 {
    count.div_ceil(WG * run)
}

crate::wgsl_struct! {
    /// `ShadeParams` of shade.wgsl: one shading dispatch.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct ShadeParams {
        light: [f32; 3],
        intensity: f32,
        ray_count: u32,
        has_light: u32,
        /// The last bounce: no reflection rays, reflectivity treated as 0.
        last: u32,
        /// The paper's workload: emit rays even when their weight is zero.
        forced: u32,
        /// The queues' length (the tile's rays): `image` holds the tile's pixels, then two
        /// words a workgroup of the skip counters.
        tile_rays: u32,
        /// Secondary-ray origins: 0 Wächter-Binder's offset, 1 a fixed step of OFFSET_EPSILON.
        offset: u32,
        /// Always 0 (`opaque_with`).
        zero: u32,
        /// Shading normals interpolated from the corners' normals of `tri_shade` (1) or the
        /// triangles' own (0).
        smooth_normals: u32,
    }
}

crate::wgsl_struct! {
    /// `CompactParams` of compact.wgsl: the emitted slots and their scan blocks.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct CompactParams {
        pub count: u32,
        pub blocks: u32,
        pub pad0: u32,
        pub pad1: u32,
    }
}

crate::wgsl_struct! {
    /// `StatsParams` of wave_stats.wgsl: the hit records to total.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct StatsParams {
        count: u32,
        pad0: u32,
        pad1: u32,
        pad2: u32,
    }
}

/// The buffers of one tile size (the most rays a tile of the frame has), kept between frames.
struct Queues {
    tile_rays: u32,
    /// The closest-hit wave being traced, and the reflection queue being filled (swapped per
    /// bounce), each with its paths.
    rays: [wgpu::Buffer; 2],
    paths: [wgpu::Buffer; 2],
    shadow_rays: wgpu::Buffer,
    shadow_paths: wgpu::Buffer,
    hits: wgpu::Buffer,
    emit_shadow: wgpu::Buffer,
    emit_reflection: wgpu::Buffer,
    offsets: wgpu::Buffer,
    block_sums: wgpu::Buffer,
    total: wgpu::Buffer,
    /// The tile's image, a slot per primary ray, then the shading workgroups' skip counters
    /// (two 16-byte words each, from slot `tile_rays`); and each primary ray's pixel.
    image: wgpu::Buffer,
    pixels: wgpu::Buffer,
    partials: wgpu::Buffer,
}

/// What a frame's waves read and write: the queues, the shading records, the tree, and whether
/// the records carry vertex normals.
#[derive(Clone, Copy)]
struct WaveBuffers<'a> {
    q: &'a Queues,
    m: &'a Materials,
    tree: &'a GpuTree,
    smooth: bool,
}

/// The frame's shading records on the GPU (`TriShade`, one per triangle). Flat-shaded, they
/// hold the materials alone and stay while the scene's materials do; smooth-shaded, they carry
/// the frame's vertex normals and are written every frame.
struct Materials {
    host: (Vec<ShadeMaterial>, Vec<u32>),
    smooth: bool,
    tri_shade: wgpu::Buffer,
}

pub struct GpuBackend {
    pub ctx: GpuContext,
    pub tni: Tni,
    raygen: Kernel,
    shade_hits: Kernel,
    shade_shadow: Kernel,
    scan_blocks: Kernel,
    scan_tops: Kernel,
    scatter: Kernel,
    wave_stats: Kernel,
    queues: Option<Queues>,
    materials: Option<Materials>,
    /// The GTU of the scene being rendered (keyed by the scene's address and size).
    gtu: Option<((usize, u64), GpuGtu)>,
    /// Fault injection: the next frame asks for a buffer larger than the adapter allows.
    fail_allocation: bool,
    /// Triple buffering of the tree (`gpu::slots`): the ring's state, each slot's GTU report
    /// until its T&I stage, and the next frame's sequence number.
    pipeline: bool,
    ring: SlotRing,
    slot_gtu: Vec<Option<SlotGtu>>,
    next_seq: u64,
    check_slot: Kernel,
    check_slots: bool,
}

/// A slot's GTU report, kept from its GTU stage to its T&I stage.
#[derive(Clone)]
struct SlotGtu {
    seq: u64,
    stats: GtuStats,
    /// When the GTU stage began encoding.
    gtu_start: Option<Instant>,
    /// When the device was seen to finish the GTU pass (pipelined: it was not waited for).
    done: std::sync::Arc<std::sync::Mutex<Option<Instant>>>,
}

/// The buffers of one T&I stage's slot check.
struct SlotCheck {
    params: wgpu::Buffer,
    generation: wgpu::Buffer,
    result: wgpu::Buffer,
}

fn ownership(e: crate::gpu::slots::OwnershipError) -> GpuError {
    GpuError::Validation { what: "tree slots".into(), message: e.to_string() }
}

impl GpuBackend {
    pub fn new(ctx: GpuContext) -> Result<GpuBackend, GpuError> {
        let tni = Tni::new(&ctx)?;
        let (shade, compact, stats) = (shaders::shade(), shaders::compact(), shaders::wave_stats());
        let check_slot = Kernel::new(&ctx, "check_slot", &shaders::slot_check(), "check_slot", &[])?;
        Ok(GpuBackend {
            raygen: Kernel::new(&ctx, "raygen", &shaders::raygen(), "raygen", &[])?,
            shade_hits: Kernel::new(&ctx, "shade_hits", &shade, "shade_hits", &[])?,
            shade_shadow: Kernel::new(&ctx, "shade_shadow", &shade, "shade_shadow", &[])?,
            scan_blocks: Kernel::new(&ctx, "scan_blocks", &compact, "scan_blocks", &[])?,
            scan_tops: Kernel::new(&ctx, "scan_tops", &compact, "scan_tops", &[])?,
            scatter: Kernel::new(&ctx, "scatter", &compact, "scatter", &[])?,
            wave_stats: Kernel::new(&ctx, "wave_stats", &stats, "wave_stats", &[])?,
            ctx,
            tni,
            queues: None,
            materials: None,
            gtu: None,
            fail_allocation: false,
            pipeline: false,
            ring: SlotRing::new(1, 0),
            slot_gtu: vec![None],
            next_seq: 0,
            check_slot,
            check_slots: std::env::var("HART_CHECK_SLOTS").is_ok_and(|v| v == "1"),
        })
    }

    /// The most rays one tile of a frame may have: every per-ray buffer must fit one storage
    /// binding, and a dispatch has at most 65,535 workgroups. At least
    /// [`crate::render::MAX_TILE_RAYS`] on every WebGPU device.
    pub fn max_tile_rays(&self) -> u64 {
        crate::gpu::tni::max_wave_rays(&self.ctx).min(65_535 * WG as u64)
    }

    /// The length of the frame's largest tile, or an error when this adapter cannot hold it
    /// ([`Self::max_tile_rays`]; every WebGPU device holds the default tiles).
    pub fn check_tiles(&self, s: &RenderSettings) -> Result<u32, GpuError> {
        let tile_rays = s.tiles().iter().map(|t| t.len() as u32).max().unwrap_or(0);
        if tile_rays as u64 <= self.max_tile_rays() {
            return Ok(tile_rays);
        }
        Err(GpuError::Validation {
            what: format!("--tile-rays {}", s.tile_rays),
            message: format!(
                "tiles of {tile_rays} rays exceed the {} a tile may have on this adapter (storage binding \
                 limit {} MiB)",
                self.max_tile_rays(),
                self.ctx.summary.max_storage_buffer_binding_size >> 20
            ),
        })
    }

    fn queues(&mut self, tile_rays: u32) -> &Queues {
        if self.queues.as_ref().is_none_or(|q| q.tile_rays != tile_rays) {
            let ctx = &self.ctx;
            let n = tile_rays as u64;
            let blocks = tile_rays.div_ceil(WG) as u64;
            let ray = |l: &str| storage_buffer(ctx, l, n * 32);
            let path = |l: &str| storage_buffer(ctx, l, n * 16);
            self.queues = Some(Queues {
                tile_rays,
                rays: [ray("rays a"), ray("rays b")],
                paths: [path("paths a"), path("paths b")],
                shadow_rays: ray("shadow rays"),
                shadow_paths: path("shadow paths"),
                hits: hit_buffer(ctx, tile_rays as usize),
                emit_shadow: storage_buffer(ctx, "emitted shadow rays", n * 48),
                emit_reflection: storage_buffer(ctx, "emitted reflection rays", n * 48),
                offsets: storage_buffer(ctx, "compaction offsets", n * 4),
                block_sums: storage_buffer(ctx, "compaction block sums", blocks * 4),
                total: storage_buffer(ctx, "queue length", 16),
                image: storage_buffer(ctx, "image", (n + 2 * skip_words(tile_rays)) * 16),
                pixels: storage_buffer(ctx, "pixels", n * 4),
                partials: storage_buffer(ctx, "wave counter partials", blocks * 6 * 4),
            });
        }
        self.queues.as_ref().expect("made above")
    }

    /// The frame's shading records: made for new materials, and written every frame when
    /// smooth-shaded (the vertex normals follow the animation).
    fn materials(&mut self, f: &FrameInput, smooth: bool) {
        let (mats, tri_material) = (f.materials, f.tri_material);
        let same = |m: &Materials| m.host.0 == mats && m.host.1 == tri_material && m.smooth == smooth;
        if !smooth && self.materials.as_ref().is_some_and(same) {
            return;
        }
        let normals = smooth.then(|| f.smooth_normals(crate::render::Normals::Smooth)).flatten();
        let records = crate::golden::shade::tri_shade(mats, tri_material, normals.as_ref());
        let bytes: &[u8] = if records.is_empty() { &[0; 64] } else { bytemuck::cast_slice(&records) };
        match self.materials.as_ref().filter(|m| m.tri_shade.size() == bytes.len() as u64) {
            // The frame's normals into the records of the frame before.
            Some(m) if same(m) => self.ctx.queue.write_buffer(&m.tri_shade, 0, bytes),
            _ => {
                self.materials = Some(Materials {
                    host: (mats.to_vec(), tri_material.to_vec()),
                    smooth,
                    tri_shade: buffer_init(
                        &self.ctx,
                        "shading records",
                        bytes,
                        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    ),
                })
            }
        }
    }

    /// Submits the encoder's work and waits for it.
    async fn finish(&self, enc: wgpu::CommandEncoder) -> Result<(), GpuError> {
        self.ctx.queue.submit([enc.finish()]);
        self.ctx.idle("wavefront").await
    }

    /// Packs the non-empty slots of `emits` (the first `count`) into `rays`/`paths`; returns
    /// their number.
    async fn compact(
        &self,
        q: &Queues,
        emits: &wgpu::Buffer,
        count: u32,
        rays: &wgpu::Buffer,
        paths: &wgpu::Buffer,
    ) -> Result<u32, GpuError> {
        let blocks = compact_blocks(count, COMPACT_RUN);
        let params = buffer_init(
            &self.ctx,
            "compact params",
            bytemuck::bytes_of(&CompactParams { count, blocks, pad0: 0, pad1: 0 }),
            wgpu::BufferUsages::STORAGE,
        );
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let p = &params;
        self.scan_blocks.encode(
            &self.ctx,
            &mut enc,
            &[(0, p), (1, emits), (2, &q.offsets), (3, &q.block_sums)],
            blocks,
        );
        self.scan_tops.encode(&self.ctx, &mut enc, &[(0, p), (3, &q.block_sums), (6, &q.total)], 1);
        self.scatter.encode(
            &self.ctx,
            &mut enc,
            &[(0, p), (1, emits), (2, &q.offsets), (3, &q.block_sums), (4, rays), (5, paths)],
            count.div_ceil(WG),
        );
        self.finish(enc).await?;
        Ok(read_async::<u32>(&self.ctx, &q.total, 4).await?[0])
    }

    /// Counter totals of the first `count` hit records.
    async fn wave_stats(&self, q: &Queues, count: u32) -> Result<WaveStats, GpuError> {
        let blocks = count.div_ceil(WG);
        let params = buffer_init(
            &self.ctx,
            "stats params",
            bytemuck::bytes_of(&StatsParams { count, pad0: 0, pad1: 0, pad2: 0 }),
            wgpu::BufferUsages::STORAGE,
        );
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.wave_stats.encode(&self.ctx, &mut enc, &[(0, &params), (1, &q.hits), (2, &q.partials)], blocks);
        self.finish(enc).await?;
        let p: Vec<u32> = read_async(&self.ctx, &q.partials, blocks as u64 * 24).await?;
        let mut s = WaveStats { rays: count as u64, ..Default::default() };
        for c in p.chunks_exact(6) {
            s.hits += c[0] as u64;
            s.trv_steps += c[1] as u64;
            s.ist_steps += c[2] as u64;
            s.restarts += c[3] as u64;
            s.node_visits += c[4] as u64;
            s.prim_tests += c[5] as u64;
        }
        Ok(s)
    }

    /// Traces one wave (`count` rays of `rays` into `q.hits`) and reports it.
    #[allow(clippy::too_many_arguments)]
    async fn trace(
        &mut self,
        q: &Queues,
        tree: &GpuTree,
        rays: &wgpu::Buffer,
        count: u32,
        ray_kind: RayKind,
        s: &RenderSettings,
        kind: WaveKind,
        bounce: u32,
    ) -> Result<WaveReport, GpuError> {
        let w = self
            .tni
            .trace_wave(&self.ctx, tree, rays, count, &q.hits, ray_kind, &s.tni, s.kernel, &s.unit, s.counters)
            .await?;
        let stats = if s.counters { Some(self.wave_stats(q, count).await?) } else { None };
        Ok(WaveReport { kind, bounce, rays: count as u64, stats, caches: w.caches, trace_ms: w.gpu_ms })
    }

    /// Three tree slots with the pipeline on, one without (see [`Backend::set_pipeline`]).
    fn slot_count(&self) -> usize {
        if self.pipeline {
            3
        } else {
            1
        }
    }

    /// The upload stage: the scene's GTU (made for a new scene), then frame `seq`'s topology
    /// into its slot.
    async fn stage_upload(&mut self, f: &FrameInput<'_>, s: &RenderSettings) -> Result<u64, GpuError> {
        let scope = StageScope::push(&self.ctx.device);
        // The GTU's buffers belong to one scene: a different scene (even one at the same
        // address, as a loop's scenes often are) gets new ones, and frames of the old one in
        // flight are dropped with it.
        let key = (f.scene as *const _ as usize, crate::scene::hash::fingerprint(f.scene));
        let n = self.slot_count();
        if self.gtu.as_ref().is_none_or(|(k, g)| *k != key || g.slot_count() != n) {
            self.gtu = None;
            self.ring = SlotRing::new(n, self.next_seq);
            self.slot_gtu = vec![None; n];
            self.gtu = Some((key, GpuGtu::with_slots(&self.ctx, f.scene, n)?));
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        let slot = self.ring.enter(seq, Stage::Upload).map_err(ownership)?;
        let (_, gtu) = self.gtu.as_mut().expect("made above");
        gtu.set_watertight(s.tni.ist == crate::golden::Ist::Watertight);
        let rep = gtu.upload(&self.ctx, slot, f.topology.id, &f.topology.bvh, seq);
        scope.pop_async("the upload stage (topology and leaf order)").await?;
        let rep = rep?;
        self.slot_gtu[slot] = Some(SlotGtu {
            seq,
            stats: GtuStats { upload_bytes: rep.upload_bytes, copied_bytes: rep.copied_bytes, ..Default::default() },
            gtu_start: None,
            done: Default::default(),
        });
        Ok(seq)
    }

    /// The GTU stage of frame `seq`; without the pipeline it waits for the device.
    async fn stage_gtu(&mut self, seq: u64, f: &FrameInput<'_>) -> Result<(), GpuError> {
        let slot = self.ring.enter(seq, Stage::Gtu).map_err(ownership)?;
        let scope = StageScope::push(&self.ctx.device);
        if std::mem::take(&mut self.fail_allocation) {
            let _too_large = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("fault injection: larger than the adapter allows"),
                size: self.ctx.device.limits().max_buffer_size.saturating_add(256),
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
        }
        let wait = !self.pipeline;
        let (_, gtu) = self.gtu.as_mut().expect("made by the upload stage");
        let start = Instant::now();
        let rep = gtu.gtu(&self.ctx, f.scene, f.time, slot, seq, wait).await;
        scope.pop_async("the GTU stage (buffers, records, refit)").await?;
        let r = rep?;
        let g = self.slot_gtu[slot].as_mut().filter(|g| g.seq == seq).expect("set by the upload stage");
        g.stats = GtuStats {
            ms: r.ms,
            refit_ms: r.refit_ms,
            upload_bytes: g.stats.upload_bytes + r.upload_bytes,
            records: r.records,
            nodes_refit: r.nodes_refit,
            levels: r.levels,
            copied_bytes: g.stats.copied_bytes,
        };
        g.gtu_start = Some(start);
        if !wait {
            // When the device finished the GTU pass: observed at the T&I stage's first wait.
            let done = g.done.clone();
            self.ctx.queue.on_submitted_work_done(move || {
                *done.lock().unwrap_or_else(|e| e.into_inner()) = Some(Instant::now());
            });
        }
        Ok(())
    }

    /// The T&I stage of frame `seq`: the waves on its slot's tree, with the slot check at the
    /// start and the end when it is on.
    async fn stage_tni(&mut self, seq: u64, f: &FrameInput<'_>, s: &RenderSettings) -> Result<FrameImage, GpuError> {
        let tile_rays = self.check_tiles(s)?;
        let slot = self.ring.enter(seq, Stage::Tni).map_err(ownership)?;
        let scope = StageScope::push(&self.ctx.device);
        let smooth = s.normals == crate::render::Normals::Smooth;
        self.materials(f, smooth);
        self.queues(tile_rays);
        // Taken out of `self` for the frame, so the kernels can be borrowed beside them.
        let q = self.queues.take().expect("made above");
        let m = self.materials.take().expect("made above");
        let (key, gtu) = self.gtu.take().expect("made by the upload stage");
        let r = async {
            let tree = gtu.slot_tree(slot).expect("uploaded");
            self.shade_for(tree.paging)?;
            let check = self.check_slots.then(|| self.slot_check(tree, seq));
            let b = WaveBuffers { q: &q, m: &m, tree, smooth };
            let img = self.waves(f, s, &b).await?;
            if let Some(c) = check {
                self.slot_check_end(c, slot, seq).await?;
            }
            Ok::<_, GpuError>(img)
        }
        .await;
        self.gtu = Some((key, gtu));
        self.queues = Some(q);
        self.materials = Some(m);
        scope.pop_async("the T&I and shading stage (ray waves)").await?;
        let mut img = r?;
        self.ring.release(seq).map_err(ownership)?;
        let g = self.slot_gtu[slot].take().filter(|g| g.seq == seq).expect("set by the GTU stage");
        img.gtu = g.stats;
        if let (Some(done), Some(start)) = (*g.done.lock().unwrap_or_else(|e| e.into_inner()), g.gtu_start) {
            img.gtu.ms = (done - start).as_secs_f64() * 1e3;
        }
        img.slot = Some(slot as u32);
        Ok(img)
    }

    /// Dispatches the slot check at the start of a T&I stage; returns its buffers for the end.
    fn slot_check(&self, tree: &GpuTree, seq: u64) -> SlotCheck {
        let generation = tree.generation.clone().expect("a GTU tree has a generation word");
        let expected = crate::gpu::slots::CheckParams { expected: crate::gpu::slots::stamp(seq, Stage::Gtu) };
        let params =
            buffer_init(&self.ctx, "slot check params", bytemuck::bytes_of(&expected), wgpu::BufferUsages::STORAGE);
        let result = storage_buffer(&self.ctx, "slot check result", 32);
        let c = SlotCheck { params, generation, result };
        self.dispatch_check(&c);
        c
    }

    /// Submits one run of `check_slot` (queue order places it between the T&I stage's passes).
    fn dispatch_check(&self, c: &SlotCheck) {
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        self.check_slot.encode(&self.ctx, &mut enc, &[(0, &c.params), (1, &c.generation), (2, &c.result)], 1);
        self.ctx.queue.submit([enc.finish()]);
    }

    /// The slot check at the end of a T&I stage: both checks must have found the frame's stamp.
    async fn slot_check_end(&self, c: SlotCheck, slot: usize, seq: u64) -> Result<(), GpuError> {
        self.dispatch_check(&c);
        let r: Vec<u32> = read_async(&self.ctx, &c.result, 32).await?;
        if r[0] != 2 || r[1] != 0 {
            let found = r[2] as u64 | (r[3] as u64) << 32;
            return Err(GpuError::Validation {
                what: "tree slots".into(),
                message: format!(
                    "frame {seq}'s T&I stage read a tree (slot {slot}) that does not hold its GTU's stamp: the \
                     device found frame {found}'s, stage {} ({} of {} checks failed): another frame's stage wrote \
                     the slot, or the T&I read the wrong one",
                    r[4], r[1], r[0]
                ),
            });
        }
        Ok(())
    }

    /// The tree slots' state transitions since the slots were last made (for the tests: four
    /// per frame, upload, GTU, T&I and release).
    pub fn slot_transitions(&self) -> u64 {
        self.ring.transitions
    }

    /// Turns the device-side slot check on or off (on by default under `HART_CHECK_SLOTS=1`).
    pub fn set_slot_check(&mut self, on: bool) {
        self.check_slots = on;
    }

    /// The bindings the largest array of the last frame's tree took (`gpu::pages`).
    pub fn tree_pages(&self) -> Option<u32> {
        self.gtu.as_ref().and_then(|(_, g)| g.tree()).map(|t| t.pages())
    }

    /// Compiles the shading kernels again when a scene's arrays are split differently.
    fn shade_for(&mut self, paging: Paging) -> Result<(), GpuError> {
        if self.shade_hits.paging() != paging {
            let shade = shaders::shade();
            self.shade_hits = Kernel::paged(&self.ctx, "shade_hits", &shade, "shade_hits", &[], paging)?;
            self.shade_shadow = Kernel::paged(&self.ctx, "shade_shadow", &shade, "shade_shadow", &[], paging)?;
        }
        Ok(())
    }

    /// The frame's waves, tile by tile ([`crate::render::tiles`]).
    async fn waves(
        &mut self,
        f: &FrameInput<'_>,
        s: &RenderSettings,
        b: &WaveBuffers<'_>,
    ) -> Result<FrameImage, GpuError> {
        let t0 = Instant::now();
        let q = b.q;
        let mut linear = Vec::new();
        let mut waves = Vec::new();
        let mut trace_ms = 0.0;
        let mut k = [0u64; 5];
        let tiles = s.tiles();
        for tile in &tiles {
            let n = tile.len() as u64;
            trace_ms += self.tile_waves(f, s, b, tile.clone(), &mut waves).await?;
            let image: Vec<[f32; 4]> = read_async(&self.ctx, &q.image, n * 16).await?;
            let words = 2 * skip_words(q.tile_rays);
            let counts: Vec<[u32; 8]> = read_at_async(&self.ctx, &q.image, q.tile_rays as u64 * 16, words * 16).await?;
            for c in counts {
                for (t, v) in k.iter_mut().zip(c) {
                    *t += v as u64;
                }
            }
            if tiles.len() == 1 {
                // The slots are the pixels.
                linear = image;
            } else {
                linear.resize(s.pixels(), [0.0; 4]);
                let pixels: Vec<u32> = read_async(&self.ctx, &q.pixels, n * 4).await?;
                crate::render::tiles::scatter(&mut linear, &image, &pixels);
            }
        }
        let skips = Skips {
            shadow_facing: k[0],
            shadow_no_light: k[1],
            shadow_zero_weight: k[2],
            reflection_not_reflective: k[3],
            reflection_depth: k[4],
        };
        let total = t0.elapsed().as_secs_f64() * 1e3;
        Ok(FrameImage {
            width: s.width,
            height: s.height,
            linear,
            waves: crate::render::tiles::merge_waves(waves),
            skips,
            gtu: GtuStats::default(),
            trace_ms,
            shade_ms: total - trace_ms,
            slot: None,
        })
    }

    /// One tile's waves, from its primary rays to the last bounce, into `q.image` (a slot per
    /// primary ray) and `q.pixels`; its waves added to `waves`, its skips to the image's counters. Returns
    /// its trace time.
    async fn tile_waves(
        &mut self,
        f: &FrameInput<'_>,
        s: &RenderSettings,
        b: &WaveBuffers<'_>,
        tile: std::ops::Range<u32>,
        waves: &mut Vec<WaveReport>,
    ) -> Result<f64, GpuError> {
        let WaveBuffers { q, m, tree, smooth } = *b;
        let n = tile.len() as u32;
        let cu = CameraParams::of(&f.cam, s.unit.order, tile);
        let cam_buf = buffer_init(&self.ctx, "camera", bytemuck::bytes_of(&cu), wgpu::BufferUsages::STORAGE);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.clear_buffer(&q.image, 0, None);
        self.raygen.encode(
            &self.ctx,
            &mut enc,
            &[(0, &cam_buf), (1, &q.rays[0]), (2, &q.paths[0]), (3, &q.pixels)],
            n.div_ceil(64),
        );
        self.finish(enc).await?;

        let mut trace_ms = 0.0;
        let (mut cur, mut count) = (0usize, n);
        let (light, intensity) = f.light.map_or(([0.0; 3], 0.0), |(p, i)| (p.to_array(), i));
        for bounce in 0..=s.depth {
            let last = bounce == s.depth;
            let kind = if bounce == 0 { WaveKind::Primary } else { WaveKind::Reflection };
            let w = self.trace(q, tree, &q.rays[cur], count, RayKind::Closest, s, kind, bounce).await?;
            trace_ms += w.trace_ms;
            waves.push(w);

            let sp = ShadeParams {
                light,
                intensity,
                ray_count: count,
                has_light: f.light.is_some() as u32,
                last: last as u32,
                forced: s.forced as u32,
                tile_rays: q.tile_rays,
                offset: (s.offset == crate::golden::raygen::Offset::Epsilon) as u32,
                zero: 0,
                smooth_normals: smooth as u32,
            };
            let sp_buf = buffer_init(&self.ctx, "shade params", bytemuck::bytes_of(&sp), wgpu::BufferUsages::STORAGE);
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            self.shade_hits.encode(
                &self.ctx,
                &mut enc,
                &[
                    (0, &sp_buf),
                    (1, &q.rays[cur]),
                    (2, &q.hits),
                    (3, &q.paths[cur]),
                    (4, &tree.prims),
                    (5, &tree.tris),
                    (6, &m.tri_shade),
                    (8, &q.image),
                    (9, &q.emit_shadow),
                    (10, &q.emit_reflection),
                ],
                count.div_ceil(WG),
            );
            self.finish(enc).await?;
            let shadows = self.compact(q, &q.emit_shadow, count, &q.shadow_rays, &q.shadow_paths).await?;
            let next = if last {
                0
            } else {
                self.compact(q, &q.emit_reflection, count, &q.rays[1 - cur], &q.paths[1 - cur]).await?
            };
            if shadows > 0 {
                let w =
                    self.trace(q, tree, &q.shadow_rays, shadows, RayKind::Shadow, s, WaveKind::Shadow, bounce).await?;
                trace_ms += w.trace_ms;
                waves.push(w);
                let sp = ShadeParams { ray_count: shadows, ..sp };
                let sp_buf =
                    buffer_init(&self.ctx, "shade params", bytemuck::bytes_of(&sp), wgpu::BufferUsages::STORAGE);
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                self.shade_shadow.encode(
                    &self.ctx,
                    &mut enc,
                    &[(0, &sp_buf), (2, &q.hits), (3, &q.shadow_paths), (8, &q.image)],
                    shadows.div_ceil(WG),
                );
                self.finish(enc).await?;
            }
            if next == 0 {
                break;
            }
            cur = 1 - cur;
            count = next;
        }
        Ok(trace_ms)
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Backend for GpuBackend {
    fn label(&self) -> String {
        format!("gpu ({})", self.ctx.summary)
    }

    fn device_bytes(&self) -> Option<(u64, u64)> {
        let scene = self.gtu.as_ref().map_or(0, |(_, g)| g.bytes())
            + self.tni.texture_bytes()
            + self.materials.as_ref().map_or(0, |m| m.tri_shade.size());
        let q = self.queues.as_ref().map_or(0, |q| {
            [
                &q.rays[0],
                &q.rays[1],
                &q.paths[0],
                &q.paths[1],
                &q.shadow_rays,
                &q.shadow_paths,
                &q.hits,
                &q.emit_shadow,
                &q.emit_reflection,
                &q.offsets,
                &q.block_sums,
                &q.total,
                &q.image,
                &q.partials,
            ]
            .iter()
            .map(|b| b.size())
            .sum()
        });
        Some((scene, q))
    }

    fn lose_device(&mut self) {
        self.ctx.device.destroy();
    }

    fn fail_next_allocation(&mut self) {
        self.fail_allocation = true;
    }

    fn set_pipeline(&mut self, on: bool) {
        self.set_pipeline_on(on);
    }

    fn upload(&mut self, f: &FrameInput, s: &RenderSettings) -> anyhow::Result<u64> {
        self.guarded(|b| pollster::block_on(b.stage_upload(f, s)))
    }

    fn gtu(&mut self, seq: u64, f: &FrameInput, _s: &RenderSettings) -> anyhow::Result<()> {
        self.guarded(|b| pollster::block_on(b.stage_gtu(seq, f)))
    }

    fn tni(&mut self, seq: u64, f: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
        // A frame's first wave starts with empty caches (warm ones then carry over its waves).
        self.tni.new_frame();
        self.guarded(|b| pollster::block_on(b.stage_tni(seq, f, s)))
    }

    fn drop_frame(&mut self, seq: u64) {
        // A frame of a scene whose GTU was replaced is gone with it; otherwise its slot is freed.
        if self.ring.release(seq).is_ok() {
            let slot = self.ring.slot_of(seq);
            self.slot_gtu[slot] = None;
        }
    }

    fn render(&mut self, f: &FrameInput, s: &RenderSettings) -> anyhow::Result<FrameImage> {
        let seq = self.upload(f, s)?;
        self.gtu(seq, f, s)?;
        self.tni(seq, f, s)
    }
}

impl GpuBackend {
    /// The device time of the last frame's T&I waves, from timestamp queries (`None` without
    /// them); a frame's `trace_ms` is the host's clock around the same work, waits included.
    pub fn frame_device_trace_ms(&self) -> Option<f64> {
        self.tni.frame_device_ms()
    }

    /// A whole frame, its stages one after the other in one tree slot, awaited: the web's
    /// route, where nothing may block (native code goes through [`Backend::render`]).
    pub async fn render_async(&mut self, f: &FrameInput<'_>, s: &RenderSettings) -> Result<FrameImage, GpuError> {
        self.ctx.check_lost()?;
        self.set_pipeline_on(false);
        let seq = self.stage_upload(f, s).await?;
        self.stage_gtu(seq, f).await?;
        self.tni.new_frame();
        self.stage_tni(seq, f, s).await
    }

    fn set_pipeline_on(&mut self, on: bool) {
        if on != self.pipeline {
            self.pipeline = on;
            // The next upload makes the GTU again with the slots this asks for.
            self.gtu = None;
        }
    }

    /// A lost device is an error: found before the stage, or, when it is lost during the stage
    /// and wgpu panics on it (its buffer helpers do), caught and reported as the loss.
    #[cfg(not(target_arch = "wasm32"))]
    fn guarded<T>(&mut self, stage: impl FnOnce(&mut Self) -> Result<T, GpuError>) -> anyhow::Result<T> {
        self.ctx.check_lost()?;
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| stage(self))) {
            Ok(r) => Ok(r?),
            Err(panic) => {
                self.ctx.check_lost()?;
                std::panic::resume_unwind(panic)
            }
        }
    }
}

const _: () = assert!(std::mem::size_of::<Emit>() == 48 && std::mem::size_of::<Path>() == 16);
const _: () = assert!(std::mem::size_of::<Ray>() == 32);
