//! One frame of the dome renderer: the HDR targets, the view constants, and the passes
//! phase by phase ([`DomeRenderer::render`], and [`DomeRenderer::render_shared`] for
//! the six faces of a 360° frame with one range).

use super::constants::Globals;
use super::{BindKey, DomeRenderer};
use crate::render::RenderError;
use crate::render::gpu::{Gpu, scoped};
use crate::render::pass::splat;
use crate::render::pass::{Bindings, Frame, HdrTarget, Phase, Prepare};
use crate::render::target::texture_2d;

impl DomeRenderer {
    /// Draws the uploaded particles with the current settings into `view`, a
    /// `size_px[0]` × `size_px[1]` texture view of [`Self::output_format`], and submits.
    ///
    /// This is the one render entry point: windows, previews, export and tests all use
    /// it (the 360° faces use [`Self::render_shared`], the same passes).
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        view: &wgpu::TextureView,
        size_px: [u32; 2],
    ) -> Result<(), RenderError> {
        let gpu = Gpu::new(device, queue);
        self.ensure_hdr(device, size_px, 1)?;
        let range_weight = self.begin_frame(queue);
        let globals = self.write_constants(&gpu, size_px, range_weight)?;
        self.prepare(&gpu, &globals, size_px);
        gpu.scoped(wgpu::ErrorFilter::Validation, || {
            let mut encoder = gpu.encoder("dome frame");
            for phase in [Phase::Accumulate, Phase::Resolve, Phase::Output] {
                self.record(&mut encoder, phase, 0, view, size_px);
            }
            gpu.submit(encoder);
            Ok(())
        })
    }

    /// Draws several views of the same particles that share one column-density range:
    /// each `(view, rotation)` is drawn as [`Self::render`] with
    /// [`Self::set_view_rotation`]`(rotation)` would, but the range comes from one
    /// histogram over all of them (the six faces of a 360° frame: one range, so the
    /// frame looks like the domemaster of the same moment, with no seams and no black
    /// face where a face misses the cloud). Every view is `size_px`. `finish_each` waits
    /// for each view's work before the next one's constants are written (wgpu's GL
    /// backend needs it). The view rotation is restored afterwards.
    pub fn render_shared(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        views: &[(&wgpu::TextureView, Option<glam::Mat4>)],
        size_px: [u32; 2],
        finish_each: bool,
    ) -> Result<(), RenderError> {
        let saved_rotation = self.view_rotation;
        let gpu = Gpu::new(device, queue);
        let result = self.render_shared_inner(&gpu, views, size_px, finish_each);
        self.view_rotation = saved_rotation;
        result
    }

    fn render_shared_inner(
        &mut self,
        gpu: &Gpu<'_>,
        views: &[(&wgpu::TextureView, Option<glam::Mat4>)],
        size_px: [u32; 2],
        finish_each: bool,
    ) -> Result<(), RenderError> {
        let Some(&(first_view, _)) = views.first() else {
            return Ok(());
        };
        self.ensure_hdr(gpu.device, size_px, views.len())?;
        let range_weight = self.begin_frame(gpu.queue);
        let submit = |encoder: wgpu::CommandEncoder| {
            gpu.submit(encoder);
            if finish_each {
                let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
            }
        };
        gpu.scoped(wgpu::ErrorFilter::Validation, || {
            // Accumulate every view (and, column density, one histogram over all).
            for (k, (view, rotation)) in views.iter().enumerate() {
                self.view_rotation = *rotation;
                let globals = self.write_constants(gpu, size_px, range_weight)?;
                self.prepare(gpu, &globals, size_px);
                let mut encoder = gpu.encoder("shared view: sprites");
                self.record(&mut encoder, Phase::Accumulate, k, view, size_px);
                submit(encoder);
            }
            // The range of all of them.
            let mut encoder = gpu.encoder("shared view: range");
            self.record(&mut encoder, Phase::Resolve, 0, first_view, size_px);
            submit(encoder);
            // Every view's output with that range (the caption per view).
            for (k, (view, rotation)) in views.iter().enumerate() {
                self.view_rotation = *rotation;
                self.write_constants(gpu, size_px, range_weight)?;
                let mut encoder = gpu.encoder("shared view: tone map");
                self.record(&mut encoder, Phase::Output, k, view, size_px);
                submit(encoder);
            }
            Ok(())
        })
    }

    /// Records every pass's work of `phase` for view `slot` (output `view`).
    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        phase: Phase,
        slot: usize,
        view: &wgpu::TextureView,
        size_px: [u32; 2],
    ) {
        let frame = Frame {
            settings: &self.settings,
            particles: &self.particles.buffer,
            slot,
            size_px,
            targets: &self.hdr,
            output: view,
        };
        for pass in &self.passes {
            pass.record(encoder, phase, &frame);
        }
    }

    /// The passes' CPU work for a view about to accumulate with `globals`.
    fn prepare(&mut self, gpu: &Gpu<'_>, globals: &Globals, size_px: [u32; 2]) {
        let p = Prepare {
            globals,
            instances: &self.particles.staging,
            particles: &self.particles.buffer,
            settings: &self.settings,
            size_px,
        };
        for pass in &mut self.passes {
            pass.prepare(gpu, &p);
        }
    }

    /// Starts a frame: the colour table, live smoothing's clock and framing. Returns
    /// the weight of this frame's column-density range (0 with the range frozen).
    fn begin_frame(&mut self, queue: &wgpu::Queue) -> f32 {
        self.shared.lut.write(queue, self.settings.colormap);
        // Live smoothing: the weight of this frame's range and framing, from the time
        // since the last render; without smoothing (export) this frame alone.
        let framing = &mut self.framing;
        let now = std::time::Instant::now();
        let weight = match (framing.smoothing, framing.last_render) {
            (Some(sm), Some(last)) => sm.weight((now - last).as_secs_f32()),
            _ => 1.0,
        };
        if framing.smoothing.is_some() {
            framing.last_render = Some(now);
        }
        framing.view_cloud = match (framing.view_cloud, framing.cloud) {
            (Some(v), Some(c)) if weight < 1.0 => {
                Some(crate::render::exposure::blend_frames(&v, &c, weight))
            }
            (_, c) => c,
        };
        if self.settings.freeze_range {
            0.0
        } else {
            weight
        }
    }

    /// Writes the view constants and the caption's for the current settings and view
    /// rotation, and binds the passes anew over changed targets or caption texture.
    /// Returns the constants.
    fn write_constants(
        &mut self,
        gpu: &Gpu<'_>,
        size_px: [u32; 2],
        range_weight: f32,
    ) -> Result<Globals, RenderError> {
        let globals = self.globals(size_px, range_weight)?;
        self.shared.constants.write(gpu.queue, &globals);
        self.shared
            .caption
            .prepare(gpu.device, gpu.queue, &self.settings, self.view_rotation);
        let key = BindKey {
            caption: self.shared.caption.generation(),
            particles: self.particles.buffer.generation,
            sprites: self.settings.sprites,
            splat_channels: splat::channels(&self.settings),
        };
        if self.bound != Some(key) {
            let bindings = Bindings {
                shared: &self.shared,
                targets: &self.hdr,
                particles: &self.particles.buffer,
                settings: &self.settings,
            };
            for pass in &mut self.passes {
                pass.bind(gpu, &bindings)?;
            }
            self.bound = Some(key);
        }
        Ok(globals)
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
            let texture = scoped(device, wgpu::ErrorFilter::OutOfMemory, || {
                Ok(texture_2d(
                    device,
                    "hdr accumulation",
                    size_px,
                    self.formats.hdr,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                ))
            })?;
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            self.hdr.push(HdrTarget { size_px, view });
        }
        self.bound = None;
        Ok(())
    }
}
