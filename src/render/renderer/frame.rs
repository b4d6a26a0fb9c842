//! One frame of the dome renderer, pass by pass: the constants, the sprites into the HDR
//! target, the column-density histogram and range, and the tone map into the output
//! view ([`DomeRenderer::render`], and [`DomeRenderer::render_shared`] for the six
//! faces of a 360° frame with one range).

use super::{DomeRenderer, HISTOGRAM_SIDE, check_gpu};
use crate::render::RenderError;
use crate::render::binding;
use crate::render::caption::CaptionView;
use crate::render::particles::INSTANCE_STRIDE;
use crate::render::settings::Look;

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
        self.ensure_hdr(device, size_px, 1)?;
        let range_weight = self.begin_frame(queue);
        self.write_constants(device, queue, size_px, range_weight)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("dome frame"),
        });
        self.encode_sprites(&mut encoder, 0);
        if self.settings.look == Look::ColumnDensity {
            self.encode_histogram(&mut encoder, 0, size_px, true);
            self.encode_range(&mut encoder);
        }
        self.encode_tonemap(&mut encoder, 0, view);
        queue.submit([encoder.finish()]);
        check_gpu(scope)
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
        let result = self.render_shared_inner(device, queue, views, size_px, finish_each);
        self.view_rotation = saved_rotation;
        result
    }

    fn render_shared_inner(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        views: &[(&wgpu::TextureView, Option<glam::Mat4>)],
        size_px: [u32; 2],
        finish_each: bool,
    ) -> Result<(), RenderError> {
        self.ensure_hdr(device, size_px, views.len())?;
        let range_weight = self.begin_frame(queue);
        let column = self.settings.look == Look::ColumnDensity;
        let finish = || {
            if finish_each {
                let _ = device.poll(wgpu::PollType::wait_indefinitely());
            }
        };
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // Accumulate every view, and (column density) one histogram over all of them.
        for (k, (_, rotation)) in views.iter().enumerate() {
            self.view_rotation = *rotation;
            self.write_constants(device, queue, size_px, range_weight)?;
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("shared view: sprites"),
            });
            self.encode_sprites(&mut encoder, k);
            if column {
                self.encode_histogram(&mut encoder, k, size_px, k == 0);
            }
            queue.submit([encoder.finish()]);
            finish();
        }
        if column {
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("shared view: range"),
            });
            self.encode_range(&mut encoder);
            queue.submit([encoder.finish()]);
            finish();
        }
        // Tone-map every view with that range (the caption per view).
        for (k, (view, rotation)) in views.iter().enumerate() {
            self.view_rotation = *rotation;
            self.write_constants(device, queue, size_px, range_weight)?;
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("shared view: tone map"),
            });
            self.encode_tonemap(&mut encoder, k, view);
            queue.submit([encoder.finish()]);
            finish();
        }
        check_gpu(scope)
    }

    /// Starts a frame: the colour table, live smoothing's clock and framing. Returns
    /// the weight of this frame's column-density range (0 with the range frozen).
    fn begin_frame(&mut self, queue: &wgpu::Queue) -> f32 {
        self.write_lut(queue);
        // Live smoothing: the weight of this frame's range and framing, from the time
        // since the last render; without smoothing (export) this frame alone.
        let now = std::time::Instant::now();
        let weight = match (self.smoothing, self.last_render) {
            (Some(sm), Some(last)) => sm.weight((now - last).as_secs_f32()),
            _ => 1.0,
        };
        if self.smoothing.is_some() {
            self.last_render = Some(now);
        }
        self.view_cloud = match (self.view_cloud, self.cloud) {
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

    /// Writes the pass constants and the caption's for the current settings and view
    /// rotation, and rebinds a changed caption texture.
    fn write_constants(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        size_px: [u32; 2],
        range_weight: f32,
    ) -> Result<(), RenderError> {
        let globals = self.globals(size_px, range_weight)?;
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        self.caption.prepare(
            device,
            queue,
            &CaptionView {
                settings: &self.settings,
                view_rotation: self.view_rotation,
            },
        );
        let generation = self.caption.generation();
        for k in 0..self.hdr.len() {
            if self.hdr[k].caption_generation != generation {
                let bind_group = self.tonemap_bind_group(device, &self.hdr[k].view);
                self.hdr[k].bind_group = bind_group;
                self.hdr[k].caption_generation = generation;
            }
        }
        Ok(())
    }

    /// The sprite pass into HDR target `slot`.
    fn encode_sprites(&self, encoder: &mut wgpu::CommandEncoder, slot: usize) {
        let hdr = &self.hdr[slot];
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

    /// Adds HDR target `slot`'s sample to the column-density histogram (cleared first
    /// when `clear`).
    fn encode_histogram(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: usize,
        size_px: [u32; 2],
        clear: bool,
    ) {
        if clear {
            encoder.clear_buffer(&self.histogram, 0, None);
        }
        let stride = (size_px[0].min(size_px[1]) / HISTOGRAM_SIDE).max(1);
        let (gx, gy) = (
            size_px[0].div_ceil(stride).div_ceil(16),
            size_px[1].div_ceil(stride).div_ceil(16),
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("column-density histogram"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.hdr[slot].exposure_bind_group, &[]);
        pass.set_pipeline(&self.exposure_pipeline);
        pass.dispatch_workgroups(gx, gy, 1);
    }

    /// The column-density range from the histogram (blended into the last one by the
    /// frame's range weight).
    fn encode_range(&self, encoder: &mut wgpu::CommandEncoder) {
        let Some(hdr) = self.hdr.first() else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("column-density range"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &hdr.exposure_bind_group, &[]);
        pass.set_pipeline(&self.range_pipeline);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// The tone map of HDR target `slot` into `view`.
    fn encode_tonemap(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: usize,
        view: &wgpu::TextureView,
    ) {
        let mut pass = binding::clear_pass(encoder, "tonemap", view);
        pass.set_pipeline(&self.tonemap_pipeline);
        pass.set_bind_group(0, &self.hdr[slot].bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
