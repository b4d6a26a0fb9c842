//! Pipelines from hashable descriptions, the shader modules they come from, and the
//! render pass that starts from black.
//!
//! A pass describes its pipeline as a [`RenderPipelineDesc`] (or a
//! [`ComputePipelineDesc`]): plain data naming the shader file in `shaders/`, the entry
//! points, the vertex layout and the target. What every pipeline here has in common
//! (one bind group, triangle lists, no depth, one sample, one colour target writing all
//! channels) is written once, in [`render_pipeline`].

use crate::render::RenderError;
use crate::render::shaders;

/// What differs between the render pipelines of the passes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RenderPipelineDesc {
    /// Label of the pipeline (and of its layout).
    pub label: &'static str,
    /// The shader file in `shaders/` with both entry points.
    pub shader: &'static str,
    /// Vertex entry point.
    pub vertex: &'static str,
    /// Fragment entry point.
    pub fragment: &'static str,
    /// Vertex buffers (empty for a full-screen triangle).
    pub buffers: &'static [Option<wgpu::VertexBufferLayout<'static>>],
    /// Colour target format.
    pub format: wgpu::TextureFormat,
    /// Blending (`None`: replace).
    pub blend: Option<wgpu::BlendState>,
}

/// A compute pipeline: shader file and entry point.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ComputePipelineDesc {
    /// The shader file in `shaders/`.
    pub shader: &'static str,
    /// Entry point (also the label).
    pub entry: &'static str,
}

/// The shader `name` from `shaders/` (composed with its includes) as a module.
pub fn shader_module(device: &wgpu::Device, name: &str) -> Result<wgpu::ShaderModule, RenderError> {
    let src = shaders::compose(name)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    }))
}

fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::PipelineLayout {
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    })
}

/// Builds the render pipeline `desc` over the one bind-group layout `layout` (group 0).
pub fn render_pipeline(
    device: &wgpu::Device,
    desc: &RenderPipelineDesc,
    layout: &wgpu::BindGroupLayout,
) -> Result<wgpu::RenderPipeline, RenderError> {
    let module = shader_module(device, desc.shader)?;
    let layout = pipeline_layout(device, desc.label, layout);
    Ok(
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(desc.label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some(desc.vertex),
                compilation_options: Default::default(),
                buffers: desc.buffers,
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(desc.fragment),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: desc.format,
                    blend: desc.blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        }),
    )
}

/// Builds the compute pipeline `desc` over the one bind-group layout `layout`.
pub fn compute_pipeline(
    device: &wgpu::Device,
    desc: &ComputePipelineDesc,
    layout: &wgpu::BindGroupLayout,
) -> Result<wgpu::ComputePipeline, RenderError> {
    let module = shader_module(device, desc.shader)?;
    let layout = pipeline_layout(device, desc.entry, layout);
    Ok(
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(desc.entry),
            layout: Some(&layout),
            module: &module,
            entry_point: Some(desc.entry),
            compilation_options: Default::default(),
            cache: None,
        }),
    )
}

/// A render pass into `target` that starts from black.
pub fn clear_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    begin_pass(encoder, label, target, wgpu::Color::BLACK)
}

/// A render pass into `target` that starts from `clear`.
pub fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
    clear: wgpu::Color,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
