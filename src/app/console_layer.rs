//! The console window's egui layer: input from winit, one UI pass of the
//! console per frame, painting onto the window surface (over the dome image in
//! single-window mode), the dome preview texture, and the console screenshot.

use std::path::Path;

use winit::event::WindowEvent;
use winit::window::Window;

use super::AppError;
use super::gpu::{Blitter, DomeImage};
use super::surface::{Gpu, WindowSurface};
use crate::render::OffscreenTarget;

/// Background of the console where no panel is.
const CONSOLE_BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.02,
    g: 0.02,
    b: 0.025,
    a: 1.0,
};

/// egui state, context and renderer of the console window.
pub struct EguiLayer {
    ctx: egui::Context,
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
    format: wgpu::TextureFormat,
}

impl EguiLayer {
    /// The layer of the console window `window`, painting in `format` (dark theme).
    pub fn new(gpu: &Gpu, window: &Window, format: wgpu::TextureFormat) -> Self {
        let ctx = egui::Context::default();
        ctx.set_visuals(egui::Visuals::dark());
        let state = egui_winit::State::new(
            ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let renderer = egui_wgpu::Renderer::new(&gpu.device, format, Default::default());
        Self {
            ctx,
            state,
            renderer,
            format,
        }
    }

    /// Passes a window event to egui.
    pub fn on_window_event(&mut self, window: &Window, event: &WindowEvent) {
        let _ = self.state.on_window_event(window, event);
    }

    /// Whether a text field of the console has the keyboard (its keys are then not
    /// the window's shortcuts).
    pub fn wants_keyboard_input(&self) -> bool {
        self.ctx.egui_wants_keyboard_input()
    }

    /// Registers `image` as the console's preview texture (or points the registered
    /// one at the new image).
    pub fn set_preview(
        &mut self,
        gpu: &Gpu,
        image: &DomeImage,
        preview: &mut Option<egui::TextureId>,
    ) {
        let filter = wgpu::FilterMode::Linear;
        match *preview {
            Some(id) => self.renderer.update_egui_texture_from_wgpu_texture(
                &gpu.device,
                &image.view,
                filter,
                id,
            ),
            None => {
                *preview = Some(self.renderer.register_native_texture(
                    &gpu.device,
                    &image.view,
                    filter,
                ))
            }
        }
    }

    /// Runs a console's UI (`console`: the show's [`crate::ui::Console::ui`], the
    /// explorer's) for one frame and paints it onto `win`; in single-window
    /// mode (`under`) over the dome image. With `screenshot_dir`, the same paint jobs
    /// also go into an offscreen target saved as `console.png`, with `dome.png`.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        win: &mut WindowSurface,
        mut console: impl FnMut(&mut egui::Ui),
        mut under: Option<(&mut Blitter, &DomeImage)>,
        screenshot_dir: Option<&Path>,
        dome_image: Option<&DomeImage>,
    ) -> Result<(), AppError> {
        let raw = self.state.take_egui_input(&win.window);
        let out = self.ctx.run_ui(raw, |ui| console(ui));
        self.state
            .handle_platform_output(&win.window, out.platform_output);
        let jobs = self.ctx.tessellate(out.shapes, out.pixels_per_point);
        let mut delta = out.textures_delta;
        for (id, deltas) in delta.set.drain() {
            for d in &deltas {
                self.renderer.update_texture(&gpu.device, &gpu.queue, id, d);
            }
        }
        let size = win.size_px();
        let descriptor = egui_wgpu::ScreenDescriptor {
            size_in_pixels: size,
            pixels_per_point: out.pixels_per_point,
        };
        let format = self.format;
        let renderer = &mut self.renderer;
        let mut paint = |view: &wgpu::TextureView| {
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("console"),
                });
            let cmds =
                renderer.update_buffers(&gpu.device, &gpu.queue, &mut encoder, &jobs, &descriptor);
            let load = match under.as_mut() {
                Some((blitter, image)) => {
                    blitter.blit(&gpu.device, &mut encoder, image, view, format);
                    wgpu::LoadOp::Load
                }
                None => wgpu::LoadOp::Clear(CONSOLE_BACKGROUND),
            };
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("console egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            renderer.render(&mut pass.forget_lifetime(), &jobs, &descriptor);
            gpu.queue.submit(cmds.into_iter().chain([encoder.finish()]));
        };
        if let Some(frame) = win.acquire(gpu) {
            let view = frame
                .texture
                .create_view(&wgpu::TextureViewDescriptor::default());
            paint(&view);
            win.window.pre_present_notify();
            gpu.queue.present(frame);
        }
        let result = match screenshot_dir {
            // The console's own image: the same paint jobs into an offscreen target.
            Some(dir) => OffscreenTarget::new(&gpu.device, size, format)
                .map_err(AppError::from)
                .and_then(|target| {
                    paint(target.view());
                    super::screenshot::save(gpu, dir, &target, dome_image)
                }),
            None => Ok(()),
        };
        for id in delta.free.drain() {
            self.renderer.free_texture(&id);
        }
        result
    }
}
