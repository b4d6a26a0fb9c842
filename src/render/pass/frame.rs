//! What the dome passes are given: the phases of a frame, the resources they share
//! (the view constants, the colour table, the column-density range, the caption), the
//! HDR targets and the uploaded particles.

use crate::render::RenderError;
use crate::render::colormap::{LUT_SIZE, lut_rgba8};
use crate::render::gpu::Gpu;
use crate::render::gpu::layout::linear_clamp_sampler;
use crate::render::gpu::uniforms::UniformBuffer;
use crate::render::particles::Instance;
use crate::render::pass::caption::CaptionLayer;
use crate::render::renderer::constants::Globals;
use crate::render::settings::{Colormap, DomeSettings};

/// When in a frame a dome pass records its work. One view: accumulate, resolve, output.
/// Several views sharing one range (the six faces of a 360° frame): every view's
/// accumulation, then the resolve once, then every view's output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Into this view's HDR target, or read from it before the range is known (the
    /// sprites; the histogram).
    Accumulate,
    /// Once per frame, after every view has accumulated (the column-density range).
    Resolve,
    /// From this view's HDR target into its output view (the tone map).
    Output,
}

/// The formats a dome pass is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Formats {
    /// The HDR accumulation targets'.
    pub hdr: wgpu::TextureFormat,
    /// The output views'.
    pub output: wgpu::TextureFormat,
}

/// One view being drawn, as a dome pass sees it.
pub struct Frame<'a> {
    /// The settings of the frame.
    pub settings: &'a DomeSettings,
    /// The particles uploaded.
    pub particles: &'a ParticleBuffer,
    /// Which HDR target (and view) this is: 0 for a single view; the [`Phase::Resolve`]
    /// of several views gets 0.
    pub slot: usize,
    /// Every target's size, pixels.
    pub size_px: [u32; 2],
    /// The HDR targets (at least `slot + 1`).
    pub targets: &'a [HdrTarget],
    /// The view's output (of [`Formats::output`]).
    pub output: &'a wgpu::TextureView,
}

/// What a dome pass binds: the shared resources, every HDR target, the particles, and
/// the settings the bindings depend on.
pub struct Bindings<'a> {
    /// The shared resources.
    pub shared: &'a Shared,
    /// The HDR targets (all of one size).
    pub targets: &'a [HdrTarget],
    /// The particles uploaded.
    pub particles: &'a ParticleBuffer,
    /// The settings of the frames to come.
    pub settings: &'a DomeSettings,
}

/// What a dome pass may use for CPU work before a view's commands
/// ([`DomePass::prepare`]).
pub struct Prepare<'a> {
    /// The view's constants, as written for the shaders.
    pub globals: &'a Globals,
    /// The particles as packed for the GPU (at least `particles.count`).
    pub(crate) instances: &'a [Instance],
    /// The particles uploaded.
    pub particles: &'a ParticleBuffer,
    /// The frame's settings.
    pub settings: &'a DomeSettings,
    /// The view's size, pixels.
    pub size_px: [u32; 2],
}

/// A pass of the dome renderer's list (`renderer/build.rs`). `Send`: the exporter
/// renders on its own thread.
pub trait DomePass: Send {
    /// Makes the bind groups (and any buffers sized by them) over `bindings`: called
    /// when the targets are made anew, when the caption's texture or the particle
    /// buffer changes, and when the settings change what the sprites need.
    fn bind(&mut self, gpu: &Gpu<'_>, bindings: &Bindings<'_>) -> Result<(), RenderError>;

    /// CPU work for a view about to accumulate, queued before its commands (default:
    /// none).
    fn prepare(&mut self, _gpu: &Gpu<'_>, _p: &Prepare<'_>) {}

    /// Records this pass's work of `phase` for `frame` (nothing in phases it has no part
    /// in).
    fn record(&self, encoder: &mut wgpu::CommandEncoder, phase: Phase, frame: &Frame<'_>);
}

/// An HDR accumulation target (its view keeps the texture alive).
pub struct HdrTarget {
    /// Size, pixels.
    pub size_px: [u32; 2],
    /// The view every pass binds.
    pub view: wgpu::TextureView,
}

/// The particles as sprite instances on the GPU.
#[derive(Default)]
pub struct ParticleBuffer {
    /// Instance buffer (at least `count` instances; `None` before the first upload): a
    /// vertex buffer for the triangles, a storage buffer for the compute splat.
    pub instances: Option<wgpu::Buffer>,
    /// Instances uploaded.
    pub count: u32,
    /// Counts the instance buffers made (the bind groups follow it).
    pub generation: u64,
}

/// The colour table (a 1-D texture of [`LUT_SIZE`] texels) and its sampler.
pub struct ColormapLut {
    texture: wgpu::Texture,
    /// The table's view.
    pub view: wgpu::TextureView,
    /// Bilinear, clamped.
    pub sampler: wgpu::Sampler,
    colormap: Option<Colormap>,
}

impl ColormapLut {
    /// An empty table (written by the first [`Self::write`]).
    pub fn new(device: &wgpu::Device) -> Self {
        let texture = crate::render::target::texture_2d(
            device,
            "colormap lut",
            [LUT_SIZE, 1],
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        );
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            texture,
            view,
            sampler: linear_clamp_sampler(device, "colormap sampler"),
            colormap: None,
        }
    }

    /// Writes the table of `map` unless it holds it already.
    pub fn write(&mut self, queue: &wgpu::Queue, map: Colormap) {
        if self.colormap == Some(map) {
            return;
        }
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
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
        self.colormap = Some(map);
    }
}

/// What the dome passes share.
pub struct Shared {
    /// The view's constants ([`Globals`]: projection, sprites, tone, exposure), written
    /// before each view's passes.
    pub constants: UniformBuffer<Globals>,
    /// The colour table.
    pub lut: ColormapLut,
    /// The column-density range, `[lo, hi, valid, lit samples]` as f32: written by the
    /// exposure pass, read by the tone map (and read back by
    /// [`crate::render::DomeRenderer::read_column_range`]).
    pub column_range: wgpu::Buffer,
    /// The caption, composited by the tone map.
    pub caption: CaptionLayer,
}

impl Shared {
    /// The shared resources, the colour table empty, no caption.
    pub fn new(gpu: &Gpu<'_>) -> Result<Self, RenderError> {
        let device = gpu.device;
        let column_range = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density range"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            constants: UniformBuffer::new(device, "dome globals"),
            lut: ColormapLut::new(device),
            column_range,
            caption: CaptionLayer::new(device, gpu.queue),
        })
    }
}
