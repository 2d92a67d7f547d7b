//! The host side of `shaders/plain.wgsl`, the benchmark's yardstick: a textbook traversal (one
//! ray per invocation, a full stack) on the T&I unit's records. Twin: `golden::plain`.

// The web build has no benchmark: there only the layout of the parameters is used.
#![cfg_attr(target_arch = "wasm32", allow(dead_code, unused_imports))]

#[cfg(not(target_arch = "wasm32"))]
use super::tni::read;
use super::tni::{GpuTree, HitRecord};
use super::{buffer_init, canary, compile, shaders, GpuContext, GpuError};
use crate::golden::ray::{Ray, RayKind};

crate::wgsl_struct! {
    /// `PlainParams` in plain.wgsl.
    #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct PlainParams {
        ray_count: u32,
        /// Always 0: the uniform zero that keeps Wald's products out of FMA contraction.
        zero: u32,
        pad0: u32,
        pad1: u32,
    }
}

/// Invocations per workgroup (`@workgroup_size` of `trace_plain`).
const WG: u32 = 64;
/// Workgroups per row of a dispatch (the API's limit per dimension).
const ROW: u32 = 65_535;
/// Loop iterations one ray may take: under llvmpipe's cap, and far above any ray's walk on the
/// built-in scenes; a ray that reaches it is an error, never a silently cut ray.
pub const BUDGET: u32 = 60_000;

/// The result of one wave.
pub struct PlainOutput {
    pub records: Vec<HitRecord>,
    /// The dispatch alone, in ms (without ray upload and hit readback).
    pub gpu_ms: f64,
    /// The largest loop count of any ray.
    pub max_iterations: u32,
}

/// The two pipelines: closest-hit and shadow rays.
pub struct Plain {
    closest: wgpu::ComputePipeline,
    shadow: wgpu::ComputePipeline,
}

impl Plain {
    pub fn new(ctx: &GpuContext) -> Result<Plain, GpuError> {
        let make = |shadow: bool| {
            let values = [("SHADOW", shadow.to_string()), ("BUDGET", format!("{BUDGET}u"))];
            let src = super::tni::specialise(&shaders::one_page(&shaders::plain()), &values)?;
            compile(ctx, "plain.wgsl (specialised)", &src, "trace_plain", None, &[])
        };
        Ok(Plain { closest: make(false)?, shadow: make(true)? })
    }

    /// Traces one wave of rays of one kind on `tree` (uploaded by `Tni::upload`).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn trace(
        &self,
        ctx: &GpuContext,
        tree: &GpuTree,
        rays: &[Ray],
        kind: RayKind,
    ) -> Result<PlainOutput, GpuError> {
        if tree.paging != super::pages::Paging::ONE {
            return Err(GpuError::Validation {
                what: "plain".into(),
                message: "the plain yardstick traces trees that fit one storage binding".into(),
            });
        }
        super::tni::check_wave(ctx, "plain", rays.len() as u64)?;
        let dev = &ctx.device;
        let n = rays.len() as u32;
        let params = PlainParams { ray_count: n, ..Default::default() };
        let uniform = buffer_init(ctx, "plain params", bytemuck::bytes_of(&params), wgpu::BufferUsages::UNIFORM);
        // An empty wave still binds one ray: a runtime-sized array binding holds an element.
        let ray_bytes: &[u8] = if rays.is_empty() { &[0u8; 32] } else { bytemuck::cast_slice(rays) };
        let ray_buf = buffer_init(ctx, "rays", ray_bytes, wgpu::BufferUsages::STORAGE);
        let hits = super::tni::hit_buffer(ctx, rays.len());
        let control =
            buffer_init(ctx, "plain control", &[], wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC);
        let pipeline = if kind == RayKind::Shadow { &self.shadow } else { &self.closest };
        let buffers = [&uniform, &tree.nodes, &tree.prims, &tree.tris, &ray_buf, &hits, &control];
        let group = super::tni::bind_in_order(ctx, "plain", &pipeline.get_bind_group_layout(0), &buffers);
        let groups = n.div_ceil(WG).max(1);
        let (x, y) = (groups.min(ROW), groups.div_ceil(ROW));
        let t0 = web_time::Instant::now();
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("plain") });
        {
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("plain"), timestamp_writes: None });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(x, y, 1);
        }
        ctx.queue.submit([enc.finish()]);
        let c: Vec<u32> = read(ctx, &control, 16)?;
        let gpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        if c[2] != 0 || c[1] != n {
            return Err(GpuError::Validation {
                what: "plain".into(),
                message: format!(
                    "{} of {n} rays finished, {} stopped at the budget of {BUDGET} iterations",
                    c[1], c[2]
                ),
            });
        }
        canary::check_budget("plain", c[0], BUDGET)?;
        let records: Vec<HitRecord> = read(ctx, &hits, rays.len() as u64 * std::mem::size_of::<HitRecord>() as u64)?;
        Ok(PlainOutput { records, gpu_ms, max_iterations: c[0] })
    }
}
