//! 360° outputs: six 90° perspective faces drawn by the dome renderer, resampled into an
//! equirectangular (2:1) or a 3 × 2 cube-map frame. Geometry in
//! [`crate::render::projection360`]; shader `shaders/panorama.wgsl`.

use super::binding;
use bytemuck::{Pod, Zeroable};

use super::projection360::CUBE_FACES;
use super::settings::Projection;
use super::{DomeRenderer, RenderError};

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

/// NOTE: keep in sync with `PanoramaGlobals` in shaders/panorama.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct PanoramaGlobals {
    frame: [f32; 4],
    codec: [f32; 4],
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

struct Faces {
    side_px: u32,
    layers: Vec<wgpu::TextureView>,
    array: wgpu::TextureView,
}

/// Renders 360° frames with a [`DomeRenderer`] (created with [`FACE_FORMAT`]).
pub struct PanoramaPass {
    kind: PanoramaKind,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    globals: wgpu::Buffer,
    encode_output: bool,
    faces: Option<Faces>,
}

fn check_gpu(scope: wgpu::ErrorScopeGuard) -> Result<(), RenderError> {
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(RenderError::Gpu(e.to_string())),
    }
}

impl PanoramaPass {
    /// Builds the resampling pipeline for views of `output_format`.
    pub fn new(
        device: &wgpu::Device,
        kind: PanoramaKind,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let encode_output = binding::shader_encodes_output(output_format)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = binding::shader_module(device, "panorama.wgsl")?;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("panorama layout"),
            entries: &[
                binding::constants_entry(0, wgpu::ShaderStages::FRAGMENT),
                binding::texture_entry(
                    1,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2Array,
                    true,
                ),
                binding::sampler_entry(2, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let pipeline = binding::render_pipeline(
            device,
            &binding::PipelineSpec {
                label: "panorama pipeline",
                layout: &layout,
                module: &module,
                vertex: "vs_fullscreen",
                fragment: "fs_panorama",
                buffers: &[],
                format: output_format,
                blend: None,
            },
        );
        let sampler = binding::linear_clamp_sampler(device, "panorama sampler");
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("panorama globals"),
            size: std::mem::size_of::<PanoramaGlobals>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        check_gpu(scope)?;
        Ok(Self {
            kind,
            pipeline,
            layout,
            sampler,
            globals,
            encode_output,
            faces: None,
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
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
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
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        check_gpu(scope)?;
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
        self.faces = Some(Faces {
            side_px,
            layers,
            array,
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
        let Some(faces) = &self.faces else {
            return Err(RenderError::Gpu("panorama faces missing".into()));
        };
        let saved = renderer.settings().clone();
        let mut face_settings = saved.clone();
        face_settings.projection = Projection::Perspective;
        face_settings.perspective_fov_deg = 90.0;
        renderer.set_settings(face_settings)?;
        // One column-density range for the six faces (one histogram over all of
        // them), so the frame has the domemaster's look, without seams.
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
        result?;

        let g = PanoramaGlobals {
            frame: [
                size_px[0] as f32,
                size_px[1] as f32,
                match self.kind {
                    PanoramaKind::Equirect => 0.0,
                    PanoramaKind::Cubemap => 1.0,
                },
                side as f32,
            ],
            codec: [1.0, if self.encode_output { 1.0 } else { 0.0 }, 0.0, 0.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let bind_group = binding::bind_group(
            device,
            "panorama bind group",
            &self.layout,
            &[
                self.globals.as_entire_binding(),
                wgpu::BindingResource::TextureView(&faces.array),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        );
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("panorama"),
        });
        {
            let mut pass = binding::clear_pass(&mut encoder, "panorama", target);
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([encoder.finish()]);
        check_gpu(scope)
    }
}
