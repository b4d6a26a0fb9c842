//! The dome renderer: the ordered list of dome passes ([`crate::render::pass`]) over HDR
//! accumulation targets, and the state they draw from (settings, scene, particles,
//! framing, caption).
//!
//! - `build.rs`: construction, and the pass list.
//! - `frame.rs`: one frame, phase by phase, for one view or several sharing a range.
//! - `constants.rs`: the view constants the passes share.
//! - `upload.rs`: the particles on the GPU.

use crate::render::RenderError;
use crate::render::camera::CloudFrame;
use crate::render::caption::{CaptionPlane, CaptionSpec};
use crate::render::exposure::{ColumnRange, LiveSmoothing};
use crate::render::pass::splat;
use crate::render::pass::{DomePass, Formats, HdrTarget, Shared};
use crate::render::projection::{FixedView, Scene, ViewGeometry};
use crate::render::settings::{DomeSettings, SpritePath};

mod build;
pub mod constants;
mod frame;
mod upload;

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

/// The follow camera's framing and the live show's smoothing in time.
#[derive(Default)]
struct Framing {
    /// The cloud frame of the last upload.
    cloud: Option<CloudFrame>,
    /// The frame the view is framed on (the last upload's, or smoothed towards it).
    view_cloud: Option<CloudFrame>,
    /// Smoothing of the range and framing (`None`: each frame its own).
    smoothing: Option<LiveSmoothing>,
    /// When the last render with smoothing was.
    last_render: Option<std::time::Instant>,
}

/// Which sprite path draws a frame ([`SpritePath::Compute`], [`SpritePath::Cpu`] or
/// [`SpritePath::Triangles`]) and why, in words for the log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SpritesInUse {
    /// The path.
    pub path: SpritePath,
    /// Why: the settings asked for it, the adapter decided `auto`, or the compute path
    /// cannot draw the frame (and what it lacks).
    pub why: String,
}

impl SpritesInUse {
    fn new(path: SpritePath, why: &str) -> Self {
        Self {
            path,
            why: why.to_string(),
        }
    }
}

impl std::fmt::Display for SpritesInUse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = match self.path {
            SpritePath::Triangles => "triangles",
            SpritePath::Cpu => "cpu",
            SpritePath::Auto | SpritePath::Compute => "compute",
        };
        write!(f, "{name} ({})", self.why)
    }
}

/// What the passes' bind groups depend on besides the HDR targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct BindKey {
    /// The caption texture's generation.
    caption: u64,
    /// The instance buffer's generation.
    particles: u64,
    /// The sprite path asked for.
    sprites: SpritePath,
    /// The compute splat's channels.
    splat_channels: u32,
}

/// Draws a particle cloud as a domemaster fisheye or a perspective view.
///
/// One entry point, [`DomeRenderer::render`], draws into any texture view of the output
/// format given at creation (a window surface, an offscreen export target, a test
/// texture). The HDR accumulation targets and the passes live inside.
pub struct DomeRenderer {
    formats: Formats,
    settings: DomeSettings,
    scene: Scene,
    /// What the passes share: view constants, colour table, range, caption.
    shared: Shared,
    /// The dome passes in order (`build.rs`, `dome_passes`).
    passes: Vec<Box<dyn DomePass>>,
    /// HDR targets: one for [`Self::render`], one per view for [`Self::render_shared`].
    hdr: Vec<HdrTarget>,
    /// What the passes' bind groups were made for (`None`: the targets changed since).
    bound: Option<BindKey>,
    particles: upload::Particles,
    framing: Framing,
    /// An extra rotation after `dome_from_world` (the 360° faces).
    view_rotation: Option<glam::Mat4>,
    /// A fixed view in place of the settings' camera ([`Self::set_fixed_view`]).
    fixed_view: Option<FixedView>,
    /// Where [`Self::read_column_range`] copies the range to.
    range_readback: wgpu::Buffer,
    /// [`Self::set_linear_output`].
    linear_output: bool,
}

impl DomeRenderer {
    /// The format of the views [`Self::render`] draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.formats.output
    }

    /// How the sprites of a frame of `size_px` are drawn with the current settings and
    /// particles, and why.
    pub fn sprites_in_use(&self, device: &wgpu::Device, size_px: [u32; 2]) -> SpritesInUse {
        let asked = self.settings.sprites;
        let software = splat::is_software(device);
        let Some(by) = splat::sums_by(asked, software) else {
            return SpritesInUse::new(SpritePath::Triangles, "asked for");
        };
        let path = match by {
            splat::SumsBy::Compute => SpritePath::Compute,
            splat::SumsBy::Cpu => SpritePath::Cpu,
        };
        let instances = self.particles.buffer.instances.as_ref();
        match splat::check(
            &device.limits(),
            size_px,
            splat::channels(&self.settings),
            instances.map_or(0, wgpu::Buffer::size),
        ) {
            Ok(()) if asked != SpritePath::Auto => SpritesInUse::new(path, "asked for"),
            Ok(()) if software => SpritesInUse::new(path, "auto: a software adapter"),
            Ok(()) => SpritesInUse::new(path, "auto: a GPU adapter"),
            Err(e) => SpritesInUse::new(
                SpritePath::Triangles,
                &format!("the fixed-point sums cannot be used for this frame: {e}"),
            ),
        }
    }

    /// The HDR accumulation format in use.
    pub fn hdr_format(&self) -> wgpu::TextureFormat {
        self.formats.hdr
    }

    /// Linear output (export's EXR frames): the tone map writes, in place of the
    /// display picture, the emission before the tone curve (or the column density's
    /// colour) in linear light and the column density Σ (mass per steradian, the
    /// cloud's mass 1) in alpha, with no dither and no caption. Needs a float output
    /// format (`Rgba16Float`, `Rgba32Float`).
    pub fn set_linear_output(&mut self, linear: bool) -> Result<(), RenderError> {
        use wgpu::TextureFormat as F;
        if linear && !matches!(self.formats.output, F::Rgba16Float | F::Rgba32Float) {
            return Err(RenderError::UnsupportedFormat(self.formats.output));
        }
        self.linear_output = linear;
        Ok(())
    }

    /// Turns the view by `rotation` after the settings' own transform (`None`: no turn).
    /// The cube faces of the 360° outputs use it (`render::panorama`).
    pub fn set_view_rotation(&mut self, rotation: Option<glam::Mat4>) {
        self.view_rotation = rotation;
    }

    /// Draws through a fixed view (`Some`) instead of the settings' camera: no follow,
    /// orbit, tilt or heading moves it, and the column-density range is taken over the
    /// whole frame rather than the framed cloud's cone. Several clouds placed in one
    /// sky (`render::explorer`) use it, so that one exposure covers all of them.
    pub fn set_fixed_view(&mut self, view: Option<FixedView>) {
        self.fixed_view = view;
    }

    /// The fixed view in use, if any.
    pub fn fixed_view(&self) -> Option<FixedView> {
        self.fixed_view
    }

    /// Several captions over every frame from the next [`Self::render`] on (at most
    /// [`crate::render::pass::caption::MAX_SIGNS`]; empty texts are left out), each its
    /// own sign, as [`Self::set_caption`] draws one. Checked first; nothing changes on
    /// error.
    pub fn set_captions(&mut self, captions: &[CaptionSpec]) -> Result<(), RenderError> {
        self.shared.caption.set_all(captions)
    }

    /// Where each current caption lies for the current settings, in the order given.
    pub fn caption_planes(&self) -> Vec<CaptionPlane> {
        self.shared.caption.planes(&self.settings)
    }

    /// The caption drawn over every frame from the next [`Self::render`] on (`None` or
    /// empty text: none), after the tone map, with alpha = opacity × `fade`
    /// (`render::caption`, docs/rendering.md). Checked first; nothing changes on error.
    /// The text is rasterised again only when it changes.
    pub fn set_caption(&mut self, caption: Option<&CaptionSpec>) -> Result<(), RenderError> {
        self.shared.caption.set(caption)
    }

    /// Where the current caption lies for the current settings (before a 360° face
    /// rotation), in the frame [`ViewGeometry::pixel_from_direction`] takes.
    pub fn caption_plane(&self) -> Option<CaptionPlane> {
        self.shared.caption.plane(&self.settings)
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
        if let Some(fixed) = &self.fixed_view {
            return ViewGeometry::fixed(&self.settings, fixed, size_px);
        }
        ViewGeometry::framed(
            &self.settings,
            &self.scene,
            self.framing.view_cloud.as_ref(),
            size_px,
        )
    }

    /// The cloud frame (centre, r90, disk axis) of the last upload.
    pub fn cloud_frame(&self) -> Option<CloudFrame> {
        self.framing.cloud
    }

    /// Live show: smooth the column-density range and the follow camera in time
    /// (`Some`, e.g. [`LiveSmoothing::default`], a 1 s time constant, measured between
    /// [`Self::render`] calls), or use each frame's own range and framing (`None`, the
    /// default: export and tests, deterministic).
    pub fn set_live_smoothing(&mut self, smoothing: Option<LiveSmoothing>) {
        self.framing.smoothing = smoothing;
        self.framing.last_render = None;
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
        encoder.copy_buffer_to_buffer(&self.shared.column_range, 0, &self.range_readback, 0, 16);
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
}
