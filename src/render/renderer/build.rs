//! Construction of the [`DomeRenderer`], and its pass list.

use super::{DomeRenderer, Framing, preferred_hdr_format};
use crate::render::RenderError;
use crate::render::gpu::Gpu;
use crate::render::gpu::format::{check_hdr_format, output_encoding};
use crate::render::pass::exposure::ExposurePass;
use crate::render::pass::sprites::SpritePass;
use crate::render::pass::tonemap::ToneMapPass;
use crate::render::pass::{DomePass, Formats, Shared};
use crate::render::projection::Scene;
use crate::render::settings::DomeSettings;

/// The dome passes, in the order they record within each phase
/// ([`crate::render::pass::Phase`]): the sprites start each view's HDR target, the
/// exposure samples it and takes the range, the tone map writes the output.
fn dome_passes(gpu: &Gpu<'_>, formats: Formats) -> Result<Vec<Box<dyn DomePass>>, RenderError> {
    Ok(vec![
        Box::new(SpritePass::new(gpu, formats)?),
        Box::new(ExposurePass::new(gpu, formats)?),
        Box::new(ToneMapPass::new(gpu, formats)?),
    ])
}

impl DomeRenderer {
    /// Builds the passes for views of `output_format`: `Bgra8UnormSrgb` /
    /// `Rgba8UnormSrgb` (windows, 8-bit export; hardware sRGB encoding, dithered),
    /// `Rgba8Unorm`/`Bgra8Unorm`, `Rgba16Unorm`, `Rgba16Float` (shader sRGB encoding).
    ///
    /// The HDR accumulation format is [`preferred_hdr_format`].
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        Self::with_hdr_format(device, queue, output_format, preferred_hdr_format(device))
    }

    /// As [`Self::new`] with an explicit HDR format (`Rgba16Float`, or `Rgba32Float` on
    /// devices with `FLOAT32_BLENDABLE`).
    pub fn with_hdr_format(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        output_format: wgpu::TextureFormat,
        hdr_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        output_encoding(output_format)?;
        check_hdr_format(hdr_format)?;
        let gpu = Gpu::new(device, queue);
        let formats = Formats {
            hdr: hdr_format,
            output: output_format,
        };
        let (shared, passes) = gpu.scoped(wgpu::ErrorFilter::Validation, || {
            Ok((Shared::new(&gpu)?, dome_passes(&gpu, formats)?))
        })?;
        let range_readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density range readback"),
            size: 16,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut renderer = Self {
            formats,
            settings: DomeSettings::default(),
            scene: Scene::default(),
            shared,
            passes,
            hdr: Vec::new(),
            bound: None,
            particles: Default::default(),
            framing: Framing::default(),
            view_rotation: None,
            fixed_view: None,
            range_readback,
            linear_output: false,
        };
        renderer.shared.lut.write(queue, renderer.settings.colormap);
        Ok(renderer)
    }
}
