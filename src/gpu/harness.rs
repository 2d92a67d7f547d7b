//! The kernel harness: compile a WGSL entry point (with override constants), bind storage
//! buffers in order, dispatch, and read the writable ones back. Shader unit tests and the
//! emulator's own passes use it, so a test exercises the same host code as a run.

use super::pages::{PagedBinding, Paging};
use super::{GpuContext, GpuError};
use wgpu::util::DeviceExt;

/// One buffer of a dispatch, bound at `@group(0) @binding(i)` for the i-th element.
pub enum Binding<'a> {
    /// `var<storage, read>`.
    Read(&'a [u8]),
    /// `var<storage, read_write>`, read back after the dispatch.
    ReadWrite(&'a [u8]),
    /// `var<uniform>`.
    Uniform(&'a [u8]),
    /// A binding number this entry point does not use (auto layouts leave it out).
    Unused,
}

/// A zeroed storage buffer that passes read and write, copy into and read back (16 bytes at
/// least: a binding may not be empty; a whole number of words, for copies).
pub fn storage_buffer(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16).next_multiple_of(4),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Checks that `count` items of `item_bytes` each, the buffer `buffer` of the unit `unit`, fit
/// one storage binding of this adapter; the error says how much they need and how many fit.
pub fn check_binding(
    ctx: &GpuContext,
    unit: &str,
    buffer: &str,
    count: u64,
    item_bytes: u64,
    items: &str,
) -> Result<(), GpuError> {
    let limit = ctx.summary.max_storage_buffer_binding_size;
    let bytes = count * item_bytes;
    if bytes <= limit {
        return Ok(());
    }
    Err(GpuError::Validation {
        what: unit.into(),
        message: format!(
            "{count} {items} need {:.1} MiB of {buffer}, more than the adapter's storage binding limit of {} MiB \
             (at most {} {items})",
            bytes as f64 / (1u64 << 20) as f64,
            limit >> 20,
            limit / item_bytes
        ),
    })
}

/// A buffer holding `data`, padded to 16 bytes.
pub fn buffer_init(ctx: &GpuContext, label: &str, data: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    let padded;
    let contents = if data.len() < 16 {
        padded = [data, &[0u8; 16][..16 - data.len()]].concat();
        &padded[..]
    } else {
        data
    };
    ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
}

/// naga's own validation: its message names the line, wgpu's error scope less so.
pub fn validate_wgsl(what: &str, src: &str) -> Result<(), GpuError> {
    let module = naga::front::wgsl::parse_str(src)
        .map_err(|e| GpuError::Validation { what: what.into(), message: e.emit_to_string(src) })?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .map_err(|e| GpuError::Validation { what: what.into(), message: e.emit_to_string(src) })?;
    Ok(())
}

/// Compiles `entry` of `source` into a pipeline, with `layout` or the one wgpu derives.
/// Validation errors come back as [`GpuError::Validation`] with naga's message, not as a panic.
pub fn compile(
    ctx: &GpuContext,
    label: &str,
    source: &str,
    entry: &str,
    layout: Option<&wgpu::PipelineLayout>,
    constants: &[(&str, f64)],
) -> Result<wgpu::ComputePipeline, GpuError> {
    validate_wgsl(label, source)?;
    // Natively the pipeline's errors are caught here. On the web a scope's result is a promise
    // that cannot be waited for in this call: there they reach the device's uncaptured-error
    // handler, which the page reports after the frame (`GpuContext::uncaptured`).
    #[cfg(not(target_arch = "wasm32"))]
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let shader = ctx.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = ctx.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout,
        module: &shader,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
        cache: None,
    });
    #[cfg(not(target_arch = "wasm32"))]
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Validation { what: label.into(), message: e.to_string() });
    }
    Ok(pipeline)
}

/// A compiled compute pipeline.
pub struct Kernel {
    pipeline: wgpu::ComputePipeline,
    label: String,
    /// The bindings its source marks `// paged`, and how they are split.
    paged: Vec<PagedBinding>,
    paging: Paging,
}

impl Kernel {
    /// Compiles `entry` of `source`. Validation errors come back as [`GpuError::Validation`]
    /// with naga's message, not as a panic.
    pub fn new(
        ctx: &GpuContext,
        label: &str,
        source: &str,
        entry: &str,
        constants: &[(&str, f64)],
    ) -> Result<Kernel, GpuError> {
        Kernel::paged(ctx, label, source, entry, constants, Paging::ONE)
    }

    /// As [`Kernel::new`], with the source's paged arrays split as `paging` says.
    pub fn paged(
        ctx: &GpuContext,
        label: &str,
        source: &str,
        entry: &str,
        constants: &[(&str, f64)],
        paging: Paging,
    ) -> Result<Kernel, GpuError> {
        let (source, paged) = super::pages::expand(source, &paging);
        let pipeline = compile(ctx, label, &source, entry, None, constants)?;
        Ok(Kernel { pipeline, label: label.into(), paged, paging })
    }

    /// How this kernel's paged arrays are split.
    pub fn paging(&self) -> Paging {
        self.paging
    }

    /// Records one dispatch of this kernel on buffers the caller keeps (`(binding, buffer)`
    /// pairs, every binding the entry point uses): for passes whose data stays on the GPU.
    pub fn encode(
        &self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        buffers: &[(u32, &wgpu::Buffer)],
        groups: u32,
    ) {
        let group = self.group(ctx, &bind_entries(buffers, &self.paged, &self.paging));
        let mut pass =
            enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(&self.label), timestamp_writes: None });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.dispatch_workgroups(groups, 1, 1);
    }

    /// A bind group of this kernel: `params`' range `(binding, buffer, offset, size)` and whole
    /// buffers (paged ones split as the kernel's paging says), for dispatches recorded again and
    /// again ([`Dispatches`]).
    pub fn bind_group(
        &self,
        ctx: &GpuContext,
        params: (u32, &wgpu::Buffer, u64, u64),
        buffers: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let (binding, buffer, offset, size) = params;
        let mut entries = bind_entries(buffers, &self.paged, &self.paging);
        entries.push(wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer,
                offset,
                size: std::num::NonZeroU64::new(size),
            }),
        });
        self.group(ctx, &entries)
    }

    fn group(&self, ctx: &GpuContext, entries: &[wgpu::BindGroupEntry]) -> wgpu::BindGroup {
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&self.label),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries,
        })
    }

    /// Dispatches `workgroups` and returns the contents of every `ReadWrite` binding, in order
    /// (the shader tests' route; it waits for the device).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn run(&self, ctx: &GpuContext, bindings: &[Binding], workgroups: [u32; 3]) -> Result<Vec<Vec<u8>>, GpuError> {
        let dev = &ctx.device;
        let buffers: Vec<(u32, wgpu::Buffer, bool)> = bindings
            .iter()
            .enumerate()
            .filter(|(_, b)| !matches!(b, Binding::Unused))
            .map(|(i, b)| {
                let (data, usage, rw) = match b {
                    Binding::Read(d) => (*d, wgpu::BufferUsages::STORAGE, false),
                    Binding::ReadWrite(d) => (*d, wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC, true),
                    Binding::Uniform(d) => (*d, wgpu::BufferUsages::UNIFORM, false),
                    Binding::Unused => unreachable!(),
                };
                // Zero-length bindings are invalid: pad to one word.
                let padded;
                let contents = if data.len() < 4 {
                    padded = [data, &[0u8; 4][..4 - data.len()]].concat();
                    &padded[..]
                } else {
                    data
                };
                let buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&self.label),
                    contents,
                    usage,
                });
                (i as u32, buf, rw)
            })
            .collect();
        let layout = self.pipeline.get_bind_group_layout(0);
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .map(|(i, b, _)| wgpu::BindGroupEntry { binding: *i, resource: b.as_entire_binding() })
            .collect();
        let scope = dev.push_error_scope(wgpu::ErrorFilter::Validation);
        let group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&self.label),
            layout: &layout,
            entries: &entries,
        });
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(&self.label) });
        {
            let mut pass = enc
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(&self.label), timestamp_writes: None });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
        }
        let staging: Vec<(wgpu::Buffer, u64)> = buffers
            .iter()
            .filter(|(_, _, rw)| *rw)
            .map(|(_, b, _)| {
                let s = dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: b.size(),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                enc.copy_buffer_to_buffer(b, 0, &s, 0, b.size());
                (s, b.size())
            })
            .collect();
        ctx.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Validation { what: self.label.clone(), message: e.to_string() });
        }
        read_back(ctx, &self.label, &staging, bindings)
    }
}

/// Bind group entries for `(binding, buffer)` pairs: a paged binding's buffer as its pages,
/// any other whole.
pub fn bind_entries<'a>(
    buffers: &[(u32, &'a wgpu::Buffer)],
    paged: &[PagedBinding],
    paging: &Paging,
) -> Vec<wgpu::BindGroupEntry<'a>> {
    let mut entries = Vec::with_capacity(buffers.len());
    for &(i, b) in buffers {
        match paged.iter().find(|p| p.binding == i) {
            Some(p) => entries.extend(super::pages::entries(p, paging, b)),
            None => entries.push(wgpu::BindGroupEntry { binding: i, resource: b.as_entire_binding() }),
        }
    }
    entries
}

#[cfg(not(target_arch = "wasm32"))]
fn read_back(
    ctx: &GpuContext,
    label: &str,
    staging: &[(wgpu::Buffer, u64)],
    bindings: &[Binding],
) -> Result<Vec<Vec<u8>>, GpuError> {
    let err = |m: String| GpuError::Readback { what: label.to_string(), message: m };
    let (tx, rx) = std::sync::mpsc::channel();
    for (s, _) in staging {
        let tx = tx.clone();
        s.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
    }
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| err(e.to_string()))?;
    drop(tx);
    for r in rx.iter() {
        r.map_err(|e| err(e.to_string()))?;
    }
    let lens = bindings.iter().filter_map(|b| match b {
        Binding::ReadWrite(d) => Some(d.len()),
        _ => None,
    });
    let mut out = Vec::with_capacity(staging.len());
    for ((s, _), len) in staging.iter().zip(lens) {
        let view = s.slice(..).get_mapped_range().map_err(|e| err(e.to_string()))?;
        out.push(view[..len].to_vec());
        drop(view);
        s.unmap();
    }
    Ok(out)
}

/// A kernel's dispatches with parameters of their own, made once and recorded every frame in one
/// compute pass: one uniform buffer holds each dispatch's parameter block at the adapter's
/// offset alignment, and each dispatch has its bind group. A frame that changes a parameter
/// writes it in place ([`Dispatches::write`]): queue writes land between the submits before
/// and after them, so a pass still in flight keeps the values it was submitted with.
pub struct Dispatches {
    params: wgpu::Buffer,
    stride: u64,
    /// Each dispatch's bind group and workgroups.
    groups: Vec<(wgpu::BindGroup, u32)>,
}

impl Dispatches {
    /// Dispatches of `kernel`, one per entry of `each` (its parameter block, bound at
    /// `binding`, and its workgroups), all on `buffers`.
    pub fn new<T: bytemuck::Pod>(
        ctx: &GpuContext,
        kernel: &Kernel,
        binding: u32,
        each: &[(T, u32)],
        buffers: &[(u32, &wgpu::Buffer)],
    ) -> Dispatches {
        let size = std::mem::size_of::<T>() as u64;
        let align = ctx.device.limits().min_uniform_buffer_offset_alignment as u64;
        let stride = size.div_ceil(align) * align;
        let mut bytes = vec![0u8; (stride * each.len().max(1) as u64) as usize];
        for (i, (p, _)) in each.iter().enumerate() {
            let at = i * stride as usize;
            bytes[at..at + size as usize].copy_from_slice(bytemuck::bytes_of(p));
        }
        let params = buffer_init(
            ctx,
            &format!("{} params", kernel.label),
            &bytes,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let groups = (0..each.len())
            .map(|i| (kernel.bind_group(ctx, (binding, &params, i as u64 * stride, size), buffers), each[i].1))
            .collect();
        Dispatches { params, stride, groups }
    }

    /// Replaces dispatch `i`'s parameter block from the next submit on.
    pub fn write<T: bytemuck::Pod>(&self, ctx: &GpuContext, i: usize, p: &T) {
        ctx.queue.write_buffer(&self.params, i as u64 * self.stride, bytemuck::bytes_of(p));
    }

    /// Records every dispatch, in order, in one compute pass of `kernel` (wgpu orders the
    /// dispatches of a pass that write what a later one reads).
    pub fn encode(&self, kernel: &Kernel, enc: &mut wgpu::CommandEncoder) {
        if self.groups.is_empty() {
            return;
        }
        let mut pass =
            enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(&kernel.label), timestamp_writes: None });
        pass.set_pipeline(&kernel.pipeline);
        for (group, workgroups) in &self.groups {
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(*workgroups, 1, 1);
        }
    }
}
