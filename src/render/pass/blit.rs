//! The blit: an 8-bit sRGB image (the show's dome image) drawn over a whole render
//! target of one format with one full-screen triangle (`shaders/blit.wgsl`), onto the
//! show's window surfaces. Whether the stored bytes pass through or are decoded and
//! encoded again follows the target's format ([`SrgbBy::for_format`]).

use crate::render::RenderError;
use crate::render::gpu::format::SrgbBy;
use crate::render::gpu::layout::{self, bind_group, linear_clamp_sampler, sequential};
use crate::render::gpu::pipeline::{RenderPipelineDesc, clear_pass, render_pipeline};

/// The image a blit samples: one texture of an sRGB format, seen two ways.
#[derive(Clone, Copy)]
pub struct BlitImage<'a> {
    /// The sRGB view (sampling decodes to linear).
    pub srgb: &'a wgpu::TextureView,
    /// The same texels as a plain `Unorm` view (sampling returns the encoded values),
    /// where the adapter has view formats (`DownlevelFlags::VIEW_FORMATS`; GL has not).
    pub raw: Option<&'a wgpu::TextureView>,
}

/// Draws an sRGB image over a whole render target of one format.
pub struct BlitPass {
    format: wgpu::TextureFormat,
    /// `fs_main`: the sample written as it is.
    copy: wgpu::RenderPipeline,
    /// `fs_encode`: the (decoded) sample sRGB-encoded by the shader.
    encode: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

fn desc(format: wgpu::TextureFormat, fragment: &'static str) -> RenderPipelineDesc {
    RenderPipelineDesc {
        label: "blit",
        shader: "blit.wgsl",
        vertex: "vs_main",
        fragment,
        buffers: &[],
        format,
        blend: None,
    }
}

impl BlitPass {
    /// The pipelines for targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        // The image, its sampler.
        let layout = sequential(
            device,
            "blit layout",
            wgpu::ShaderStages::FRAGMENT,
            &[layout::texture_2d(true), layout::sampler()],
        );
        Ok(Self {
            format,
            copy: render_pipeline(device, &desc(format, "fs_main"), &layout)?,
            encode: render_pipeline(device, &desc(format, "fs_encode"), &layout)?,
            layout,
            sampler: linear_clamp_sampler(device, "blit sampler"),
        })
    }

    /// The target format this pass draws into.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// Records a pass that covers `target` (of [`Self::format`]) with `image`. An sRGB
    /// target samples the sRGB view (decode, then the hardware encodes: the stored
    /// bytes); a linear one the raw view (the bytes pass through), or, without one, the
    /// sRGB view with the shader encoding again.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        image: BlitImage<'_>,
        target: &wgpu::TextureView,
    ) {
        let (source, pipeline) = match (SrgbBy::for_format(self.format), image.raw) {
            (SrgbBy::Hardware, _) => (image.srgb, &self.copy),
            (SrgbBy::Shader, Some(raw)) => (raw, &self.copy),
            (SrgbBy::Shader, None) => (image.srgb, &self.encode),
        };
        let bind_group = bind_group(
            device,
            "blit bind group",
            &self.layout,
            &[
                wgpu::BindingResource::TextureView(source),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        );
        let mut pass = clear_pass(encoder, "blit", target);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
