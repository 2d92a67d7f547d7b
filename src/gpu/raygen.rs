//! Ray generation on the GPU (`shaders/raygen.wgsl`), twin of [`Pinhole::ray`].

use super::{shaders, Binding, GpuContext, GpuError, Kernel};
use crate::golden::raygen::{Pinhole, RayOrder};
use crate::golden::Ray;

crate::wgsl_struct! {
    @wgsl Camera;
    /// `Camera` in raygen.wgsl.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct CameraUniform {
        eye: [f32; 3],
        width: u32,
        fwd: [f32; 3],
        height: u32,
        right: [f32; 3],
        /// Always 0: the uniform zero that keeps the products out of FMA contraction.
        zero: u32,
        up: [f32; 3],
        /// `RayOrder::word`.
        order: u32,
    }
}

impl CameraUniform {
    pub(crate) fn of(cam: &Pinhole, order: RayOrder) -> Self {
        CameraUniform {
            eye: cam.eye.to_array(),
            width: cam.width,
            fwd: cam.fwd.to_array(),
            height: cam.height,
            right: cam.right.to_array(),
            zero: 0,
            up: cam.up.to_array(),
            order: order.word(),
        }
    }
}

/// The primary rays of `cam` in `order`, generated on the GPU and read back, with each one's
/// pixel index.
pub fn primary_rays(ctx: &GpuContext, cam: &Pinhole, order: RayOrder) -> Result<(Vec<Ray>, Vec<u32>), GpuError> {
    let n = cam.width as usize * cam.height as usize;
    let u = CameraUniform::of(cam, order);
    let k = Kernel::new(ctx, "raygen", &shaders::raygen(), "raygen", &[])?;
    let (rays, paths) = (vec![0u8; n * 32], vec![0u8; n * 16]);
    let res = k.run(
        ctx,
        &[Binding::Uniform(bytemuck::bytes_of(&u)), Binding::ReadWrite(&rays), Binding::ReadWrite(&paths)],
        [(n as u32).div_ceil(64), 1, 1],
    )?;
    let paths: &[crate::golden::shade::Path] = bytemuck::cast_slice(&res[1]);
    Ok((bytemuck::cast_slice(&res[0]).to_vec(), paths.iter().map(|p| p.pixel).collect()))
}
