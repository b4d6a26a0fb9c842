//! The bind-group layout entries and render-pass set-up that every pass of the renderer
//! (sprites, tone map, exposure, warp, panorama) and the show's blit share, written once.

/// A pass's per-frame constants (`Globals`, `WarpGlobals`, `PanoramaGlobals`) at
/// `binding`, seen by `visibility`: a read-only storage buffer, `var<storage, read>` in
/// WGSL, not a uniform buffer. Mesa 22.3's lavapipe recompiles a shader whose branches
/// test uniform-buffer values ("inlined uniforms") every time its pipeline is bound and
/// never frees the code: 0.3 MiB per frame drawn (issue 13, docs/reliability.md, "Live
/// soak"). It inlines only uniform-buffer loads; the values and layout (all `vec4<f32>`
/// and `mat4x4<f32>`) are the same in a storage buffer.
pub fn constants_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A float texture of `dimension` at `binding` (`filterable` when it is sampled
/// linearly).
pub fn texture_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    dimension: wgpu::TextureViewDimension,
    filterable: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: dimension,
            multisampled: false,
        },
        count: None,
    }
}

/// A filtering sampler at `binding`.
pub fn sampler_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// A render pass into `target` that starts from black.
pub fn clear_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A bilinear sampler that clamps at the edges (colormap lookups, resampling one
/// rendered image into another).
pub fn linear_clamp_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

/// A bind group of `layout` whose entries are `resources` at bindings 0, 1, 2, … in
/// order.
pub fn bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource<'_>],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
        .iter()
        .enumerate()
        .map(|(i, r)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: r.clone(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A single-sample 2D texture of `size_px` (one layer, one mip level).
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    size_px: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// What differs between the render pipelines of the passes: the rest (one bind group,
/// triangle lists, no depth, one sample, one colour target writing all channels) is
/// the same for all of them.
pub struct PipelineSpec<'a> {
    /// Label of the pipeline (and of its layout).
    pub label: &'a str,
    /// The one bind-group layout (group 0).
    pub layout: &'a wgpu::BindGroupLayout,
    /// The shader module with both entry points.
    pub module: &'a wgpu::ShaderModule,
    /// Vertex entry point.
    pub vertex: &'a str,
    /// Fragment entry point.
    pub fragment: &'a str,
    /// Vertex buffers (empty for a full-screen triangle).
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    /// Colour target format.
    pub format: wgpu::TextureFormat,
    /// Blending (`None`: replace).
    pub blend: Option<wgpu::BlendState>,
}

/// Builds the render pipeline (and its layout) described by `spec`.
pub fn render_pipeline(device: &wgpu::Device, spec: &PipelineSpec<'_>) -> wgpu::RenderPipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(spec.label),
        bind_group_layouts: &[Some(spec.layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vertex),
            compilation_options: Default::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: spec.format,
                blend: spec.blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The shader `name` from `shaders/` (composed with its includes) as a module.
pub fn shader_module(
    device: &wgpu::Device,
    name: &str,
) -> Result<wgpu::ShaderModule, super::RenderError> {
    let src = super::shaders::compose(name)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    }))
}

/// Whether a pass writing sRGB-encoded colour into `format` must encode in the shader
/// (`true`: a linear format) or the hardware does (`false`: an sRGB format); other
/// formats are refused. Shared by the warp and panorama passes.
pub fn shader_encodes_output(format: wgpu::TextureFormat) -> Result<bool, super::RenderError> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba8UnormSrgb | F::Bgra8UnormSrgb => Ok(false),
        F::Rgba8Unorm | F::Bgra8Unorm | F::Rgba16Unorm | F::Rgba16Float | F::Rgba32Float => {
            Ok(true)
        }
        other => Err(super::RenderError::UnsupportedFormat(other)),
    }
}
