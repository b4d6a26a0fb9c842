//! The sprite pass: every particle a gaussian footprint through the projection
//! (`shaders/footprint.wgsl`), added into the HDR target. It starts each view's
//! accumulation: the target is written whole. Two ways, by
//! [`DomeSettings::sprites`](crate::render::DomeSettings::sprites): the compute path
//! ([`super::splat`], the default) or two triangles per particle through the rasteriser
//! (`shaders/sprites.wgsl`), which also draws any frame the compute path cannot.

use super::frame::{Bindings, DomePass, Formats, Frame, Phase, Prepare};
use super::splat::SplatSums;
use crate::render::RenderError;
use crate::render::gpu::Gpu;
use crate::render::gpu::layout::{self, bind_group, sequential};
use crate::render::gpu::pipeline::{RenderPipelineDesc, begin_pass, render_pipeline};
use crate::render::particles::INSTANCE_STRIDE;

const ADDITIVE: wgpu::BlendComponent = wgpu::BlendComponent {
    src_factor: wgpu::BlendFactor::One,
    dst_factor: wgpu::BlendFactor::One,
    operation: wgpu::BlendOperation::Add,
};

/// One instance per particle: position and colour coordinate, then the size factor.
const INSTANCE_LAYOUT: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: INSTANCE_STRIDE,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32],
    })];

/// The pipeline of the sprites into an HDR target of `hdr`.
fn desc(hdr: wgpu::TextureFormat) -> RenderPipelineDesc {
    RenderPipelineDesc {
        label: "sprite pipeline",
        shader: "sprites.wgsl",
        vertex: "vs_sprite",
        fragment: "fs_sprite",
        buffers: &INSTANCE_LAYOUT,
        format: hdr,
        blend: Some(wgpu::BlendState {
            color: ADDITIVE,
            alpha: ADDITIVE,
        }),
    }
}

/// Gaussian sprites, additive into the HDR target.
pub struct SpritePass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    bind_group: Option<wgpu::BindGroup>,
    splat: SplatSums,
}

impl SpritePass {
    /// The pipeline for HDR targets of `formats.hdr`.
    pub fn new(gpu: &Gpu<'_>, formats: Formats) -> Result<Self, RenderError> {
        // Constants, colour table, its sampler.
        let layout = sequential(
            gpu.device,
            "sprite layout",
            wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            &[
                layout::constants(),
                layout::texture_2d(true),
                layout::sampler(),
            ],
        );
        let pipeline = render_pipeline(gpu.device, &desc(formats.hdr), &layout)?;
        Ok(Self {
            pipeline,
            layout,
            bind_group: None,
            splat: SplatSums::new(gpu, formats.hdr)?,
        })
    }
}

impl DomePass for SpritePass {
    fn bind(&mut self, gpu: &Gpu<'_>, b: &Bindings<'_>) -> Result<(), RenderError> {
        let shared = b.shared;
        self.bind_group = Some(bind_group(
            gpu.device,
            "sprite bind group",
            &self.layout,
            &[
                shared.constants.binding(),
                wgpu::BindingResource::TextureView(&shared.lut.view),
                wgpu::BindingResource::Sampler(&shared.lut.sampler),
            ],
        ));
        self.splat.bind(gpu, b)
    }

    fn prepare(&mut self, gpu: &Gpu<'_>, p: &Prepare<'_>) {
        self.splat.prepare(gpu, p);
    }

    fn record(&self, encoder: &mut wgpu::CommandEncoder, phase: Phase, frame: &Frame<'_>) {
        if phase != Phase::Accumulate {
            return;
        }
        let Some(hdr) = frame.targets.get(frame.slot) else {
            return;
        };
        if self.splat.serves(frame) {
            self.splat.record(encoder, frame, hdr);
            return;
        }
        let mut pass = begin_pass(encoder, "sprites", &hdr.view, wgpu::Color::TRANSPARENT);
        let particles = frame.particles;
        if let (Some(instances), Some(bind_group), true) =
            (&particles.instances, &self.bind_group, particles.count > 0)
        {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.set_vertex_buffer(
                0,
                instances.slice(..u64::from(particles.count) * INSTANCE_STRIDE),
            );
            pass.draw(0..6, 0..particles.count);
        }
    }
}
