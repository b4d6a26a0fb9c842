//! GPU pieces of the show that are not the dome renderer: the dome image texture
//! (rendered once per frame, shown in the dome window and the console preview), the
//! blit onto window surfaces, and writing screenshots.

use crate::render::pass::blit::{BlitImage, BlitPass};
use std::path::Path;

use super::AppError;

/// Format of the dome image: 8-bit sRGB, read as sRGB by egui and by sRGB surfaces;
/// a plain `Rgba8Unorm` view passes the encoded bytes to non-sRGB surfaces unchanged.
pub const DOME_IMAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DOME_IMAGE_RAW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The texture the dome renderer draws into each frame.
pub struct DomeImage {
    /// The texture.
    pub texture: wgpu::Texture,
    /// sRGB view (egui preview, sRGB surfaces).
    pub view: wgpu::TextureView,
    /// Raw-bytes view (non-sRGB surfaces), where the adapter has view formats
    /// (`DownlevelFlags::VIEW_FORMATS`; GL has not): without it the blit reads the sRGB
    /// view and encodes sRGB itself.
    pub raw_view: Option<wgpu::TextureView>,
    /// Size, pixels.
    pub size_px: [u32; 2],
}

impl DomeImage {
    /// A new image of `size_px`; `view_formats`: whether the adapter has
    /// `DownlevelFlags::VIEW_FORMATS` (a texture may then be viewed in another format).
    pub fn new(device: &wgpu::Device, size_px: [u32; 2], view_formats: bool) -> Self {
        let raw_formats: &[wgpu::TextureFormat] = if view_formats {
            &[DOME_IMAGE_RAW_FORMAT]
        } else {
            &[]
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("dome image"),
            size: wgpu::Extent3d {
                width: size_px[0].max(1),
                height: size_px[1].max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DOME_IMAGE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: raw_formats,
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let raw_view = view_formats.then(|| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                format: Some(DOME_IMAGE_RAW_FORMAT),
                ..Default::default()
            })
        });
        Self {
            texture,
            view,
            raw_view,
            size_px,
        }
    }
}

/// Whether `adapter` lets a texture be viewed in another format (the dome image's raw
/// view).
pub fn has_view_formats(adapter: &wgpu::Adapter) -> bool {
    adapter
        .get_downlevel_capabilities()
        .flags
        .contains(wgpu::DownlevelFlags::VIEW_FORMATS)
}

/// Draws the dome image over whole window surfaces: one [`BlitPass`] per surface format.
pub struct Blitter {
    passes: Vec<BlitPass>,
}

impl Blitter {
    /// No pass yet (each comes with the first blit into its format).
    pub fn new(_device: &wgpu::Device) -> Self {
        Self { passes: Vec::new() }
    }

    /// Records a pass that covers `target` (of `format`) with `image` (nothing, and a
    /// line on stderr, when the pass cannot be built).
    pub fn blit(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        image: &DomeImage,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) {
        let index = match self.passes.iter().position(|p| p.format() == format) {
            Some(i) => i,
            None => match BlitPass::new(device, format) {
                Ok(pass) => {
                    self.passes.push(pass);
                    self.passes.len() - 1
                }
                Err(e) => {
                    eprintln!("blit: {e}");
                    return;
                }
            },
        };
        let image = BlitImage {
            srgb: &image.view,
            raw: image.raw_view.as_ref(),
        };
        self.passes[index].record(device, encoder, image, target);
    }
}

/// Writes RGBA8 pixels as a PNG (atomically: temporary file, then rename).
pub fn save_png(path: &Path, size_px: [u32; 2], rgba: Vec<u8>) -> Result<(), AppError> {
    use crate::export::png_out::{Pixels, encode_png, write_atomically};
    let bytes = encode_png(0, size_px, &Pixels::Rgba8(rgba))?;
    Ok(write_atomically(
        &path.with_extension("png.tmp"),
        path,
        &bytes,
    )?)
}

/// Hands the console the device's GPU errors: the count, the frame in which it last grew
/// and the last message (shown by `ui::gpu_error_banner`).
pub fn record_gpu_errors(
    log: &crate::render::gpu::GpuErrorLog,
    frame: &mut crate::ui::FrameStats,
    frame_index: u64,
) {
    let count = log.count();
    if count != frame.gpu_errors {
        frame.gpu_errors = count;
        frame.gpu_error_frame = frame_index;
        frame.last_gpu_error = log.last();
    }
    frame.frame_index = frame_index;
}
