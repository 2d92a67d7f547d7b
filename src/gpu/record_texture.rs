//! The tree's records (nodes, primAABBs, triAccels or triVerts) as `rgba32uint` textures for
//! the T&I kernels, copied from the storage buffers that hold them (the GTU writes buffers).
//!
//! Why textures: Mesa 22.3's llvmpipe loads from a storage buffer lane by lane, in a loop over
//! the SIMD batch that puts each word into the result through memory, while a texel load runs
//! as one 16-byte load per lane: about 5× the loads per second on the development machine (a
//! scratch kernel of dependent 16-byte loads, 2026-12-18), and loads are most of a traversal's
//! time (docs/performance.md). They are bound as read-only storage textures: llvmpipe inlines
//! an image load, where a `textureLoad` of a sampled texture calls a fetch routine that also
//! looks up the mip level's offset and stride lane by lane (measured in docs/performance.md).
//! Aila and Laine's GPU traversals read their nodes through the texture path for the same
//! reason on the hardware of their day. The texel is the 16 bytes of one
//! `vec4` of `common_records.wgsl`: element `e` is texel `(e & (W - 1), e >> shift)` of rows of
//! `W = 1 << shift` texels. An integer format keeps every bit (a link or a count read as a
//! float would be a denormal, which a float path may flush).

use super::{GpuContext, GpuError};
use std::sync::atomic::{AtomicU64, Ordering};

/// Rows of at most 8192 texels (128 KiB, a multiple of the 256-byte copy pitch).
const MAX_ROW_SHIFT: u32 = 13;
const TEXEL_BYTES: u64 = 16;

/// `log2` of the row width on this adapter: 8192 texels, or its largest texture side if less.
pub fn row_shift(ctx: &GpuContext) -> u32 {
    let side = ctx.device.limits().max_texture_dimension_2d.max(1);
    MAX_ROW_SHIFT.min(31 - side.leading_zeros())
}

/// One record array as a texture (kept alive with its view).
#[derive(Clone)]
pub struct RecordTexture {
    _texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    bytes: u64,
}

/// Which contents a tree's record buffers hold: the tree (an id unique to each `GpuTree`) and
/// how many times they were written since.
#[derive(Debug)]
pub struct RecordVersion {
    id: u64,
    writes: AtomicU64,
}

impl Default for RecordVersion {
    fn default() -> Self {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        RecordVersion { id: NEXT.fetch_add(1, Ordering::Relaxed), writes: AtomicU64::new(0) }
    }
}

impl RecordVersion {
    /// The buffers are being written (a GTU pass): a copy made before is out of date.
    pub fn touch(&self) {
        self.writes.fetch_add(1, Ordering::Relaxed);
    }

    fn now(&self) -> (u64, u64) {
        (self.id, self.writes.load(Ordering::Relaxed))
    }
}

/// The record textures of the tree traced last: one set for every tree, since a frame's waves
/// trace one tree and the next frame's tree, written by its GTU pass, needs a new copy anyway.
#[derive(Default)]
pub struct RecordCache {
    /// The version copied, whether the third texture holds triVerts, and the textures.
    made: Option<((u64, u64), bool, [RecordTexture; 3])>,
}

impl RecordCache {
    /// The nodes, primAABBs and triangle records (`buffers`, of the tree whose version is
    /// `version`; the third are triVerts when `watertight`) as textures, copied now unless the
    /// last copy is of the same contents.
    pub fn get(
        &mut self,
        ctx: &GpuContext,
        version: &RecordVersion,
        buffers: [(&str, &wgpu::Buffer); 3],
        watertight: bool,
    ) -> Result<[RecordTexture; 3], GpuError> {
        let now = version.now();
        if let Some((v, w, t)) = &self.made {
            if *v == now && *w == watertight {
                return Ok(t.clone());
            }
        }
        // The old set goes first: two trees' textures need not be alive at once.
        self.made = None;
        let shift = row_shift(ctx);
        let mut enc =
            ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("record textures") });
        let [a, b, c] = buffers.map(|(what, buf)| copy_of(ctx, &mut enc, what, buf, shift));
        let t = [a?, b?, c?];
        ctx.queue.submit([enc.finish()]);
        self.made = Some((now, watertight, t.clone()));
        Ok(t)
    }

    /// The bytes of the textures held.
    pub fn bytes(&self) -> u64 {
        self.made.as_ref().map_or(0, |(_, _, t)| t.iter().map(|r| r.bytes).sum())
    }
}

/// A texture holding `buffer`'s 16-byte texels, and the copies that fill it, encoded into `enc`
/// (so they run after whatever wrote the buffer before, in queue order). An error names the
/// array when the adapter's textures cannot hold it.
fn copy_of(
    ctx: &GpuContext,
    enc: &mut wgpu::CommandEncoder,
    what: &str,
    buffer: &wgpu::Buffer,
    shift: u32,
) -> Result<RecordTexture, GpuError> {
    let texels = buffer.size() / TEXEL_BYTES;
    let width = 1u64 << shift;
    let rows = texels.div_ceil(width).max(1);
    let side = ctx.device.limits().max_texture_dimension_2d as u64;
    if rows > side {
        return Err(GpuError::Validation {
            what: "tni".into(),
            message: format!(
                "the {what} take {texels} texels of 16 bytes, {rows} rows of {width}: more than this adapter's \
                 largest texture ({side} rows)"
            ),
        });
    }
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(what),
        size: wgpu::Extent3d { width: width as u32, height: rows as u32, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Uint,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    // Whole rows in one copy, the last, partial row in another.
    let (full, rest) = (texels / width, texels % width);
    let bytes_per_row = (width * TEXEL_BYTES) as u32;
    let mut copy = |row: u64, rows: u64, texels: u64| {
        enc.copy_buffer_to_texture(
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: row * width * TEXEL_BYTES,
                    bytes_per_row: Some(bytes_per_row),
                    rows_per_image: Some(rows as u32),
                },
            },
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: row as u32, z: 0 },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d { width: texels as u32, height: rows as u32, depth_or_array_layers: 1 },
        );
    };
    if full > 0 {
        copy(0, full, width);
    }
    if rest > 0 {
        copy(full, 1, rest);
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    Ok(RecordTexture { _texture: texture, view, bytes: rows * width * TEXEL_BYTES })
}
