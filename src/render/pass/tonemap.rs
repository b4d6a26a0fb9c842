//! The tone map (`shaders/tonemap.wgsl`): one full-screen triangle from a view's HDR
//! target into its output view: surface brightness (divided by the pixel solid angle),
//! exposure, tone curve or the column-density colormap over the range, gamma, fade,
//! dither, sRGB as [`crate::render::gpu::format`] decides, and the caption composited
//! over it ([`super::caption`]).

use super::caption::CaptionLayer;
use super::frame::{Bindings, DomePass, Formats, Frame, Phase};
use crate::render::RenderError;
use crate::render::gpu::Gpu;
use crate::render::gpu::layout::{self, bind_group, sequential};
use crate::render::gpu::pipeline::{RenderPipelineDesc, clear_pass, render_pipeline};

/// HDR targets tone-mapped into views of `output`.
pub struct ToneMapPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// One per HDR target.
    bind_groups: Vec<wgpu::BindGroup>,
}

impl ToneMapPass {
    /// The pipeline for output views of `formats.output`.
    pub fn new(gpu: &Gpu<'_>, formats: Formats) -> Result<Self, RenderError> {
        let [c0, c1, c2] = CaptionLayer::binding_types();
        // Constants, HDR target, colour table, its sampler, the column-density range,
        // then the caption's three bindings.
        let layout = sequential(
            gpu.device,
            "tonemap layout",
            wgpu::ShaderStages::FRAGMENT,
            &[
                layout::constants(),
                layout::texture_2d(false),
                layout::texture_2d(true),
                layout::sampler(),
                layout::constants(),
                c0,
                c1,
                c2,
            ],
        );
        let desc = RenderPipelineDesc {
            label: "tonemap pipeline",
            shader: "tonemap.wgsl",
            vertex: "vs_fullscreen",
            fragment: "fs_tonemap",
            buffers: &[],
            format: formats.output,
            blend: None,
        };
        let pipeline = render_pipeline(gpu.device, &desc, &layout)?;
        Ok(Self {
            pipeline,
            layout,
            bind_groups: Vec::new(),
        })
    }
}

impl DomePass for ToneMapPass {
    fn bind(&mut self, gpu: &Gpu<'_>, b: &Bindings<'_>) -> Result<(), RenderError> {
        let shared = b.shared;
        self.bind_groups = b
            .targets
            .iter()
            .map(|t| {
                let [c0, c1, c2] = shared.caption.resources();
                bind_group(
                    gpu.device,
                    "tonemap bind group",
                    &self.layout,
                    &[
                        shared.constants.binding(),
                        wgpu::BindingResource::TextureView(&t.view),
                        wgpu::BindingResource::TextureView(&shared.lut.view),
                        wgpu::BindingResource::Sampler(&shared.lut.sampler),
                        shared.column_range.as_entire_binding(),
                        c0,
                        c1,
                        c2,
                    ],
                )
            })
            .collect();
        Ok(())
    }

    fn record(&self, encoder: &mut wgpu::CommandEncoder, phase: Phase, frame: &Frame<'_>) {
        let (Phase::Output, Some(bind_group)) = (phase, self.bind_groups.get(frame.slot)) else {
            return;
        };
        let mut pass = clear_pass(encoder, "tonemap", frame.output);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
