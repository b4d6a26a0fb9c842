//! What a frame is drawn as after the dome renderer, at any target size (the live
//! show's dome window): the domemaster as it is, warped through a spherical-mirror mesh
//! onto the target, or resampled into a 360° frame.

use super::gpu::Gpu;
use super::panorama::{FACE_FORMAT, PanoramaKind, PanoramaPass};
use super::warp::{WarpMesh, WarpPass};
use super::{DomeRenderer, RenderError};

/// Largest domemaster side drawn for a warp, pixels (the source of a projector-sized
/// image; larger adds no detail a 4K projector can show).
pub const MAX_WARP_SOURCE_PX: u32 = 4096;

/// How a frame is made from the dome renderer's image.
#[derive(Clone, Debug, Default)]
pub enum OutputKind {
    /// The renderer draws the target itself (fisheye or perspective).
    #[default]
    Direct,
    /// Through this spherical-mirror mesh.
    Warp(WarpMesh),
    /// A 360° frame.
    Panorama(PanoramaKind),
}

struct WarpSource {
    _texture: wgpu::Texture,
    view: wgpu::TextureView,
    side_px: u32,
}

enum Stage {
    Direct,
    Warp {
        pass: Box<WarpPass>,
        source: Option<WarpSource>,
    },
    Panorama(PanoramaPass),
}

/// The output stage: creates its renderer with the right format and draws frames into
/// targets of any size.
pub struct OutputStage {
    stage: Stage,
}

impl OutputStage {
    /// The stage for `kind` drawing into views of `format`, and the renderer it draws
    /// with (its output format is the stage's choice: `format` for [`OutputKind::Direct`],
    /// [`FACE_FORMAT`] otherwise).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        kind: &OutputKind,
        format: wgpu::TextureFormat,
    ) -> Result<(DomeRenderer, Self), RenderError> {
        let gpu = Gpu::new(device, queue);
        let (renderer_format, stage) = match kind {
            OutputKind::Direct => (format, Stage::Direct),
            OutputKind::Warp(mesh) => (
                FACE_FORMAT,
                Stage::Warp {
                    pass: Box::new(WarpPass::new(&gpu, mesh, FACE_FORMAT, format)?),
                    source: None,
                },
            ),
            OutputKind::Panorama(k) => (
                FACE_FORMAT,
                Stage::Panorama(PanoramaPass::new(&gpu, *k, format)?),
            ),
        };
        let renderer = DomeRenderer::new(device, queue, renderer_format)?;
        Ok((renderer, Self { stage }))
    }

    /// Draws the uploaded particles with `renderer` into `target` (`size_px`). A warp
    /// draws a square domemaster of the target's larger side (at most
    /// [`MAX_WARP_SOURCE_PX`]) and then the mesh onto the whole target.
    pub fn render(
        &mut self,
        renderer: &mut DomeRenderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &wgpu::TextureView,
        size_px: [u32; 2],
    ) -> Result<(), RenderError> {
        match &mut self.stage {
            Stage::Direct => renderer.render(device, queue, target, size_px),
            Stage::Warp { pass, source } => {
                let side = size_px[0].max(size_px[1]).clamp(1, MAX_WARP_SOURCE_PX);
                if source.as_ref().is_none_or(|s| s.side_px != side) {
                    *source = Some(warp_source(device, side));
                }
                let Some(s) = source else {
                    return Err(RenderError::Gpu("warp source missing".into()));
                };
                renderer.render(device, queue, &s.view, [side, side])?;
                pass.render(device, queue, &s.view, target, size_px)
            }
            Stage::Panorama(pass) => pass.render(device, queue, renderer, target, size_px),
        }
    }
}

fn warp_source(device: &wgpu::Device, side_px: u32) -> WarpSource {
    let texture = super::target::texture_2d(
        device,
        "warp domemaster",
        [side_px, side_px],
        FACE_FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
    );
    let view = texture.create_view(&Default::default());
    WarpSource {
        _texture: texture,
        view,
        side_px,
    }
}
