//! What the export's render stage draws after the dome renderer: the domemaster as it is,
//! warped through a spherical-mirror mesh, or resampled into a 360° frame.

use crate::render::panorama::{FACE_FORMAT, PanoramaKind, PanoramaPass};
use crate::render::warp::WarpPass;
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
        pass: Box<WarpPass>,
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
        use crate::render::caps::Output;
        // Refused here, before any frame: the output's capabilities on this adapter.
        gpu.require(match (opts.panorama, &opts.warp) {
            (Some(PanoramaKind::Equirect), _) => Output::Equirect,
            (Some(PanoramaKind::Cubemap), _) => Output::Cubemap,
            (None, Some(_)) => Output::Warp,
            (None, None) if opts.bit_depth > 8 => Output::Export16,
            (None, None) => Output::Export8,
        })?;
        if let Some(kind) = opts.panorama {
            let renderer = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT)?;
            let pass = PanoramaPass::new(&gpu.gpu(), kind, format)?;
            return Ok((renderer, DomeOutput::Panorama(pass)));
        }
        if let Some(source) = &opts.warp {
            let mesh = source.load()?;
            let renderer = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT)?;
            let pass = Box::new(WarpPass::new(&gpu.gpu(), &mesh, FACE_FORMAT, format)?);
            let size_px = [opts.size_px, opts.size_px];
            let texture = crate::render::target::texture_2d(
                &gpu.device,
                "export domemaster",
                size_px,
                FACE_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            );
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
                pass.render(
                    &gpu.device,
                    &gpu.queue,
                    view,
                    target.view(),
                    target.size_px(),
                )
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

#[cfg(test)]
mod tests {
    use crate::export::ExportOptions;
    use crate::render::panorama::PanoramaKind;

    fn opts() -> ExportOptions {
        ExportOptions {
            preset: "paper-delta-0.5".into(),
            size_px: 1024,
            ..ExportOptions::default()
        }
    }

    #[test]
    fn warp_and_360_options_are_checked_before_work() {
        let ok = ExportOptions {
            warp: Some(crate::render::warp::WarpSource::Standard16x9),
            projector_size_px: Some([1920, 1080]),
            ..opts()
        };
        ok.validate_values().unwrap();
        assert_eq!(ok.frame_size_px(), [1920, 1080]);
        let e = |o: ExportOptions| o.validate_values().unwrap_err().to_string();
        let msg = e(ExportOptions {
            projector_size_px: None,
            ..ok.clone()
        });
        assert!(
            msg.contains("--warp") && msg.contains("--projector-size"),
            "{msg}"
        );
        let msg = e(ExportOptions {
            projector_size_px: Some([1024, 1024]),
            ..ok.clone()
        });
        assert!(msg.contains("aspect") && msg.contains("1.7778"), "{msg}");
        let msg = e(ExportOptions {
            panorama: Some(PanoramaKind::Equirect),
            ..ok.clone()
        });
        assert!(msg.contains("--warp"), "{msg}");
        let dir = std::env::temp_dir().join(format!("vplanet-warp-opt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.data");
        std::fs::write(&bad, "2\n2 2\n0 0 0 0 1\n0 0 0 0 x\n").unwrap();
        let msg = e(ExportOptions {
            warp: Some(crate::render::warp::WarpSource::File(bad.clone())),
            ..ok.clone()
        });
        assert!(
            msg.contains("bad.data:4") && msg.contains("not a number"),
            "{msg}"
        );
        let _ = std::fs::remove_dir_all(&dir);
        let eq = ExportOptions {
            panorama: Some(PanoramaKind::Equirect),
            ..opts()
        };
        assert_eq!(eq.frame_size_px(), [2048, 1024]);
        let cm = ExportOptions {
            panorama: Some(PanoramaKind::Cubemap),
            ..opts()
        };
        assert_eq!(cm.frame_size_px(), [1536, 1024]);
    }
}
