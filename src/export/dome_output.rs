//! What the export's render stage draws after the dome renderer: the domemaster as it is,
//! warped through a spherical-mirror mesh, or resampled into a 360° frame (issue 12).

use crate::render::panorama::{FACE_FORMAT, PanoramaPass};
use crate::render::warp::{WarpPass, load_mesh};
use crate::render::{DomeRenderer, GpuContext, OffscreenTarget, RenderError};

use super::{ExportError, ExportOptions};

/// The render stage's output path.
pub enum DomeOutput {
    /// The renderer draws the frame itself (fisheye or perspective).
    Direct,
    /// The renderer draws a `size_px` domemaster into `source`; the warp pass draws it
    /// onto the projector-sized frame.
    Warp {
        /// The pass.
        pass: WarpPass,
        /// The domemaster texture (kept alive for its view).
        _texture: wgpu::Texture,
        /// Its view.
        view: wgpu::TextureView,
        /// Its size.
        size_px: [u32; 2],
    },
    /// Six faces resampled into an equirect or cube-map frame.
    Panorama(PanoramaPass),
}

impl DomeOutput {
    /// The renderer and the output path for `opts`, drawing into views of `format`.
    pub fn new(
        gpu: &GpuContext,
        opts: &ExportOptions,
        format: wgpu::TextureFormat,
    ) -> Result<(DomeRenderer, Self), ExportError> {
        if let Some(kind) = opts.panorama {
            let renderer = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT)?;
            let pass = PanoramaPass::new(&gpu.device, kind, format)?;
            return Ok((renderer, DomeOutput::Panorama(pass)));
        }
        if let Some(name) = &opts.warp {
            let mesh = load_mesh(name)?;
            let renderer = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT)?;
            let pass = WarpPass::new(&gpu.device, &mesh, FACE_FORMAT, format)?;
            let size_px = [opts.size_px, opts.size_px];
            let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("export domemaster"),
                size: wgpu::Extent3d {
                    width: size_px[0],
                    height: size_px[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: FACE_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            return Ok((
                renderer,
                DomeOutput::Warp {
                    pass,
                    _texture: texture,
                    view,
                    size_px,
                },
            ));
        }
        let renderer = DomeRenderer::new(&gpu.device, &gpu.queue, format)?;
        Ok((renderer, DomeOutput::Direct))
    }

    /// Draws the uploaded particles into `target`.
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        renderer: &mut DomeRenderer,
        target: &OffscreenTarget,
    ) -> Result<(), RenderError> {
        match self {
            DomeOutput::Direct => {
                renderer.render(&gpu.device, &gpu.queue, target.view(), target.size_px())
            }
            DomeOutput::Warp {
                pass,
                view,
                size_px,
                ..
            } => {
                renderer.render(&gpu.device, &gpu.queue, view, *size_px)?;
                pass.render(&gpu.device, &gpu.queue, view, target.view(), target.size_px())
            }
            DomeOutput::Panorama(pass) => pass.render(
                &gpu.device,
                &gpu.queue,
                renderer,
                target.view(),
                target.size_px(),
            ),
        }
    }
}
