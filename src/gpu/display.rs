//! Showing frames in a window (the demo): the frame's 8-bit sRGB image goes into a texture,
//! is blitted into a composite target of the frame's size (where an overlay may be drawn on
//! top), and the composite is blitted, scaled, to the window. A screenshot reads the composite
//! back, so it has the frame's exact pixels whatever the window's size.

use super::{shaders, GpuContext, GpuError};

crate::wgsl_struct! {
    @wgsl Blit;
    /// `Blit` of blit.wgsl.
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    pub struct BlitParams {
        /// Source texels per target pixel.
        pub scale: [f32; 2],
        /// 1 when the target is an sRGB format.
        pub decode: u32,
        pub pad: u32,
    }
}

/// The composite's format: plain 8-bit values, so the image's sRGB bytes pass through as-is.
pub const COMPOSITE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

pub struct Display {
    layout: wgpu::BindGroupLayout,
    /// Blit pipelines by target format.
    pipelines: Vec<(wgpu::TextureFormat, wgpu::RenderPipeline)>,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    image: Option<wgpu::Texture>,
    composite: Option<wgpu::Texture>,
}

fn texture(ctx: &GpuContext, label: &str, w: u32, h: u32, usage: wgpu::TextureUsages) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: COMPOSITE_FORMAT,
        usage,
        view_formats: &[],
    })
}

impl Display {
    pub fn new(ctx: &GpuContext) -> Result<Display, GpuError> {
        let source = shaders::blit();
        super::validate_wgsl("blit.wgsl", &source)?;
        let dev = &ctx.device;
        let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        Ok(Display { layout, pipelines: Vec::new(), module, pipeline_layout, image: None, composite: None })
    }

    fn pipeline(&mut self, ctx: &GpuContext, format: wgpu::TextureFormat) -> wgpu::RenderPipeline {
        if let Some((_, p)) = self.pipelines.iter().find(|(f, _)| *f == format) {
            return p.clone();
        }
        let p = ctx.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("blit"),
            layout: Some(&self.pipeline_layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL })],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        self.pipelines.push((format, p.clone()));
        p
    }

    /// The composite target of the last frame (for an overlay's render pass).
    pub fn composite(&self) -> Option<&wgpu::Texture> {
        self.composite.as_ref()
    }

    /// Uploads a frame (`rgb`: 8-bit sRGB, row by row) and blits it into the composite.
    pub fn set_frame(&mut self, ctx: &GpuContext, enc: &mut wgpu::CommandEncoder, rgb: &[u8], w: u32, h: u32) {
        if self.image.as_ref().is_none_or(|t| t.width() != w || t.height() != h) {
            let u = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
            self.image = Some(texture(ctx, "frame", w, h, u));
            let u = wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC;
            self.composite = Some(texture(ctx, "composite", w, h, u));
        }
        let rgba: Vec<u8> = rgb.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect();
        let image = self.image.clone().expect("made above");
        ctx.queue.write_texture(
            image.as_image_copy(),
            &rgba,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
            image.size(),
        );
        let composite = self.composite.clone().expect("made above");
        self.blit(ctx, enc, &image, &composite.create_view(&Default::default()), COMPOSITE_FORMAT, (w, h));
    }

    /// Blits the composite onto `target` (a window's surface texture) of `size`.
    pub fn present(
        &mut self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        size: (u32, u32),
    ) {
        if let Some(c) = self.composite.clone() {
            self.blit(ctx, enc, &c, target, format, size);
        }
    }

    fn blit(
        &mut self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        src: &wgpu::Texture,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        size: (u32, u32),
    ) {
        let scale = [src.width() as f32 / size.0.max(1) as f32, src.height() as f32 / size.1.max(1) as f32];
        let u = BlitParams { scale, decode: format.is_srgb() as u32, pad: 0 };
        let ub = super::buffer_init(ctx, "blit", bytemuck::bytes_of(&u), wgpu::BufferUsages::UNIFORM);
        let view = src.create_view(&Default::default());
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 1, resource: ub.as_entire_binding() },
            ],
        });
        let pipeline = self.pipeline(ctx, format);
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("blit"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }

    /// The composite's pixels as 8-bit RGB, row by row (the screenshot).
    pub fn read_composite(&self, ctx: &GpuContext) -> Result<(Vec<u8>, u32, u32), GpuError> {
        let c = self.composite.as_ref().ok_or_else(|| GpuError::Validation {
            what: "screenshot".into(),
            message: "no frame has been shown yet".into(),
        })?;
        let (w, h) = (c.width(), c.height());
        let row = (4 * w).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("screenshot"),
            size: (row * h) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            c.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buf,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
            },
            c.size(),
        );
        ctx.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let err = |m: String| GpuError::Readback { what: "screenshot".into(), message: m };
        ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| err(e.to_string()))?;
        rx.recv().map_err(|e| err(e.to_string()))?.map_err(|e| err(e.to_string()))?;
        let view = buf.slice(..).get_mapped_range().map_err(|e| err(e.to_string()))?;
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            let r = &view[(y * row) as usize..(y * row + 4 * w) as usize];
            rgb.extend(r.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]));
        }
        drop(view);
        buf.unmap();
        Ok((rgb, w, h))
    }
}
