//! The dome renderer: gaussian sprites, additive HDR accumulation, tone map.

use bytemuck::{Pod, Zeroable};

use super::camera::CloudFrame;
use super::caption::{CaptionLayer, CaptionPlane, CaptionSpec};
use super::colormap::{LUT_SIZE, lut_rgba8};
use super::exposure::{ColumnRange, LiveSmoothing};
use super::particles::{INSTANCE_STRIDE, Instance, ParticleSet, auto_range, pack_instances};
use super::projection::{Scene, ViewGeometry};
use super::settings::{ColorQuantity, ColorRange, Colormap, DomeSettings, Look, Projection};
use crate::render::RenderError;
use crate::render::binding;

mod build;
mod frame;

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
    look: [f32; 4],
    auto_range: [f32; 4],
    cloud_cone: [f32; 4],
}

/// Bins of the column-density histogram (keep in sync with `HIST_BINS` in
/// `shaders/globals.wgsl`).
const HIST_BINS: u64 = 512;
/// About this many pixels per side are sampled for the histogram (every
/// `max(1, side / HISTOGRAM_SIDE)`-th pixel in x and y): 262,144 samples set a
/// percentile to well under one bin (1/32 decade).
const HISTOGRAM_SIDE: u32 = 512;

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
    /// HDR targets: one for [`Self::render`], one per view for [`Self::render_shared`].
    hdr: Vec<HdrTarget>,
    instances: Option<wgpu::Buffer>,
    instance_count: u32,
    staging: Vec<Instance>,
    auto_range: (f32, f32),
    /// The last upload coloured by particle type (`ParticleSet::particle_type`).
    typed_colours: bool,
    exposure_pipeline: wgpu::ComputePipeline,
    range_pipeline: wgpu::ComputePipeline,
    exposure_layout: wgpu::BindGroupLayout,
    histogram: wgpu::Buffer,
    column_range: wgpu::Buffer,
    range_readback: wgpu::Buffer,
    lut_view: wgpu::TextureView,
    sampler: wgpu::Sampler,
    cloud: Option<CloudFrame>,
    view_cloud: Option<CloudFrame>,
    smoothing: Option<LiveSmoothing>,
    last_render: Option<std::time::Instant>,
    // issue 12 (360° outputs): an extra rotation after dome_from_world.
    view_rotation: Option<glam::Mat4>,
    // issue 11: the caption drawn after the tone map.
    caption: CaptionLayer,
}

struct HdrTarget {
    size_px: [u32; 2],
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    /// The caption texture generation `bind_group` binds.
    caption_generation: u64,
    exposure_bind_group: wgpu::BindGroup,
}

fn check_gpu(scope: wgpu::ErrorScopeGuard) -> Result<(), RenderError> {
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(RenderError::Gpu(e.to_string())),
    }
}

use binding::shader_module as shader;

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

    /// The caption drawn over every frame from the next [`Self::render`] on (`None` or
    /// empty text: none), after the tone map, with alpha = opacity × `fade`
    /// (`render::caption`, docs/rendering.md). Checked first; nothing changes on error.
    /// The text is rasterised again only when it changes.
    pub fn set_caption(&mut self, caption: Option<&CaptionSpec>) -> Result<(), RenderError> {
        self.caption.set(caption)
    }

    /// Where the current caption lies for the current settings (before a 360° face
    /// rotation), in the frame [`ViewGeometry::pixel_from_direction`] takes.
    pub fn caption_plane(&self) -> Option<CaptionPlane> {
        self.caption.plane(&self.settings)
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
        ViewGeometry::framed(
            &self.settings,
            &self.scene,
            self.view_cloud.as_ref(),
            size_px,
        )
    }

    /// The cloud frame (centre, r90, disk axis) of the last upload.
    pub fn cloud_frame(&self) -> Option<CloudFrame> {
        self.cloud
    }

    /// Live show: smooth the column-density range and the follow camera in time
    /// (`Some`, e.g. [`LiveSmoothing::default`], a 1 s time constant, measured between
    /// [`Self::render`] calls), or use each frame's own range and framing (`None`, the
    /// default: export and tests, deterministic).
    pub fn set_live_smoothing(&mut self, smoothing: Option<LiveSmoothing>) {
        self.smoothing = smoothing;
        self.last_render = None;
    }

    /// Reads back the column-density range the last [`Self::render`] used (waits for
    /// the GPU).
    pub fn read_column_range(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<ColumnRange, RenderError> {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("range readback"),
        });
        encoder.copy_buffer_to_buffer(&self.column_range, 0, &self.range_readback, 0, 16);
        queue.submit([encoder.finish()]);
        let slice = self.range_readback.slice(..);
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
        rx.recv()
            .map_err(|e| RenderError::Gpu(e.to_string()))?
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let v: [f32; 4] = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            let mut v = [0.0f32; 4];
            for (o, c) in v.iter_mut().zip(data.chunks_exact(4)) {
                *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            }
            v
        };
        self.range_readback.unmap();
        Ok(ColumnRange {
            log10_min: v[0],
            log10_max: v[1],
            lit_samples: v[3] as u64,
        })
    }

    /// The colour range (in the scaled unit: log10 density or speed) the next render
    /// uses: the manual range, or the automatic one from the last upload.
    pub fn color_range_in_use(&self) -> (f32, f32) {
        if self.typed_colours && self.settings.color_quantity != ColorQuantity::Fixed {
            // Colours by particle type: the coordinates are on 0..1 already.
            return (0.0, 1.0);
        }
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
        let n = pack_instances(particles, &self.settings, &mut self.staging)?;
        self.typed_colours = particles.particle_type.is_some();
        self.auto_range = auto_range(&self.staging);
        self.cloud =
            CloudFrame::from_particles(particles.x, particles.y, particles.z, particles.density);
        if self.smoothing.is_none() || self.view_cloud.is_none() {
            self.view_cloud = self.cloud;
        }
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

    /// At least `slots` HDR targets of `size_px` (all of them of that size).
    fn ensure_hdr(
        &mut self,
        device: &wgpu::Device,
        size_px: [u32; 2],
        slots: usize,
    ) -> Result<(), RenderError> {
        if self.hdr.first().is_some_and(|h| h.size_px != size_px) {
            self.hdr.clear();
        }
        if self.hdr.len() >= slots {
            return Ok(());
        }
        let max = device.limits().max_texture_dimension_2d;
        let [width, height] = size_px;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::TargetTooLarge { width, height, max });
        }
        while self.hdr.len() < slots {
            let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
            let texture = binding::texture_2d(
                device,
                "hdr accumulation",
                size_px,
                self.hdr_format,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            check_gpu(scope)?;
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let bind_group = self.tonemap_bind_group(device, &view);
            let exposure_bind_group = binding::bind_group(
                device,
                "exposure bind group",
                &self.exposure_layout,
                &[
                    self.globals.as_entire_binding(),
                    wgpu::BindingResource::TextureView(&view),
                    self.histogram.as_entire_binding(),
                    self.column_range.as_entire_binding(),
                ],
            );
            self.hdr.push(HdrTarget {
                size_px,
                view,
                bind_group,
                caption_generation: self.caption.generation(),
                exposure_bind_group,
            });
        }
        Ok(())
    }

    /// The tone-map pass's bind group over the HDR target `hdr_view` (and the current
    /// caption texture).
    fn tonemap_bind_group(
        &self,
        device: &wgpu::Device,
        hdr_view: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        let [c0, c1, c2] = self.caption.resources();
        binding::bind_group(
            device,
            "tonemap bind group",
            &self.tonemap_layout,
            &[
                self.globals.as_entire_binding(),
                wgpu::BindingResource::TextureView(hdr_view),
                wgpu::BindingResource::TextureView(&self.lut_view),
                wgpu::BindingResource::Sampler(&self.sampler),
                self.column_range.as_entire_binding(),
                c0,
                c1,
                c2,
            ],
        )
    }

    fn globals(&self, size_px: [u32; 2], range_weight: f32) -> Result<Globals, RenderError> {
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
        let column = s.look == Look::ColumnDensity;
        // Emission: the flux of an isotropic sky of surface brightness BRIGHTNESS.
        // Column density: mass 1/n per particle, so the accumulated value divided by the
        // pixel solid angle is the mass per steradian (total mass 1).
        let flux = if column {
            px_per_rad * px_per_rad / n
        } else {
            4.0 * std::f32::consts::PI / n * BRIGHTNESS * px_per_rad * px_per_rad
        };
        let stride = (size_px[0].min(size_px[1]) / HISTOGRAM_SIDE).max(1);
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
            look: [
                if column { 1.0 } else { 0.0 },
                0.0,
                s.range_high_percentile / 100.0,
                s.range_decades,
            ],
            auto_range: [stride as f32, range_weight, s.exposure.log10(), 0.0],
            cloud_cone: self.cloud_cone(&geo),
        })
    }

    /// The cone of the framed cloud's r90 sphere as seen from the camera: (dome-frame
    /// direction of its centre, cosine of its angular radius); everything when there is
    /// no cloud frame or the camera is inside the sphere.
    fn cloud_cone(&self, geo: &ViewGeometry) -> [f32; 4] {
        let all = [0.0, 0.0, 1.0, -2.0];
        let Some(c) = self.view_cloud else {
            return all;
        };
        let Some(dir) = geo.direction_from_world(c.centre) else {
            return all;
        };
        let d = (c.centre - geo.camera_world).length();
        if d <= c.r90 {
            return all;
        }
        let cos = (1.0 - (c.r90 / d).powi(2)).max(0.0).sqrt();
        [dir.x, dir.y, dir.z, cos]
    }
}
