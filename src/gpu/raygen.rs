//! Ray generation on the GPU (`shaders/raygen.wgsl`), twin of [`Pinhole::ray`].

// The web build uses only the camera's parameters; the test route reads rays back, native only.
#![cfg_attr(target_arch = "wasm32", allow(unused_imports))]

use super::{shaders, Binding, GpuContext, GpuError, Kernel};
use crate::golden::raygen::{Pinhole, RayOrder};
use crate::golden::shade::Path;
use crate::golden::Ray;
use std::ops::Range;

crate::wgsl_struct! {
    @wgsl Camera;
    /// `Camera` in raygen.wgsl (a read-only storage buffer: see the comment there).
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct CameraParams {
        eye: [f32; 3],
        width: u32,
        fwd: [f32; 3],
        height: u32,
        /// Right and up, scaled by the half extents of the image plane at distance 1.
        right: [f32; 3],
        /// Always 0: the zero, unknown to the compiler, that keeps the products out of FMA contraction.
        zero: u32,
        up: [f32; 3],
        /// `RayOrder::word`: 0 scanline, 1 tiles, 2 morton; the tile side above bit 8.
        order: u32,
        /// The frame's tile (`render::tiles`): rays `first..first + count` of the order.
        first: u32,
        count: u32,
        pad0: u32,
        pad1: u32,
    }
}

impl CameraParams {
    pub(crate) fn of(cam: &Pinhole, order: RayOrder, tile: Range<u32>) -> Self {
        CameraParams {
            eye: cam.eye.to_array(),
            width: cam.width,
            fwd: cam.fwd.to_array(),
            height: cam.height,
            right: cam.right.to_array(),
            zero: 0,
            up: cam.up.to_array(),
            order: order.word(),
            first: tile.start,
            count: tile.len() as u32,
            pad0: 0,
            pad1: 0,
        }
    }
}

/// What the ray generation writes for a tile, read back.
pub struct PrimaryRays {
    pub rays: Vec<Ray>,
    /// Each ray's pixel index (y · width + x).
    pub pixels: Vec<u32>,
    pub paths: Vec<Path>,
}

/// The primary rays `tile` of `cam` in `order`, generated on the GPU and read back, with each
/// one's pixel index and path.
#[cfg(not(target_arch = "wasm32"))]
pub fn primary_rays(
    ctx: &GpuContext,
    cam: &Pinhole,
    order: RayOrder,
    tile: Range<u32>,
) -> Result<PrimaryRays, GpuError> {
    let n = tile.len();
    let u = CameraParams::of(cam, order, tile);
    let k = Kernel::new(ctx, "raygen", &shaders::raygen(), "raygen", &[])?;
    let (rays, paths, pixels) = (vec![0u8; n * 32], vec![0u8; n * 16], vec![0u8; n * 4]);
    let res = k.run(
        ctx,
        &[
            Binding::Read(bytemuck::bytes_of(&u)),
            Binding::ReadWrite(&rays),
            Binding::ReadWrite(&paths),
            Binding::ReadWrite(&pixels),
        ],
        [(n as u32).div_ceil(64), 1, 1],
    )?;
    Ok(PrimaryRays {
        rays: bytemuck::cast_slice(&res[0]).to_vec(),
        pixels: bytemuck::cast_slice(&res[2]).to_vec(),
        paths: bytemuck::cast_slice(&res[1]).to_vec(),
    })
}
