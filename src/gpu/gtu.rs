//! The GTU on the GPU (paper §3.3): the host side of `shaders/gtu_geometry.wgsl` and
//! `shaders/gtu_refit.wgsl`. Per frame: the two key frames each moving mesh needs are uploaded
//! (only when they change), its vertices interpolated, the records of its triangles recomputed
//! in leaf order, and the tree refitted level by level, bottom-up, only where something moved.
//! A new topology (from the builder) is uploaded once and then fully recomputed. The output is a
//! [`GpuTree`] the T&I unit reads directly; nothing comes back to the host.

use super::pages::{Paging, Role};
use super::slots::Stage;
use super::tni::GpuTree;
use super::{shaders, storage_buffer, Dispatches, GpuContext, GpuError, Kernel};
use crate::bvh::{Bvh, Node};
use crate::golden::gtu::refit_lists;
use crate::golden::unit::AddressLayout;
use crate::scene::{KeySample, Scene};
use std::sync::Arc;
use web_time::Instant;

crate::wgsl_struct! {
    /// `GtuParams` of gtu_geometry.wgsl.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct GtuParams {
        /// Interpolation: the mesh's first vertex and count; records: the first leaf slot and
        /// count.
        first: u32,
        count: u32,
        /// Interpolation weight of the second key frame.
        w: f32,
        /// Always 0; the host sets it, so `opaque` is not a no-op to the compiler.
        zero: u32,
        /// Records: 1 to write every triangle, 0 to skip the triangles of meshes marked
        /// unchanged.
        all: u32,
        /// Records: 1 to write the watertight IST's `TriVerts` too.
        verts: u32,
        pad1: u32,
        pad2: u32,
    }
}

/// What one update did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GtuReport {
    /// The whole update, and the refit part of it.
    pub ms: f64,
    pub refit_ms: f64,
    /// Bytes written to the GPU: key frames, topology, flags.
    pub upload_bytes: u64,
    /// Meshes interpolated (the others were static, or held a key frame and were copied or left).
    pub interpolated_meshes: u32,
    /// Triangles whose records were recomputed.
    pub records: u32,
    /// Nodes refitted and levels dispatched.
    pub nodes_refit: u32,
    pub levels: u32,
    /// A new topology was uploaded this frame.
    pub new_topology: bool,
    /// Bytes copied on the device from another tree slot holding the same topology.
    pub copied_bytes: u64,
}

struct SkinBuffers {
    joints: wgpu::Buffer,
    weights: wgpu::Buffer,
    matrices: wgpu::Buffer,
}

/// Per mesh: its vertex and triangle ranges, and which keys are on the GPU.
struct MeshSlot {
    first_vertex: u32,
    vertices: u32,
    first_tri: u32,
    tris: u32,
    is_static: bool,
    /// The key frames in `key0` and `key1`, and the sample the positions were made for.
    k0: Option<usize>,
    k1: Option<usize>,
    /// A skinned mesh's joints, weights and joint matrices.
    skin: Option<SkinBuffers>,
    sample: Option<KeySample>,
    /// Its interpolation's or skinning's dispatches, made at its first pass.
    passes: Option<Dispatches>,
}

/// A tree read back: nodes, primAABBs and triAccels.
pub type HostTree = (Vec<Node>, Vec<crate::records::PrimAabb>, Vec<crate::records::TriAccel>);

/// One of the device's tree slots (paper §3.2, Fig. 1): a topology (nodes and leaf order), the
/// records and bounds the GTU wrote for it, and the geometry they were written for. With
/// triple buffering three of them rotate through the roles upload → GTU → T&I (`gpu::slots`);
/// everything else of the GTU (key frames, positions, moved flags) is read only by GTU passes,
/// which run in queue order one frame at a time, and is shared.
struct TreeSlot {
    topology: Option<(u64, Arc<Bvh>)>,
    tree: Option<GpuTree>,
    perm: Option<wgpu::Buffer>,
    /// A topology was uploaded and its records not yet computed: the next GTU pass does all.
    fresh: bool,
    /// Per mesh: the key sample this slot's records were computed for (`None`: never).
    samples: Vec<Option<KeySample>>,
    /// (frame sequence number, stage) of the last stage that wrote the slot, as the device sees
    /// it (`gpu::slots`): written in queue order before the stage's own writes.
    generation: wgpu::Buffer,
    /// The records stage's dispatches on this slot's tree, and the refit's with the version of
    /// the node lists they were made for; made at the first pass on a tree.
    records: Option<Dispatches>,
    refit: Option<(u64, Dispatches)>,
}

/// The GTU's key frames and position passes, borrowed apart from its meshes.
struct KeyFrames<'a> {
    interpolate: &'a Kernel,
    skin: &'a Kernel,
    key0: &'a wgpu::Buffer,
    key1: &'a wgpu::Buffer,
    positions: &'a wgpu::Buffer,
}

impl KeyFrames<'_> {
    /// Encodes mesh `m`'s positions at sample `s` (time `t`): skinned, held at a key frame (a
    /// copy) or interpolated between two, uploading the key frames the device lacks.
    #[allow(clippy::too_many_arguments)]
    fn encode(
        &self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        m: &mut MeshSlot,
        mesh: &crate::scene::Mesh,
        s: KeySample,
        t: f32,
        rep: &mut GtuReport,
    ) {
        let vo = m.first_vertex as u64 * 12;
        let write = |buf: &wgpu::Buffer, k: usize| {
            ctx.queue.write_buffer(buf, vo, bytemuck::cast_slice(&mesh.key_frames[k]));
        };
        if let (Some(sb), Some(skin)) = (&m.skin, &mesh.skin) {
            // Skinning: the rest pose (once) and this time's joint matrices in, the
            // skinned positions out.
            if m.k0 != Some(0) {
                write(self.key0, 0);
                m.k0 = Some(0);
                rep.upload_bytes += m.vertices as u64 * 12;
            }
            let mats = skin.matrices_at(t);
            ctx.queue.write_buffer(&sb.matrices, 0, bytemuck::cast_slice(&mats));
            rep.upload_bytes += mats.len() as u64 * 64;
            let (skin, first, vertices) = (self.skin, m.first_vertex, m.vertices);
            let passes = m.passes.get_or_insert_with(|| {
                let each: Vec<_> = dispatches(vertices, 256)
                    .map(|(within, count, groups)| {
                        (SkinParams { first: first + within, count, zero: 0, within }, groups)
                    })
                    .collect();
                let buffers =
                    [(1, self.key0), (2, self.positions), (3, &sb.joints), (4, &sb.weights), (5, &sb.matrices)];
                Dispatches::new(ctx, skin, 0, &each, &buffers)
            });
            passes.encode(skin, enc);
            rep.interpolated_meshes += 1;
        } else {
            if m.k0 != Some(s.k0) {
                write(self.key0, s.k0);
                m.k0 = Some(s.k0);
                rep.upload_bytes += m.vertices as u64 * 12;
            }
            if s.k0 != s.k1 && m.k1 != Some(s.k1) {
                write(self.key1, s.k1);
                m.k1 = Some(s.k1);
                rep.upload_bytes += m.vertices as u64 * 12;
            }
            if s.k0 == s.k1 {
                // Holding a key frame: the positions are the key, copied, not interpolated.
                enc.copy_buffer_to_buffer(self.key0, vo, self.positions, vo, m.vertices as u64 * 12);
            } else {
                let (first, vertices) = (m.first_vertex, m.vertices);
                let params = |within: u32, count: u32| GtuParams {
                    first: first + within,
                    count,
                    w: s.w,
                    zero: 0,
                    all: 0,
                    verts: 0,
                    pad1: 0,
                    pad2: 0,
                };
                let interpolate = self.interpolate;
                let passes = m.passes.get_or_insert_with(|| {
                    let each: Vec<_> = dispatches(vertices, 256)
                        .map(|(within, count, groups)| (params(within, count), groups))
                        .collect();
                    let buffers = [(1, self.key0), (2, self.key1), (3, self.positions)];
                    Dispatches::new(ctx, interpolate, 0, &each, &buffers)
                });
                // The weight is the frame's.
                for (i, (within, count, _)) in dispatches(vertices, 256).enumerate() {
                    passes.write(ctx, i, &params(within, count));
                }
                passes.encode(interpolate, enc);
                rep.interpolated_meshes += 1;
            }
        }
    }
}

pub struct GpuGtu {
    interpolate: Kernel,
    skin: Kernel,
    records: Kernel,
    refit: Kernel,
    meshes: Vec<MeshSlot>,
    key0: wgpu::Buffer,
    key1: wgpu::Buffer,
    positions: wgpu::Buffer,
    indices: wgpu::Buffer,
    moved: wgpu::Buffer,
    moved_host: Vec<u32>,
    level_nodes: Option<wgpu::Buffer>,
    /// The levels' ranges in `level_nodes`, and the (topology id, all nodes) they were made for.
    level_ranges: Vec<(u32, u32)>,
    lists_for: Option<(u64, bool)>,
    /// Counts the node lists made, so a slot knows whether its refit dispatches are current.
    lists_version: u64,
    slots: Vec<TreeSlot>,
    /// The slot the last GTU pass wrote.
    last: usize,
    /// Whether the records stage also writes `TriVerts` (only the watertight IST reads them).
    want_verts: bool,
    /// Bound in place of the `TriVerts` buffer when none is written.
    no_verts: wgpu::Buffer,
    /// How the scene's arrays are split across bindings, here and in the tree it hands on.
    paging: Paging,
}

/// The most workgroups of one dispatch.
const MAX_GROUPS: u32 = 65_535;

/// `count` items in dispatches of at most [`MAX_GROUPS`] workgroups of `wg`: (first item,
/// items, workgroups) of each.
fn dispatches(count: u32, wg: u32) -> impl Iterator<Item = (u32, u32, u32)> {
    let per = MAX_GROUPS * wg;
    (0..count.div_ceil(per)).map(move |i| {
        let first = i * per;
        let n = (count - first).min(per);
        (first, n, n.div_ceil(wg))
    })
}

/// The arrays the GTU and the kernels after it keep for a scene of `vertices` and `tris`, as
/// [`Paging::for_arrays`] counts them (a tree has fewer than 2 · tris nodes).
fn scene_arrays(vertices: u64, tris: u64) -> Vec<(Role, &'static str, u64)> {
    vec![
        (Role::Vertices, "vertex positions", 12 * vertices),
        (Role::Vertices, "skin joints and weights", 16 * vertices),
        (Role::Triangles, "indices", 12 * tris),
        (Role::Records, "primAABBs and triAccels", 32 * tris),
        // tni.wgsl reads the triAccels through triVerts' binding.
        (Role::Verts, "triAccels", 32 * tris),
        (Role::Nodes, "nodes", 64 * tris),
        // The shading kernels' per-triangle records (`gpu::wavefront`).
        (Role::Shading, "shading records", 64 * tris),
    ]
}

crate::wgsl_struct! {
    /// `RefitParams` of gtu_refit.wgsl: one dispatch of a level's refit.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct RefitParams {
        /// The dispatch's entries in `level_nodes`.
        first: u32,
        count: u32,
        /// Always 0 (see `opaque` in gtu_geometry.wgsl).
        zero: u32,
        pad0: u32,
    }
}

crate::wgsl_struct! {
    /// `SkinParams` of skin.wgsl: one dispatch of a mesh's skinning.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct SkinParams {
        /// The dispatch's first vertex in `rest` and `positions`, and its vertex count.
        first: u32,
        count: u32,
        /// Always 0.
        zero: u32,
        /// The dispatch's first vertex within the mesh (in `joints` and `weights`): a large
        /// mesh takes several dispatches.
        within: u32,
    }
}

/// The records stage's parameters for triangles `first..first + count` of leaf order.
fn records_params(first: u32, count: u32, all: bool, verts: u32) -> GtuParams {
    GtuParams { first, count, w: 0.0, zero: 0, all: all as u32, verts, pad1: 0, pad2: 0 }
}

impl GpuGtu {
    /// Allocates the scene's buffers and uploads its indices (global vertex numbers); one tree
    /// slot.
    pub fn new(ctx: &GpuContext, scene: &Scene) -> Result<GpuGtu, GpuError> {
        Self::with_slots(ctx, scene, 1)
    }

    /// As [`GpuGtu::new`] with `slots` tree slots (3 for triple buffering).
    pub fn with_slots(ctx: &GpuContext, scene: &Scene, slots: usize) -> Result<GpuGtu, GpuError> {
        let geo = shaders::gtu_geometry();
        let mut meshes = Vec::new();
        let indices = crate::scene::normals::global_indices(scene);
        let (mut v0, mut t0) = (0u32, 0u32);
        for m in &scene.meshes {
            meshes.push(MeshSlot {
                first_vertex: v0,
                vertices: m.vertex_count() as u32,
                first_tri: t0,
                tris: m.triangle_count() as u32,
                is_static: m.is_static,
                k0: None,
                k1: None,
                passes: None,
                skin: m.skin.as_ref().map(|s| {
                    let joints = storage_buffer(ctx, "skin joints", s.joints.len() as u64 * 16);
                    ctx.queue.write_buffer(&joints, 0, bytemuck::cast_slice(&s.joints));
                    let weights = storage_buffer(ctx, "skin weights", s.weights.len() as u64 * 16);
                    ctx.queue.write_buffer(&weights, 0, bytemuck::cast_slice(&s.weights));
                    let matrices = storage_buffer(ctx, "joint matrices", s.joint_count() as u64 * 64);
                    SkinBuffers { joints, weights, matrices }
                }),
                sample: None,
            });
            v0 += m.vertex_count() as u32;
            t0 += m.triangle_count() as u32;
        }
        let arrays = scene_arrays(v0 as u64, t0 as u64);
        // Room for the watertight IST's triVerts too, where this adapter has it at all.
        let verts = (Role::Verts, "triVerts (watertight IST)", 48 * t0 as u64);
        let paging = Paging::for_arrays(ctx, &[arrays.as_slice(), &[verts]].concat())
            .or_else(|_| Paging::for_arrays(ctx, &arrays))?;
        let vbytes = v0 as u64 * 12;
        let ib = storage_buffer(ctx, "indices", indices.len() as u64 * 12);
        ctx.queue.write_buffer(&ib, 0, bytemuck::cast_slice(&indices));
        Ok(GpuGtu {
            interpolate: Kernel::paged(ctx, "gtu interpolate", &geo, "interpolate", &[], paging)?,
            skin: Kernel::paged(ctx, "skin", &shaders::skin(), "skin", &[], paging)?,
            records: Kernel::paged(ctx, "gtu records", &geo, "records", &[], paging)?,
            refit: Kernel::paged(ctx, "gtu refit", &shaders::gtu_refit(), "refit", &[], paging)?,
            paging,
            key0: storage_buffer(ctx, "key frame 0", vbytes),
            key1: storage_buffer(ctx, "key frame 1", vbytes),
            positions: storage_buffer(ctx, "positions", vbytes),
            indices: ib,
            moved: storage_buffer(ctx, "moved", t0 as u64 * 4),
            moved_host: vec![u32::MAX; t0 as usize],
            level_nodes: None,
            level_ranges: Vec::new(),
            lists_for: None,
            lists_version: 0,
            slots: (0..slots)
                .map(|_| TreeSlot {
                    topology: None,
                    tree: None,
                    perm: None,
                    fresh: false,
                    samples: vec![None; meshes.len()],
                    generation: storage_buffer(ctx, "tree slot generation", 16),
                    records: None,
                    refit: None,
                })
                .collect(),
            last: 0,
            meshes,
            want_verts: false,
            no_verts: storage_buffer(ctx, "no triVerts", 48),
        })
    }

    /// Asks for the watertight IST's vertex records from the next update on (a change forces a
    /// full recompute, as a new topology does).
    pub fn set_watertight(&mut self, on: bool) {
        if on != self.want_verts {
            self.want_verts = on;
            for slot in &mut self.slots {
                slot.topology = None;
            }
        }
    }

    /// The bytes of its buffers and of the tree it holds.
    pub fn bytes(&self) -> u64 {
        let own = [&self.key0, &self.key1, &self.positions, &self.indices, &self.moved];
        let opt = self.slots.iter().map(|s| s.perm.as_ref()).chain([self.level_nodes.as_ref()]);
        let skins: u64 = self
            .meshes
            .iter()
            .filter_map(|m| m.skin.as_ref())
            .map(|s| s.joints.size() + s.weights.size() + s.matrices.size())
            .sum();
        own.iter().map(|b| b.size()).sum::<u64>()
            + opt.flatten().map(|b| b.size()).sum::<u64>()
            + skins
            + self.slots.iter().filter_map(|s| s.tree.as_ref()).map(|t| t.bytes + 16).sum::<u64>()
    }

    /// The tree of the last GTU pass.
    pub fn tree(&self) -> Option<&GpuTree> {
        self.slot_tree(self.last)
    }

    /// The tree in slot `slot`, once a topology was uploaded there.
    pub fn slot_tree(&self, slot: usize) -> Option<&GpuTree> {
        self.slots.get(slot).and_then(|s| s.tree.as_ref())
    }

    /// The tree slots.
    pub fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// Brings the tree to time `t` with topology `bvh` (identified by `id`; a new id is
    /// uploaded and everything recomputed), in slot 0, and waits for it.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        scene: &Scene,
        t: f32,
        id: u64,
        bvh: &Arc<Bvh>,
    ) -> Result<GtuReport, GpuError> {
        let t0 = Instant::now();
        let up = self.upload(ctx, 0, id, bvh, 0)?;
        let mut rep = pollster::block_on(self.gtu(ctx, scene, t, 0, 0, true))?;
        rep.upload_bytes += up.upload_bytes;
        rep.new_topology = up.new_topology;
        rep.ms = t0.elapsed().as_secs_f64() * 1e3;
        Ok(rep)
    }

    /// The upload stage (Fig. 1's "data transferred from CPUs"): topology `bvh` (identified by
    /// `id`) into `slot`, unless the slot holds it already; its records are then all
    /// recomputed by the slot's next GTU pass. `generation` is the frame's sequence number.
    pub fn upload(
        &mut self,
        ctx: &GpuContext,
        slot: usize,
        id: u64,
        bvh: &Arc<Bvh>,
        generation: u64,
    ) -> Result<GtuReport, GpuError> {
        let mut rep = GtuReport::default();
        let tri_count = self.moved_host.len();
        let want_verts = self.want_verts;
        let paging = self.paging;
        ctx.queue.write_buffer(
            &self.slots[slot].generation,
            0,
            bytemuck::cast_slice(&super::slots::stamp(generation, Stage::Upload)),
        );
        if self.slots[slot].topology.as_ref().is_some_and(|(i, _)| *i == id) {
            return Ok(rep);
        }
        // The slot of the last GTU pass holds this topology: its tree is copied on the device (in
        // queue order after that pass), so this slot's GTU then recomputes only what moved since
        // that frame, as one slot would, instead of every record.
        let last = self.last;
        if last != slot && self.slots[last].topology.as_ref().is_some_and(|(i, _)| *i == id) {
            rep.copied_bytes = self.copy_slot(ctx, last, slot);
            return Ok(rep);
        }
        let s = &mut self.slots[slot];
        if bvh.perm.len() != tri_count {
            return Err(GpuError::Validation {
                what: "gtu".into(),
                message: format!("topology has {} triangles, the scene {tri_count}", bvh.perm.len()),
            });
        }
        let vbytes = if want_verts { tri_count as u64 * 48 } else { 0 };
        if want_verts {
            let need = Paging::for_arrays(ctx, &[(Role::Verts, "triVerts (watertight IST)", 48 * tri_count as u64)])?;
            if need.of(Role::Verts) > paging.of(Role::Verts) {
                return Err(GpuError::Validation {
                    what: "gtu".into(),
                    message: format!(
                        "the watertight IST's triVerts of {tri_count} triangles need {} bindings, more than the \
                         scene's other arrays allow for ({}): use --ist wald",
                        need.of(Role::Verts),
                        paging.of(Role::Verts)
                    ),
                });
            }
        }
        let nodes = storage_buffer(ctx, "nodes", bvh.nodes.len() as u64 * 32);
        ctx.queue.write_buffer(&nodes, 0, bytemuck::cast_slice::<Node, u8>(&bvh.nodes));
        let perm = storage_buffer(ctx, "leaf order", tri_count as u64 * 4);
        ctx.queue.write_buffer(&perm, 0, bytemuck::cast_slice(&bvh.perm));
        rep.upload_bytes += bvh.nodes.len() as u64 * 32 + tri_count as u64 * 4;
        let prims = storage_buffer(ctx, "primAABBs", tri_count as u64 * 32);
        let tris = storage_buffer(ctx, "triAccels", tri_count as u64 * 32);
        let verts = want_verts.then(|| storage_buffer(ctx, "triVerts", vbytes));
        let bytes = (bvh.nodes.len() as u64 + 2 * tri_count as u64) * 32 + vbytes;
        s.tree = Some(GpuTree {
            nodes,
            prims,
            tris,
            verts,
            layout: AddressLayout::new(bvh.nodes.len(), tri_count),
            bytes,
            paging,
            generation: Some(s.generation.clone()),
            records: Default::default(),
        });
        s.perm = Some(perm);
        (s.records, s.refit) = (None, None);
        s.topology = Some((id, bvh.clone()));
        s.fresh = true;
        rep.new_topology = true;
        Ok(rep)
    }

    /// Makes slot `to` a copy of slot `from` (buffers of the same sizes, written on the device);
    /// returns the bytes copied.
    fn copy_slot(&mut self, ctx: &GpuContext, from: usize, to: usize) -> u64 {
        let src = &self.slots[from];
        let t = src.tree.as_ref().expect("a slot with a topology has a tree");
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let mut bytes = 0;
        let mut copy = |b: &wgpu::Buffer, label: &str| {
            let d = storage_buffer(ctx, label, b.size());
            enc.copy_buffer_to_buffer(b, 0, &d, 0, b.size());
            bytes += b.size();
            d
        };
        let tree = GpuTree {
            nodes: copy(&t.nodes, "nodes"),
            prims: copy(&t.prims, "primAABBs"),
            tris: copy(&t.tris, "triAccels"),
            verts: t.verts.as_ref().map(|v| copy(v, "triVerts")),
            layout: t.layout,
            bytes: t.bytes,
            paging: t.paging,
            generation: Some(self.slots[to].generation.clone()),
            records: Default::default(),
        };
        let perm = src.perm.as_ref().map(|p| copy(p, "leaf order"));
        let (topology, samples) = (src.topology.clone(), src.samples.clone());
        ctx.queue.submit([enc.finish()]);
        let d = &mut self.slots[to];
        d.tree = Some(tree);
        d.perm = perm;
        (d.records, d.refit) = (None, None);
        d.topology = topology;
        d.samples = samples;
        d.fresh = false;
        bytes
    }

    /// The GTU stage: brings `slot`'s tree to time `t` — key frames, interpolation or
    /// skinning, the records of every triangle whose mesh moved since the slot's last pass (all
    /// after an upload), the refit of their nodes — and submits it. With `wait` it waits for
    /// the device and times the refit on its own; without, `ms` is the time to encode and
    /// submit (the pipelined loop overlaps the device's work with the host's).
    pub async fn gtu(
        &mut self,
        ctx: &GpuContext,
        scene: &Scene,
        t: f32,
        slot: usize,
        generation: u64,
        wait: bool,
    ) -> Result<GtuReport, GpuError> {
        let t0 = Instant::now();
        let mut rep = GtuReport::default();
        let dev = &ctx.device;
        let tri_count = self.moved_host.len();
        let Some((id, bvh)) = self.slots[slot].topology.clone() else {
            return Err(GpuError::Validation {
                what: "gtu".into(),
                message: format!("tree slot {slot} holds no topology"),
            });
        };
        let fresh = self.slots[slot].fresh;
        ctx.queue.write_buffer(
            &self.slots[slot].generation,
            0,
            bytemuck::cast_slice(&super::slots::stamp(generation, Stage::Gtu)),
        );

        // Key frames and interpolation, mesh by mesh.
        let mut enc = dev.create_command_encoder(&Default::default());
        let mut moved_changed = false;
        let kf = KeyFrames {
            interpolate: &self.interpolate,
            skin: &self.skin,
            key0: &self.key0,
            key1: &self.key1,
            positions: &self.positions,
        };
        for (mi, m) in self.meshes.iter_mut().enumerate() {
            let mesh = &scene.meshes[mi];
            let s = mesh.sample(t);
            // The positions (shared) follow the frame; the slot's records follow the slot.
            let interpolate = m.sample.is_none() || (!m.is_static && m.sample != Some(s));
            let had = self.slots[slot].samples[mi];
            let moved = had.is_none() || (!m.is_static && had != Some(s));
            self.slots[slot].samples[mi] = Some(s);
            if interpolate {
                kf.encode(ctx, &mut enc, m, mesh, s, t, &mut rep);
                m.sample = Some(s);
            }
            let flag = moved as u32;
            let range = m.first_tri as usize..(m.first_tri + m.tris) as usize;
            if self.moved_host[range.clone()].iter().any(|&x| x != flag) {
                self.moved_host[range.clone()].fill(flag);
                ctx.queue.write_buffer(
                    &self.moved,
                    m.first_tri as u64 * 4,
                    bytemuck::cast_slice(&self.moved_host[range]),
                );
                rep.upload_bytes += m.tris as u64 * 4;
                moved_changed = true;
            }
        }
        if moved_changed || self.lists_for != Some((id, fresh)) {
            rep.upload_bytes += self.update_refit_lists(ctx, &bvh, id, fresh);
        }
        let mut refit_start = None;
        let moved_tris = self.moved_host.iter().filter(|&&m| m != 0).count() as u32;
        if fresh || moved_tris > 0 {
            self.make_slot_passes(ctx, slot);
            let ts = &self.slots[slot];
            let tree = ts.tree.as_ref().expect("uploaded with the topology");
            tree.records.touch();
            self.encode_records(ctx, &mut enc, ts, fresh);
            rep.records = if fresh { tri_count as u32 } else { moved_tris };
            if wait {
                // The geometry stages end here, so the refit can be timed on its own.
                let enc_done = std::mem::replace(&mut enc, dev.create_command_encoder(&Default::default()));
                ctx.queue.submit([enc_done.finish()]);
                ctx.idle("gtu").await?;
                refit_start = Some(Instant::now());
            }
            self.encode_refit(&mut enc, ts, &mut rep);
        }
        ctx.queue.submit([enc.finish()]);
        if wait {
            ctx.idle("gtu").await?;
        }
        self.slots[slot].fresh = false;
        self.last = slot;
        rep.ms = t0.elapsed().as_secs_f64() * 1e3;
        rep.refit_ms = refit_start.map_or(0.0, |s| s.elapsed().as_secs_f64() * 1e3);
        Ok(rep)
    }

    /// The refit's node lists, level by level, for topology `id` (all its nodes when `fresh`,
    /// else those above moved triangles), in a new buffer; returns the bytes uploaded.
    fn update_refit_lists(&mut self, ctx: &GpuContext, bvh: &Bvh, id: u64, fresh: bool) -> u64 {
        let tri_count = self.moved_host.len();
        let all: Vec<bool> =
            if fresh { vec![true; tri_count] } else { self.moved_host.iter().map(|&m| m != 0).collect() };
        let lists = refit_lists(bvh, &all);
        let flat: Vec<u32> = lists.iter().flatten().copied().collect();
        // A new buffer, not a write into the old one: a GTU pass still in flight reads it.
        let buf = storage_buffer(ctx, "refit lists", flat.len() as u64 * 4);
        ctx.queue.write_buffer(&buf, 0, bytemuck::cast_slice(&flat));
        let mut at = 0u32;
        self.level_ranges = lists
            .iter()
            .map(|l| {
                let r = (at, l.len() as u32);
                at += l.len() as u32;
                r
            })
            .collect();
        self.level_nodes = Some(buf);
        self.lists_for = Some((id, fresh));
        self.lists_version += 1;
        flat.len() as u64 * 4
    }

    /// Makes the records stage's and the refit's dispatches on `slot`'s tree where the slot
    /// has none, or none for the current node lists.
    fn make_slot_passes(&mut self, ctx: &GpuContext, slot: usize) {
        let ts = &self.slots[slot];
        let tree = ts.tree.as_ref().expect("uploaded with the topology");
        let records = ts.records.is_none().then(|| {
            let verts = tree.verts.is_some() as u32;
            let each: Vec<_> = dispatches(self.moved_host.len() as u32, 256)
                .map(|(first, count, groups)| (records_params(first, count, true, verts), groups))
                .collect();
            let buffers = [
                (3, &self.positions),
                (4, &self.indices),
                (5, ts.perm.as_ref().expect("uploaded")),
                (6, &self.moved),
                (7, &tree.prims),
                (8, &tree.tris),
                (9, tree.verts.as_ref().unwrap_or(&self.no_verts)),
            ];
            Dispatches::new(ctx, &self.records, 0, &each, &buffers)
        });
        let current = ts.refit.as_ref().is_some_and(|(v, _)| *v == self.lists_version);
        let refit = (!current).then(|| {
            // Bottom-up: the deepest level first.
            let each: Vec<_> = self
                .level_ranges
                .iter()
                .rev()
                .flat_map(|&(first, count)| {
                    dispatches(count, 64).map(move |(within, n, groups)| {
                        (RefitParams { first: first + within, count: n, zero: 0, pad0: 0 }, groups)
                    })
                })
                .collect();
            let ln = self.level_nodes.as_ref().expect("made by update_refit_lists");
            Dispatches::new(ctx, &self.refit, 0, &each, &[(1, &tree.nodes), (2, &tree.prims), (3, ln)])
        });
        let ts = &mut self.slots[slot];
        if let Some(r) = records {
            ts.records = Some(r);
        }
        if let Some(r) = refit {
            ts.refit = Some((self.lists_version, r));
        }
    }

    /// The records stage over every triangle (all of them when `fresh`, else the moved ones):
    /// primAABBs and triAccels (and TriVerts when the slot's tree has them) in leaf order.
    fn encode_records(&self, ctx: &GpuContext, enc: &mut wgpu::CommandEncoder, ts: &TreeSlot, fresh: bool) {
        let passes = ts.records.as_ref().expect("made by make_slot_passes");
        let verts = ts.tree.as_ref().is_some_and(|t| t.verts.is_some()) as u32;
        for (i, (first, count, _)) in dispatches(self.moved_host.len() as u32, 256).enumerate() {
            passes.write(ctx, i, &records_params(first, count, fresh, verts));
        }
        passes.encode(&self.records, enc);
    }

    /// The refit's passes, bottom-up from the deepest level, over `ts`'s tree.
    fn encode_refit(&self, enc: &mut wgpu::CommandEncoder, ts: &TreeSlot, rep: &mut GtuReport) {
        let (_, passes) = ts.refit.as_ref().expect("made by make_slot_passes");
        passes.encode(&self.refit, enc);
        for &(_, count) in &self.level_ranges {
            if count > 0 {
                rep.nodes_refit += count;
                rep.levels += 1;
            }
        }
    }

    /// Every triangle's three global vertex numbers, scene order (smooth shading reads them).
    pub fn indices(&self) -> &wgpu::Buffer {
        &self.indices
    }

    #[cfg(not(target_arch = "wasm32"))]
    /// Reads the vertex positions back (for tests): x, y, z per vertex, meshes in scene order.
    pub fn read_positions(&self, ctx: &GpuContext) -> Result<Vec<[f32; 3]>, GpuError> {
        let n: u64 = self.meshes.iter().map(|m| m.vertices as u64).sum();
        super::tni::read(ctx, &self.positions, n * 12)
    }

    #[cfg(not(target_arch = "wasm32"))]
    /// Reads the tree back (for tests): nodes, primAABBs and triAccels.
    pub fn read_tree(&self, ctx: &GpuContext) -> Result<HostTree, GpuError> {
        use super::tni::read;
        let t =
            self.tree().ok_or_else(|| GpuError::Validation { what: "gtu".into(), message: "no update yet".into() })?;
        let n = self.slots[self.last].topology.as_ref().map_or(0, |(_, b)| b.nodes.len()) as u64;
        let m = self.moved_host.len() as u64;
        Ok((read(ctx, &t.nodes, n * 32)?, read(ctx, &t.prims, m * 32)?, read(ctx, &t.tris, m * 32)?))
    }

    #[cfg(not(target_arch = "wasm32"))]
    /// Reads the `TriVerts` back (for tests); empty when the watertight IST was not asked for.
    pub fn read_verts(&self, ctx: &GpuContext) -> Result<Vec<crate::records::TriVerts>, GpuError> {
        match self.tree().and_then(|t| t.verts.as_ref()) {
            Some(v) => super::tni::read(ctx, v, self.moved_host.len() as u64 * 48),
            None => Ok(Vec::new()),
        }
    }
}
