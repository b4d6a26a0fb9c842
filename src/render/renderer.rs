//! The dome renderer: gaussian sprites, additive HDR accumulation, tone map.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::colormap::{LUT_SIZE, lut_rgba8};
use super::projection::{Scene, ViewGeometry};
use super::settings::{ColorQuantity, ColorRange, Colormap, DomeSettings, Projection};
use super::{RenderError, shaders};

/// The HDR accumulation format for `device`: `Rgba32Float` where the device can blend
/// it (`FLOAT32_BLENDABLE`, which lavapipe has), else `Rgba16Float`.
///
/// Half floats carry 11 significant bits: with ~100 overlapping sprites per pixel the
/// small gaussian tails round away and a uniform sky came out 1.9 % dark (measured by
/// `uniform_sky_is_flat_to_the_rim`; 0.05 % with f32). Dense cores lose more.
pub fn preferred_hdr_format(device: &wgpu::Device) -> wgpu::TextureFormat {
    if device
        .features()
        .contains(wgpu::Features::FLOAT32_BLENDABLE)
    {
        wgpu::TextureFormat::Rgba32Float
    } else {
        wgpu::TextureFormat::Rgba16Float
    }
}

/// Narrowest sprite, pixels (gaussian sigma). Below about 0.6 px the sampled gaussian no
/// longer sums to its integral and particles would sparkle.
pub const MIN_SIGMA_PX: f32 = 0.7;

/// Overall brightness scale: with exposure 1 an isotropic sky of any number of particles
/// has surface brightness `BRIGHTNESS` (tone-mapped to `1 - exp(-BRIGHTNESS)`).
pub const BRIGHTNESS: f32 = 0.08;

/// Particles nearer to the camera than this (in box sides) are not drawn.
const NEAR_CULL_BOX_SIDES: f32 = 1e-4;
/// Inverse-square brightening stops at this distance (in box sides).
const NEAR_CLAMP_BOX_SIDES: f32 = 0.05;

/// Uniforms of both passes.
///
/// NOTE: keep in sync with `shaders/globals.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Globals {
    dome_from_world: [[f32; 4]; 4],
    frame: [f32; 4],
    proj: [f32; 4],
    sprite: [f32; 4],
    color: [f32; 4],
    fixed_color: [f32; 4],
    tone: [f32; 4],
    encode: [f32; 4],
}

/// One particle as the vertex shader sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Instance {
    /// World position.
    position: [f32; 3],
    /// Colour coordinate (scaled quantity).
    color: f32,
    /// Sprite size relative to the base size.
    size: f32,
}

/// Bytes per [`Instance`].
const INSTANCE_STRIDE: u64 = std::mem::size_of::<Instance>() as u64;

/// Largest density-adaptive enlargement of a sprite.
pub const MAX_ADAPTIVE_SCALE: f32 = 6.0;

/// The particles to draw, as borrowed structure-of-arrays slices (world units).
#[derive(Clone, Copy, Debug)]
pub struct ParticleSet<'a> {
    /// Positions along x.
    pub x: &'a [f32],
    /// Positions along y.
    pub y: &'a [f32],
    /// Positions along z.
    pub z: &'a [f32],
    /// The raw colour quantity per particle (cell density or speed, as chosen by
    /// [`DomeSettings::color_quantity`]); `None` draws every particle at the bottom of
    /// the colormap (or in the fixed colour).
    pub quantity: Option<&'a [f32]>,
    /// Density of each particle's cell (any unit), for density-adaptive sprite sizes
    /// ([`DomeSettings::adaptive_sprites`]); `None` gives every sprite the base size.
    pub density: Option<&'a [f32]>,
}

impl<'a> ParticleSet<'a> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// Draws a particle cloud as a domemaster fisheye or a perspective view.
///
/// One entry point, [`DomeRenderer::render`], draws into any texture view of the output
/// format given at creation (a window surface, an offscreen export target, a test
/// texture). The HDR accumulation target and the tone map live inside.
pub struct DomeRenderer {
    output_format: wgpu::TextureFormat,
    hdr_format: wgpu::TextureFormat,
    settings: DomeSettings,
    scene: Scene,
    globals: wgpu::Buffer,
    sprite_pipeline: wgpu::RenderPipeline,
    tonemap_pipeline: wgpu::RenderPipeline,
    tonemap_layout: wgpu::BindGroupLayout,
    sprite_bind_group: wgpu::BindGroup,
    lut: wgpu::Texture,
    lut_colormap: Option<Colormap>,
    hdr: Option<HdrTarget>,
    instances: Option<wgpu::Buffer>,
    instance_count: u32,
    staging: Vec<Instance>,
    auto_range: (f32, f32),
    // issue 12 (360° outputs): an extra rotation after dome_from_world.
    view_rotation: Option<glam::Mat4>,
}

struct HdrTarget {
    size_px: [u32; 2],
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
}

fn check_gpu(scope: wgpu::ErrorScopeGuard) -> Result<(), RenderError> {
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(RenderError::Gpu(e.to_string())),
    }
}

fn shader(device: &wgpu::Device, name: &str) -> Result<wgpu::ShaderModule, RenderError> {
    let src = shaders::compose(name)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    }))
}

/// Whether the tone-map pass must sRGB-encode itself, and the dither amplitude, for an
/// output format.
fn output_params(format: wgpu::TextureFormat) -> Result<(bool, f32), RenderError> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba8UnormSrgb | F::Bgra8UnormSrgb => Ok((false, 1.0 / 255.0)),
        F::Rgba8Unorm | F::Bgra8Unorm => Ok((true, 1.0 / 255.0)),
        F::Rgba16Unorm | F::Rgba16Float | F::Rgba32Float => Ok((true, 0.0)),
        other => Err(RenderError::UnsupportedFormat(other)),
    }
}

impl DomeRenderer {
    /// Builds the pipelines for views of `output_format`: `Bgra8UnormSrgb` /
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
        output_params(output_format)?;
        if !matches!(
            hdr_format,
            wgpu::TextureFormat::Rgba16Float | wgpu::TextureFormat::Rgba32Float
        ) {
            return Err(RenderError::UnsupportedFormat(hdr_format));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let sprite_module = shader(device, "sprites.wgsl")?;
        let tonemap_module = shader(device, "tonemap.wgsl")?;

        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("dome globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_entry = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let sprite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sprite layout"),
            entries: &[
                globals_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let tonemap_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tonemap layout"),
            entries: &[
                globals_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });

        let lut = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("colormap lut"),
            size: wgpu::Extent3d {
                width: LUT_SIZE,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let lut_view = lut.create_view(&wgpu::TextureViewDescriptor::default());
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("colormap sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let sprite_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sprite bind group"),
            layout: &sprite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&lut_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });

        let sprite_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sprite pipeline layout"),
            bind_group_layouts: &[Some(&sprite_layout)],
            immediate_size: 0,
        });
        let additive = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let sprite_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sprite pipeline"),
            layout: Some(&sprite_pl),
            vertex: wgpu::VertexState {
                module: &sprite_module,
                entry_point: Some("vs_sprite"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: INSTANCE_STRIDE,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32],
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &sprite_module,
                entry_point: Some("fs_sprite"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: hdr_format,
                    blend: Some(wgpu::BlendState {
                        color: additive,
                        alpha: additive,
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let tonemap_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tonemap pipeline layout"),
            bind_group_layouts: &[Some(&tonemap_layout)],
            immediate_size: 0,
        });
        let tonemap_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("tonemap pipeline"),
            layout: Some(&tonemap_pl),
            vertex: wgpu::VertexState {
                module: &tonemap_module,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &tonemap_module,
                entry_point: Some("fs_tonemap"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: output_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        check_gpu(scope)?;

        let mut renderer = Self {
            output_format,
            hdr_format,
            settings: DomeSettings::default(),
            scene: Scene::default(),
            globals,
            sprite_pipeline,
            tonemap_pipeline,
            tonemap_layout,
            sprite_bind_group,
            lut,
            lut_colormap: None,
            hdr: None,
            instances: None,
            instance_count: 0,
            staging: Vec::new(),
            auto_range: (0.0, 1.0),
            view_rotation: None,
        };
        renderer.write_lut(queue);
        Ok(renderer)
    }

    /// The format of the views [`Self::render`] draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// The HDR accumulation format in use.
    pub fn hdr_format(&self) -> wgpu::TextureFormat {
        self.hdr_format
    }

    /// Turns the view by `rotation` after the settings' own transform (`None`: no turn).
    /// The cube faces of the 360° outputs use it (`render::panorama`); issue 12.
    pub fn set_view_rotation(&mut self, rotation: Option<glam::Mat4>) {
        self.view_rotation = rotation;
    }

    /// The current view settings.
    pub fn settings(&self) -> &DomeSettings {
        &self.settings
    }

    /// Replaces the view settings (validated first; nothing changes on error). A change
    /// of [`DomeSettings::color_quantity`] needs a new [`Self::upload_particles`] with
    /// that quantity.
    pub fn set_settings(&mut self, settings: DomeSettings) -> Result<(), RenderError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Sets the orbit centre and length scale (usually [`Scene::from_box_size`]).
    pub fn set_scene(&mut self, scene: Scene) {
        self.scene = scene;
    }

    /// The scene in use.
    pub fn scene(&self) -> Scene {
        self.scene
    }

    /// The geometry a render into a target of `size_px` will use (for previews and
    /// tests that predict where a particle lands).
    pub fn geometry(&self, size_px: [u32; 2]) -> ViewGeometry {
        ViewGeometry::new(&self.settings, &self.scene, size_px)
    }

    /// The colour range (in the scaled unit: log10 density or speed) the next render
    /// uses: the manual range, or the automatic one from the last upload.
    pub fn color_range_in_use(&self) -> (f32, f32) {
        match self.settings.color_range {
            ColorRange::Manual { min, max } => (min, max),
            ColorRange::Auto => self.auto_range,
        }
    }

    /// Number of particles uploaded.
    pub fn particle_count(&self) -> u32 {
        self.instance_count
    }

    /// Uploads particle positions and their colour quantity (raw: the renderer applies
    /// log10 for density). Recomputes the automatic colour range.
    pub fn upload_particles(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        particles: &ParticleSet<'_>,
    ) -> Result<(), RenderError> {
        let n = particles.x.len();
        if particles.y.len() != n
            || particles.z.len() != n
            || particles.quantity.is_some_and(|q| q.len() != n)
            || particles.density.is_some_and(|d| d.len() != n)
        {
            return Err(RenderError::ParticleLengths {
                x: n,
                y: particles.y.len(),
                z: particles.z.len(),
                quantity: particles.quantity.map(<[f32]>::len),
            });
        }
        let quantity = self.settings.color_quantity;
        let adaptive = self.settings.adaptive_sprites;
        // Sprite scale (ρ_median / ρ)^(1/3): the spacing of particles relative to the
        // typical spacing, like an SPH smoothing length.
        let reference = match (adaptive, particles.density) {
            (true, Some(d)) => median_positive(d),
            _ => None,
        };
        self.staging.clear();
        self.staging.reserve(n);
        self.staging.extend((0..n).map(|i| {
            let color = particles.quantity.map_or(0.0, |q| quantity.scaled(q[i]));
            let size = match (reference, particles.density) {
                (Some(r), Some(d)) if d[i] > 0.0 => {
                    (r / d[i]).cbrt().clamp(1.0, MAX_ADAPTIVE_SCALE)
                }
                (Some(_), Some(_)) => MAX_ADAPTIVE_SCALE,
                _ => 1.0,
            };
            Instance {
                position: [particles.x[i], particles.y[i], particles.z[i]],
                color,
                size,
            }
        }));
        self.auto_range = auto_range(&self.staging);
        self.instance_count = u32::try_from(n).map_err(|_| RenderError::ParticleLengths {
            x: n,
            y: n,
            z: n,
            quantity: None,
        })?;
        if n == 0 {
            return Ok(());
        }
        let bytes: &[u8] = bytemuck::cast_slice(&self.staging);
        let needed = bytes.len() as u64;
        let big_enough = self.instances.as_ref().is_some_and(|b| b.size() >= needed);
        if !big_enough {
            let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
            self.instances = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("particle instances"),
                size: needed.next_power_of_two().max(256),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            check_gpu(scope)?;
        }
        if let Some(buffer) = &self.instances {
            queue.write_buffer(buffer, 0, bytes);
        }
        Ok(())
    }

    fn write_lut(&mut self, queue: &wgpu::Queue) {
        let map = self.settings.colormap;
        if self.lut_colormap == Some(map) {
            return;
        }
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.lut,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &lut_rgba8(map),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(LUT_SIZE * 4),
                rows_per_image: Some(1),
            },
            wgpu::Extent3d {
                width: LUT_SIZE,
                height: 1,
                depth_or_array_layers: 1,
            },
        );
        self.lut_colormap = Some(map);
    }

    fn ensure_hdr(&mut self, device: &wgpu::Device, size_px: [u32; 2]) -> Result<(), RenderError> {
        if self.hdr.as_ref().is_some_and(|h| h.size_px == size_px) {
            return Ok(());
        }
        let max = device.limits().max_texture_dimension_2d;
        let [width, height] = size_px;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::TargetTooLarge { width, height, max });
        }
        self.hdr = None;
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hdr accumulation"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: self.hdr_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        check_gpu(scope)?;
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap bind group"),
            layout: &self.tonemap_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        });
        self.hdr = Some(HdrTarget {
            size_px,
            view,
            bind_group,
        });
        Ok(())
    }

    fn globals(&self, size_px: [u32; 2]) -> Result<Globals, RenderError> {
        let s = &self.settings;
        let geo = self.geometry(size_px);
        let (encode_srgb, dither) = output_params(self.output_format)?;
        let (lo, hi) = self.color_range_in_use();
        let n = self.instance_count.max(1) as f32;
        // Pixels per radian at the image centre: the flux is scaled by this squared so
        // the accumulated value is flux per steradian, independent of resolution.
        let px_per_rad = match geo.projection {
            Projection::Fisheye => geo.radius_px / geo.theta_max_rad,
            Projection::Perspective => geo.focal_px,
        };
        let flux = 4.0 * std::f32::consts::PI / n * BRIGHTNESS * px_per_rad * px_per_rad;
        let box_side = self.scene.box_side;
        let fixed = s.fixed_color;
        Ok(Globals {
            dome_from_world: (self.view_rotation.unwrap_or(glam::Mat4::IDENTITY)
                * geo.dome_from_world)
                .to_cols_array_2d(),
            frame: [
                size_px[0] as f32,
                size_px[1] as f32,
                geo.centre_px.x,
                geo.centre_px.y,
            ],
            proj: [
                match geo.projection {
                    Projection::Fisheye => 0.0,
                    Projection::Perspective => 1.0,
                },
                geo.radius_px,
                geo.theta_max_rad,
                geo.focal_px,
            ],
            sprite: [
                s.sprite_size_deg.to_radians(),
                MIN_SIGMA_PX,
                flux,
                geo.camera_distance,
            ],
            color: [
                if s.color_quantity == ColorQuantity::Fixed {
                    1.0
                } else {
                    0.0
                },
                lo,
                hi,
                NEAR_CULL_BOX_SIDES * box_side,
            ],
            fixed_color: [
                fixed[0],
                fixed[1],
                fixed[2],
                NEAR_CLAMP_BOX_SIDES * box_side,
            ],
            tone: [
                s.exposure,
                s.gamma,
                if s.log_scaling { 1.0 } else { 0.0 },
                s.fade.clamp(0.0, 1.0),
            ],
            encode: [if encode_srgb { 1.0 } else { 0.0 }, dither, 0.0, 0.0],
        })
    }

    /// Draws the uploaded particles with the current settings into `view`, a
    /// `size_px[0]` × `size_px[1]` texture view of [`Self::output_format`], and submits.
    ///
    /// This is the one render entry point: windows, previews, export and tests all use
    /// it.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        view: &wgpu::TextureView,
        size_px: [u32; 2],
    ) -> Result<(), RenderError> {
        self.ensure_hdr(device, size_px)?;
        self.write_lut(queue);
        let globals = self.globals(size_px)?;
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let Some(hdr) = &self.hdr else {
            return Err(RenderError::Gpu("HDR target missing".into()));
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dome frame"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sprites"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &hdr.view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let (Some(instances), true) = (&self.instances, self.instance_count > 0) {
                pass.set_pipeline(&self.sprite_pipeline);
                pass.set_bind_group(0, &self.sprite_bind_group, &[]);
                pass.set_vertex_buffer(
                    0,
                    instances.slice(..u64::from(self.instance_count) * INSTANCE_STRIDE),
                );
                pass.draw(0..6, 0..self.instance_count);
            }
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("tonemap"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.tonemap_pipeline);
            pass.set_bind_group(0, &hdr.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([encoder.finish()]);
        check_gpu(scope)
    }
}

/// 1st and 99.5th percentile of the colour coordinate, from at most 65,536 evenly
/// strided samples (deterministic). Widened when degenerate.
fn auto_range(particles: &[Instance]) -> (f32, f32) {
    if particles.is_empty() {
        return (0.0, 1.0);
    }
    let stride = particles.len().div_ceil(65_536);
    let mut v: Vec<f32> = particles
        .iter()
        .step_by(stride)
        .map(|p| p.color)
        .filter(|q| q.is_finite())
        .collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_unstable_by(f32::total_cmp);
    let at = |f: f32| v[((v.len() - 1) as f32 * f).round() as usize];
    let (lo, hi) = (at(0.01), at(0.995));
    if hi - lo > 1e-6 * lo.abs().max(1.0) {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// Median of the positive values of `v` (strided sample of at most 65,536).
fn median_positive(v: &[f32]) -> Option<f32> {
    let stride = v.len().div_ceil(65_536).max(1);
    let mut s: Vec<f32> = v
        .iter()
        .step_by(stride)
        .copied()
        .filter(|d| *d > 0.0 && d.is_finite())
        .collect();
    if s.is_empty() {
        return None;
    }
    let mid = s.len() / 2;
    let (_, m, _) = s.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}

/// World-space helper: the speed of each particle from SoA velocity slices.
pub fn speeds(vx: &[f32], vy: &[f32], vz: &[f32], out: &mut Vec<f32>) {
    out.clear();
    out.extend(
        vx.iter()
            .zip(vy)
            .zip(vz)
            .map(|((&x, &y), &z)| Vec3::new(x, y, z).length()),
    );
}
