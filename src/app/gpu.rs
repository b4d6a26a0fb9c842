//! GPU pieces of the show that are not the dome renderer: the dome image texture
//! (rendered once per frame, shown in the dome window and the console preview), the
//! blit onto window surfaces, and writing screenshots.

use crate::render::binding;
use std::collections::HashMap;
use std::path::Path;

use super::AppError;

/// Format of the dome image: 8-bit sRGB, read as sRGB by egui and by sRGB surfaces;
/// a plain `Rgba8Unorm` view passes the encoded bytes to non-sRGB surfaces unchanged.
pub const DOME_IMAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DOME_IMAGE_RAW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The blit shader (`shaders/blit.wgsl`, validated with the others by naga).
const BLIT_WGSL: &str = include_str!("../../shaders/blit.wgsl");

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

/// Draws a texture over a whole render target (one pipeline per target format).
pub struct Blitter {
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    sampler: wgpu::Sampler,
    /// By target format and whether the shader encodes sRGB (`fs_encode`).
    pipelines: HashMap<(wgpu::TextureFormat, bool), wgpu::RenderPipeline>,
}

impl Blitter {
    /// Compiles the blit shader.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BLIT_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit layout"),
            entries: &[
                binding::texture_entry(
                    0,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2,
                    true,
                ),
                binding::sampler_entry(1, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            module,
            layout,
            pipeline_layout,
            sampler,
            pipelines: HashMap::new(),
        }
    }

    fn pipeline(
        &mut self,
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        encode: bool,
    ) -> &wgpu::RenderPipeline {
        self.pipelines.entry((format, encode)).or_insert_with(|| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("blit"),
                layout: Some(&self.pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &self.module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &self.module,
                    entry_point: Some(if encode { "fs_encode" } else { "fs_main" }),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                multiview_mask: None,
                cache: None,
            })
        })
    }

    /// Records a pass that covers `target` (of `format`) with `image`.
    pub fn blit(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        image: &DomeImage,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) {
        // sRGB target: sample the sRGB view (decode, re-encode: identity); otherwise
        // pass the encoded bytes through the raw view, or, without view formats, decode
        // through the sRGB view and encode in the shader.
        let (src, encode) = match (&image.raw_view, format.is_srgb()) {
            (_, true) => (&image.view, false),
            (Some(raw), false) => (raw, false),
            (None, false) => (&image.view, true),
        };
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(src),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        let pipeline = self.pipeline(device, format, encode).clone();
        let mut pass = binding::clear_pass(encoder, "blit", target);
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..3, 0..1);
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
