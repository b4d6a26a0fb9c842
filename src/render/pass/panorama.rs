//! 360° outputs: six 90° perspective faces drawn by the dome renderer, resampled into an
//! equirectangular (2:1) or a 3 × 2 cube-map frame. Geometry in
//! [`crate::render::projection360`]; shader `shaders/panorama.wgsl`.

use bytemuck::{Pod, Zeroable};

use crate::render::gpu::format::{OutputEncoding, SrgbBy, output_encoding, source_decoding};
use crate::render::gpu::layout::{self, bind_group, linear_clamp_sampler, sequential};
use crate::render::gpu::pipeline::{RenderPipelineDesc, clear_pass, render_pipeline};
use crate::render::gpu::uniforms::{Uniform, UniformBuffer};
use crate::render::gpu::{Gpu, scoped};
use crate::render::projection360::CUBE_FACES;
use crate::render::settings::Projection;
use crate::render::{DomeRenderer, RenderError};

/// Which 360° frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PanoramaKind {
    /// Equirectangular, 2:1, the full sphere around the camera.
    Equirect,
    /// Six faces in one 3:2 image ([`crate::render::projection360::CUBE_LAYOUT`]).
    Cubemap,
}

impl PanoramaKind {
    /// Frame size for a frame height of `height_px`: equirect `2h × h`, cube map
    /// `3f × 2f` with faces `f = h / 2` (so the height is `2f`, even).
    pub fn frame_size(self, height_px: u32) -> [u32; 2] {
        match self {
            PanoramaKind::Equirect => [2 * height_px, height_px],
            PanoramaKind::Cubemap => {
                let f = (height_px / 2).max(1);
                [3 * f, 2 * f]
            }
        }
    }

    /// Face side used for a frame of `size_px`: a quarter of the equirect width (one
    /// face pixel per frame pixel at the equator), or the cube map's own faces.
    pub fn face_side(self, size_px: [u32; 2]) -> u32 {
        match self {
            PanoramaKind::Equirect => size_px[0].div_ceil(4).max(1),
            PanoramaKind::Cubemap => (size_px[1] / 2).max(1),
        }
    }
}

/// Constants of `shaders/panorama.wgsl` (members described there).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct PanoramaGlobals {
    size_px: [f32; 2],
    kind: u32,
    face_side_px: f32,
    decode_srgb: u32,
    encode_srgb: u32,
}

/// Values of [`PanoramaGlobals`]' `kind` (the WGSL constants of the same names).
const PANORAMA_EQUIRECT: u32 = 0;
const PANORAMA_CUBEMAP: u32 = 1;

impl Uniform for PanoramaGlobals {
    const WGSL_STRUCT: &'static str = "PanoramaGlobals";
    const SHADER: &'static str = "panorama.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] = crate::uniform_members!(PanoramaGlobals {
        size_px,
        kind,
        face_side_px,
        decode_srgb,
        encode_srgb
    });
    const CONSTANTS: &'static [(&'static str, u32)] = &[
        ("PANORAMA_EQUIRECT", PANORAMA_EQUIRECT),
        ("PANORAMA_CUBEMAP", PANORAMA_CUBEMAP),
    ];
}

/// The format of the faces: what the dome renderer writes for the panorama (sRGB-encoded
/// values in half floats; filterable everywhere). Create the [`DomeRenderer`] passed to
/// [`PanoramaPass::render`] with this output format.
pub const FACE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Layers of the face texture: the six faces and one that is never drawn. wgpu's GL
/// backend makes every square texture of exactly six layers a GL cube map (its target
/// is fixed at creation), which the `texture_2d_array` of `shaders/panorama.wgsl` then
/// samples as nothing: every equirect and cube-map frame came out black on GL llvmpipe.
/// A seventh layer keeps it a 2D array on every backend (one path everywhere, one face
/// more of memory).
const FACE_LAYERS: u32 = 7;

/// The face texture's views: one per face to draw into, the array to sample, and the
/// pass's bind group over it.
struct Faces {
    side_px: u32,
    layers: Vec<wgpu::TextureView>,
    bind_group: wgpu::BindGroup,
}

/// Renders 360° frames with a [`DomeRenderer`] (created with [`FACE_FORMAT`]).
pub struct PanoramaPass {
    kind: PanoramaKind,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    globals: UniformBuffer<PanoramaGlobals>,
    decoding: SrgbBy,
    encoding: OutputEncoding,
    faces: Option<Faces>,
}

impl PanoramaPass {
    /// Builds the resampling pipeline for views of `output_format`.
    pub fn new(
        gpu: &Gpu<'_>,
        kind: PanoramaKind,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let device = gpu.device;
        let decoding = source_decoding(FACE_FORMAT)?;
        let encoding = output_encoding(output_format)?;
        scoped(device, wgpu::ErrorFilter::Validation, || {
            // Constants, the faces, their sampler.
            let layout = sequential(
                device,
                "panorama layout",
                wgpu::ShaderStages::FRAGMENT,
                &[
                    layout::constants(),
                    layout::texture(wgpu::TextureViewDimension::D2Array, true),
                    layout::sampler(),
                ],
            );
            let desc = RenderPipelineDesc {
                label: "panorama pipeline",
                shader: "panorama.wgsl",
                vertex: "vs_fullscreen",
                fragment: "fs_panorama",
                buffers: &[],
                format: output_format,
                blend: None,
            };
            Ok(Self {
                kind,
                pipeline: render_pipeline(device, &desc, &layout)?,
                layout,
                sampler: linear_clamp_sampler(device, "panorama sampler"),
                globals: UniformBuffer::new(device, "panorama globals"),
                decoding,
                encoding,
                faces: None,
            })
        })
    }
    /// Which frame this pass makes.
    pub fn kind(&self) -> PanoramaKind {
        self.kind
    }

    fn ensure_faces(&mut self, device: &wgpu::Device, side_px: u32) -> Result<(), RenderError> {
        if self.faces.as_ref().is_some_and(|f| f.side_px == side_px) {
            return Ok(());
        }
        let max = device.limits().max_texture_dimension_2d;
        if side_px > max {
            return Err(RenderError::TargetTooLarge {
                width: side_px,
                height: side_px,
                max,
            });
        }
        let texture = scoped(device, wgpu::ErrorFilter::OutOfMemory, || {
            Ok(device.create_texture(&wgpu::TextureDescriptor {
                label: Some("panorama faces"),
                size: wgpu::Extent3d {
                    width: side_px,
                    height: side_px,
                    depth_or_array_layers: FACE_LAYERS,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: FACE_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            }))
        })?;
        let layers = (0..6)
            .map(|k| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("panorama face"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: k,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let array = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("panorama faces array"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            array_layer_count: Some(6),
            ..Default::default()
        });
        let bind_group = bind_group(
            device,
            "panorama bind group",
            &self.layout,
            &[
                self.globals.binding(),
                wgpu::BindingResource::TextureView(&array),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        );
        self.faces = Some(Faces {
            side_px,
            layers,
            bind_group,
        });
        Ok(())
    }

    /// Draws the six faces with `renderer` (its settings are used with the perspective
    /// projection at a 90° field of view; they are restored afterwards), then resamples
    /// them into `target`, a `size_px` view of the output format.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &mut DomeRenderer,
        target: &wgpu::TextureView,
        size_px: [u32; 2],
    ) -> Result<(), RenderError> {
        if renderer.output_format() != FACE_FORMAT {
            return Err(RenderError::UnsupportedFormat(renderer.output_format()));
        }
        let side = self.kind.face_side(size_px);
        self.ensure_faces(device, side)?;
        self.draw_faces(device, queue, renderer, side)?;
        self.globals.write(
            queue,
            &PanoramaGlobals {
                size_px: [size_px[0] as f32, size_px[1] as f32],
                kind: match self.kind {
                    PanoramaKind::Equirect => PANORAMA_EQUIRECT,
                    PanoramaKind::Cubemap => PANORAMA_CUBEMAP,
                },
                face_side_px: side as f32,
                decode_srgb: self.decoding.shader_flag(),
                encode_srgb: self.encoding.srgb.shader_flag(),
            },
        );
        scoped(device, wgpu::ErrorFilter::Validation, || {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("panorama"),
            });
            self.record(&mut encoder, target);
            queue.submit([encoder.finish()]);
            Ok(())
        })
    }

    /// The six faces of side `side` drawn by `renderer` with one column-density range
    /// (one histogram over all of them), so the frame has the domemaster's look,
    /// without seams.
    fn draw_faces(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &mut DomeRenderer,
        side: u32,
    ) -> Result<(), RenderError> {
        let Some(faces) = &self.faces else {
            return Err(RenderError::Gpu("panorama faces missing".into()));
        };
        let saved = renderer.settings().clone();
        let mut face_settings = saved.clone();
        face_settings.projection = Projection::Perspective;
        face_settings.perspective_fov_deg = 90.0;
        renderer.set_settings(face_settings)?;
        // On wgpu's GL backend (llvmpipe, measured) the faces submitted back to back
        // lost their captions (of a caption straddling two faces at 1024 × 512, half
        // the ink, at 2048 × 1024 all of it), while each face drawn alone was right:
        // there each face is finished before the next one's constants are written.
        let finish_each_face = device.adapter_info().backend == wgpu::Backend::Gl;
        let views: Vec<(&wgpu::TextureView, Option<glam::Mat4>)> = CUBE_FACES
            .iter()
            .zip(&faces.layers)
            .map(|(face, layer)| (layer, Some(glam::Mat4::from_mat3(face.face_from_camera()))))
            .collect();
        let result = renderer.render_shared(device, queue, &views, [side, side], finish_each_face);
        renderer.set_settings(saved)?;
        result
    }

    /// Records the resampling of the faces drawn last into `target` (nothing before the
    /// first [`Self::render`]).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        let mut pass = clear_pass(encoder, "panorama", target);
        if let Some(faces) = &self.faces {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &faces.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
