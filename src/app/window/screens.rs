//! The GPU side of the show ([`Screens`]): the device, the dome image and the two
//! windows that show it, the dome output ([`DomeWindow`]) and the operator console
//! with its egui layer ([`ConsoleWindow`]). Empty until winit resumes the application,
//! emptied in order when it exits.

use std::sync::Arc;

use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::{Fullscreen, Window, WindowId};

use super::super::console_layer::EguiLayer;
use super::super::dome_view::DomeView;
use super::super::gpu::{Blitter, DomeImage};
use super::super::playback::DisplayPlayback;
use super::super::surface::{Gpu, WindowSurface, adapter_summary, open_for_window};
use super::super::{AppError, ShowOptions};
use crate::render::gpu::GpuErrorLog;
use crate::ui::{Console, FrameStats, WindowState};

/// The dome output window (absent in single-window mode and after the operator closed
/// it) and whether the dome output is fullscreen (the single window's, in
/// single-window mode).
#[derive(Default)]
struct DomeWindow {
    surface: Option<WindowSurface>,
    fullscreen: bool,
}

/// The console window (or the single window) and the egui layer drawn into it.
#[derive(Default)]
struct ConsoleWindow {
    surface: Option<WindowSurface>,
    egui: Option<EguiLayer>,
}

/// Which of the show's windows an event is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Which {
    /// The console window (or the single window).
    Console,
    /// The dome output window.
    Dome,
    /// A window already closed.
    Other,
}

/// Device, dome image, windows and the console's egui layer.
#[derive(Default)]
pub(super) struct Screens {
    gpu: Option<Gpu>,
    /// The show device's uncaptured GPU errors (counted; shown in the console).
    gpu_errors: Option<Arc<GpuErrorLog>>,
    /// The dome image: renderer, particle upload, when to redraw.
    view: Option<DomeView>,
    /// Copies the dome image onto a window surface.
    blitter: Option<Blitter>,
    dome: DomeWindow,
    console: ConsoleWindow,
}

fn window_error(context: &'static str) -> impl FnOnce(winit::error::OsError) -> AppError {
    move |e| AppError::Window {
        context,
        source: Box::new(e),
    }
}

impl Screens {
    /// Whether the GPU side is up (winit resumed the application once).
    pub(super) fn started(&self) -> bool {
        self.gpu.is_some()
    }

    /// Opens the console window (the single window in single-window mode), the device
    /// on its surface, the dome image and the dome window. The adapter line goes to
    /// stderr first, then `warnings`; the console learns the adapter and the monitors.
    pub(super) fn start(
        &mut self,
        event_loop: &ActiveEventLoop,
        options: &ShowOptions,
        console: &mut Console,
        frame: &mut FrameStats,
        warnings: Vec<String>,
    ) -> Result<(), AppError> {
        let single = options.single_window;
        let [cw, ch] = if single {
            options.dome_size_px
        } else {
            options.console_size_px
        };
        let console_window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title(if single {
                            "Virtual Planetarium"
                        } else {
                            "Virtual Planetarium — operator console"
                        })
                        .with_inner_size(PhysicalSize::new(cw, ch)),
                )
                .map_err(window_error("opening the console window"))?,
        );
        let (gpu, surface, gpu_errors) = open_for_window(event_loop, console_window.clone())?;
        self.gpu_errors = Some(gpu_errors);
        let adapter = adapter_summary(&gpu);
        eprintln!("vplanet show: adapter {}", adapter.name);
        for w in warnings {
            eprintln!("warning: {w}");
        }
        console.on_adapter(adapter.software);
        frame.adapter = adapter.name;
        frame.software = adapter.software;
        frame.monitors = monitor_names(event_loop);
        let console_surface =
            WindowSurface::with_surface(&gpu, console_window.clone(), surface, false)?;
        let format = console_surface.config.format;
        self.console.egui = Some(EguiLayer::new(&gpu, &console_window, format));
        self.view = Some(DomeView::new(
            &gpu,
            console.settings().dome.clone(),
            &options.output,
        )?);
        self.blitter = Some(Blitter::new(&gpu.device));
        self.gpu = Some(gpu);
        self.console.surface = Some(console_surface);
        if !single {
            self.open_dome_window(event_loop, options, console, frame)?;
        }
        Ok(())
    }

    /// The orderly end of the GPU side, run from winit's `exiting` while the event
    /// loop and its display connection still exist: every GPU resource, then the
    /// surfaces with their windows, and last the device, adapter and instance (the
    /// context waits for the device first). Nothing GPU-side is left to the process's
    /// exit handlers.
    pub(super) fn release(&mut self) {
        drop(self.console.egui.take());
        drop(self.view.take());
        drop(self.blitter.take());
        drop(self.dome.surface.take());
        drop(self.console.surface.take());
        drop(self.gpu.take());
    }

    /// The GPU errors counted so far and the last one's message.
    pub(super) fn gpu_errors(&self) -> (u64, Option<String>) {
        let log = self.gpu_errors.as_ref();
        (log.map_or(0, |l| l.count()), log.and_then(|l| l.last()))
    }

    /// Hands the console the GPU error count of frame `frame_index`.
    pub(super) fn record_gpu_errors(&self, frame: &mut FrameStats, frame_index: u64) {
        if let Some(log) = &self.gpu_errors {
            super::super::gpu::record_gpu_errors(log, frame, frame_index);
        }
    }

    /// Testing (`--debug-gpu-error-at-frame`): one deliberate validation error.
    pub(super) fn provoke_validation_error(&self) {
        if let Some(gpu) = &self.gpu {
            crate::render::gpu::provoke_validation_error(&gpu.device);
        }
    }

    /// Which window `id` is.
    pub(super) fn which(&self, id: WindowId) -> Which {
        let is = |s: &Option<WindowSurface>| s.as_ref().is_some_and(|w| w.window.id() == id);
        if is(&self.console.surface) {
            Which::Console
        } else if is(&self.dome.surface) {
            Which::Dome
        } else {
            Which::Other
        }
    }

    /// Hands a console window event to egui.
    pub(super) fn console_event(&mut self, event: &winit::event::WindowEvent) {
        if let (Some(egui), Some(w)) = (&mut self.console.egui, &self.console.surface) {
            egui.on_window_event(&w.window, event);
        }
    }

    /// Resizes the surface of window `which`.
    pub(super) fn resize(&mut self, which: Which, size: PhysicalSize<u32>) {
        let Some(gpu) = &self.gpu else { return };
        let surface = match which {
            Which::Console => self.console.surface.as_mut(),
            Which::Dome => self.dome.surface.as_mut(),
            Which::Other => None,
        };
        if let Some(w) = surface {
            w.resize(gpu, size);
        }
    }

    /// Asks for the console window's next frame.
    pub(super) fn request_redraw(&self) {
        if let Some(w) = &self.console.surface {
            w.window.request_redraw();
        }
    }

    /// The operator closed the dome window: not fatal, the console can reopen it.
    pub(super) fn close_dome_window(&mut self, frame: &mut FrameStats) {
        self.dome = DomeWindow::default();
        frame.dome_open = false;
    }

    /// Whether the dome window is open.
    pub(super) fn dome_window_open(&self) -> bool {
        self.dome.surface.is_some()
    }

    /// Where the dome goes fullscreen: the chosen monitor; without a choice the last
    /// monitor when there are several (the console stays on the first), else none (a
    /// single screen stays windowed).
    fn dome_fullscreen_target(
        event_loop: &ActiveEventLoop,
        console: &Console,
    ) -> Option<Fullscreen> {
        let monitors: Vec<_> = event_loop.available_monitors().collect();
        let chosen = match console.settings().console.dome_monitor {
            Some(i) => monitors.get(i).cloned(),
            None if monitors.len() > 1 => monitors.last().cloned(),
            None => None,
        };
        chosen.map(|m| Fullscreen::Borderless(Some(m)))
    }

    /// Opens the dome window, fullscreen on the dome monitor unless `--windowed`.
    pub(super) fn open_dome_window(
        &mut self,
        event_loop: &ActiveEventLoop,
        options: &ShowOptions,
        console: &Console,
        frame: &mut FrameStats,
    ) -> Result<(), AppError> {
        let [w, h] = options.dome_size_px;
        let attrs = Window::default_attributes()
            .with_title("Virtual Planetarium — dome")
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(window_error("opening the dome window"))?,
        );
        window.set_cursor_visible(false);
        if !options.windowed
            && let Some(fs) = Self::dome_fullscreen_target(event_loop, console)
        {
            window.set_fullscreen(Some(fs));
            self.dome.fullscreen = true;
        }
        let Some(gpu) = &self.gpu else {
            return Err(AppError::Window {
                context: "opening the dome window",
                source: "GPU not ready".into(),
            });
        };
        self.dome.surface = Some(WindowSurface::new(gpu, window, true)?);
        frame.dome_open = true;
        Ok(())
    }

    /// Toggles the dome output (the single window in single-window mode) between
    /// fullscreen and windowed.
    pub(super) fn toggle_fullscreen(
        &mut self,
        event_loop: &ActiveEventLoop,
        single_window: bool,
        console: &Console,
    ) {
        let surface = if single_window {
            &self.console.surface
        } else {
            &self.dome.surface
        };
        let Some(w) = surface.as_ref().map(|w| w.window.clone()) else {
            return;
        };
        if self.dome.fullscreen {
            w.set_fullscreen(None);
            self.dome.fullscreen = false;
        } else {
            let target = Self::dome_fullscreen_target(event_loop, console)
                .unwrap_or(Fullscreen::Borderless(None));
            w.set_fullscreen(Some(target));
            self.dome.fullscreen = true;
        }
    }

    /// Puts the dome window fullscreen on the console's dome monitor (`None`: windowed).
    pub(super) fn set_dome_monitor(
        &mut self,
        event_loop: &ActiveEventLoop,
        monitor: Option<usize>,
        console: &Console,
    ) {
        let Some(d) = &self.dome.surface else { return };
        match monitor {
            None => {
                d.window.set_fullscreen(None);
                self.dome.fullscreen = false;
            }
            Some(_) => {
                if let Some(fs) = Self::dome_fullscreen_target(event_loop, console) {
                    d.window.set_fullscreen(Some(fs));
                    self.dome.fullscreen = true;
                }
            }
        }
    }

    /// The rendered-particle budget changed: the next frame uploads again.
    pub(super) fn invalidate_upload(&mut self) {
        if let Some(v) = &mut self.view {
            v.invalidate_upload();
        }
    }

    /// Size of the dome image: the dome window's (or the single window's) surface.
    fn dome_target_size(&self, options: &ShowOptions) -> [u32; 2] {
        if options.single_window {
            return self
                .console
                .surface
                .as_ref()
                .map_or(options.dome_size_px, |w| w.size_px());
        }
        let image = self.view.as_ref().and_then(|v| v.image());
        match &self.dome.surface {
            Some(d) => d.size_px(),
            None => image.map_or(options.dome_size_px, |i| i.size_px),
        }
    }

    /// Renders the dome image (when anything changed) and registers a new image with
    /// egui as the console's preview. Returns whether it drew.
    pub(super) fn render_dome(
        &mut self,
        options: &ShowOptions,
        console: &mut Console,
        playback: &DisplayPlayback,
        state: &mut WindowState,
    ) -> Result<bool, AppError> {
        let size = self.dome_target_size(options);
        let (Some(gpu), Some(view)) = (&self.gpu, &mut self.view) else {
            return Ok(false);
        };
        // The operator's settings (a show writes into them), dimmed by Blackout.
        let settings = console.dome_to_render();
        // The current show frame's caption; the renderer multiplies its
        // opacity by `settings.fade`, so Blackout hides it too.
        let caption = console
            .show_frame()
            .and_then(|f| f.caption.as_ref().map(|c| c.spec()));
        let r = view.render(gpu, size, settings, caption, playback)?;
        if let Some(w) = r.warning {
            // The renderer kept the last valid settings; say what was wrong.
            console.notify(w);
        }
        if let Some(n) = r.uploaded {
            state.frame.drawn_particles = n;
        }
        if r.new_image
            && let Some(image) = view.image()
        {
            state.frame.dome_size_px = image.size_px;
            if let Some(egui) = &mut self.console.egui {
                egui.set_preview(gpu, image, &mut state.preview);
            }
        }
        Ok(r.drew)
    }

    /// The device and the dome image, once both exist (the web remote's preview).
    pub(super) fn dome_image(&self) -> Option<(&Gpu, &DomeImage)> {
        let image = self.view.as_ref().and_then(|v| v.image())?;
        Some((self.gpu.as_ref()?, image))
    }

    /// Blits the dome image onto the dome window and presents it.
    pub(super) fn present_dome_window(&mut self) {
        let image = self.view.as_ref().and_then(|v| v.image());
        if let (Some(gpu), Some(dome), Some(image), Some(blitter)) =
            (&self.gpu, &mut self.dome.surface, image, &mut self.blitter)
            && let Some(frame) = dome.acquire(gpu)
        {
            let view = frame
                .texture
                .create_view(&wgpu::TextureViewDescriptor::default());
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("dome window"),
                });
            blitter.blit(&gpu.device, &mut encoder, image, &view, dome.config.format);
            gpu.queue.submit([encoder.finish()]);
            dome.window.pre_present_notify();
            gpu.queue.present(frame);
        }
    }

    /// Draws the console into its window (and, with `screenshot`, saves the console
    /// and dome screenshots).
    pub(super) fn draw_console(
        &mut self,
        options: &ShowOptions,
        console: &mut Console,
        screenshot: bool,
    ) -> Result<(), AppError> {
        let (Some(gpu), Some(win), Some(egui)) =
            (&self.gpu, &mut self.console.surface, &mut self.console.egui)
        else {
            return Ok(());
        };
        let image = self.view.as_ref().and_then(|v| v.image());
        let under = match (options.single_window, self.blitter.as_mut(), image) {
            (true, Some(b), Some(image)) => Some((b, image)),
            _ => None,
        };
        let dir = options.screenshot_dir.as_deref().filter(|_| screenshot);
        egui.draw(gpu, win, |ui| console.ui(ui), under, dir, image)
    }
}

/// The monitors' names and sizes (for the dome monitor picker).
fn monitor_names(event_loop: &ActiveEventLoop) -> Vec<String> {
    event_loop
        .available_monitors()
        .enumerate()
        .map(|(i, m)| {
            let s = m.size();
            format!(
                "{} {}×{}",
                m.name().unwrap_or_else(|| format!("monitor {i}")),
                s.width,
                s.height
            )
        })
        .collect()
}
