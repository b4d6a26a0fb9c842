//! The winit application: the dome output window, the operator console window (or one
//! window with both), and the frame loop that ties the simulation, the renderer and
//! egui together on the main thread.
//!
//! One frame: drain simulation events → take the newest published state (never waits)
//! → advance the display clock → interpolate positions → upload and render the dome
//! image once ([`super::dome_view`]) → blit it onto the dome window → hand the console
//! its state and draw it (its preview shows the same image) → carry out the console's
//! intents ([`WindowAction`]) → present.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Fullscreen, Window, WindowId};

use super::console_layer::EguiLayer;
use super::dome_view::DomeView;
use super::export_job::{ExportJob, ExportStart};
use super::frame_log::{FrameLog, FrameRow, smooth_frame_times};
use super::gpu::Blitter;
use super::live_show::ShowHook;
use super::playback::Playback;
use super::sim_thread::SimHandle;
use super::startup::{load_settings, spawn_source};
use super::surface::{Gpu, WindowSurface, adapter_summary, open_for_window};
use super::window_keys::key_action;
use super::{AppError, ShowOptions};
use crate::protocol::{ShowSettings, SimCommand};
use crate::ui::{Console, ExportFrom, ExportRequest, ExportStatus, WindowAction, WindowState};

/// Settings are saved at most this often (and on exit).
const SAVE_EVERY: Duration = Duration::from_secs(10);

/// The console's export, run by the window.
#[derive(Default)]
struct Export {
    job: Option<ExportJob>,
    status: ExportStatus,
}

struct Show {
    options: ShowOptions,
    settings_path: Option<PathBuf>,
    gpu: Option<Gpu>,
    /// The show device's uncaptured GPU errors (counted; shown in the console).
    gpu_errors: Option<Arc<crate::render::gpu::GpuErrorLog>>,
    /// Warnings of the start (settings file), printed after the adapter line.
    startup_warnings: Vec<String>,
    dome: Option<WindowSurface>,
    console_window: Option<WindowSurface>,
    egui: Option<EguiLayer>,
    view: Option<DomeView>,
    blitter: Option<Blitter>,
    sim: SimHandle,
    console: Console,
    /// What the console is shown of the window layer.
    window_state: WindowState,
    export: Export,
    playback: Playback,
    last_frame: Instant,
    frame_index: u64,
    shown_frames: u64,
    frame_log: Option<FrameLog>,
    last_save: Instant,
    saved: ShowSettings,
    dome_fullscreen: bool,
    error: Option<AppError>,
    done: bool,
    /// Set by SIGINT/SIGTERM/SIGHUP (see [`super::signals`]).
    quit_signal: Arc<std::sync::atomic::AtomicBool>,
    /// `--osc`: the listener, drained every frame ([`super::remote`]).
    osc: Option<crate::osc::OscLink>,
    /// `--show`: the live show's log and exit time ([`super::live_show`]).
    show_hook: Option<ShowHook>,
    /// The show time reached `--exit-after-show-s`.
    show_done: bool,
}

/// Runs the show's event loop (called by [`super::run`] once a display is known).
pub fn run(mut options: ShowOptions) -> Result<(), AppError> {
    let live_show = options.show.take();
    let event_loop = EventLoop::new().map_err(|e| AppError::NoDisplay {
        reason: e.to_string(),
        export_args: options.export_hint(),
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let quit_signal = super::signals::quit_flag()?;

    let (settings_path, settings, messages) = load_settings(&options);
    let osc = options.osc.map(super::remote::start).transpose()?;
    let sim = spawn_source(&options, &settings)?;
    let mut console = Console::new(
        settings.clone(),
        sim.control.clone_sender(),
        options.preset.clone(),
    )
    .for_show(options.single_window, options.snapshots.is_some());
    // Said on stderr after the adapter line (the show's first), and in the console.
    let startup_warnings = messages.clone();
    for m in messages {
        console.notify(m);
    }
    let show_hook = live_show
        .map(|l| ShowHook::start(l, &mut console))
        .transpose()?;
    let frame_log = options
        .frame_log
        .as_deref()
        .map(FrameLog::create)
        .transpose()?;
    let playback = Playback::new(settings.console.sim_seconds_per_second);
    let mut show = Show {
        options,
        settings_path,
        gpu: None,
        gpu_errors: None,
        startup_warnings,
        dome: None,
        console_window: None,
        egui: None,
        view: None,
        blitter: None,
        sim,
        console,
        window_state: WindowState::default(),
        export: Export::default(),
        playback,
        last_frame: Instant::now(),
        frame_index: 0,
        shown_frames: 0,
        frame_log,
        last_save: Instant::now(),
        saved: settings,
        dome_fullscreen: false,
        error: None,
        done: false,
        quit_signal,
        osc,
        show_hook,
        show_done: false,
    };
    let ran = event_loop.run_app(&mut show).map_err(|e| AppError::Window {
        context: "running the event loop",
        source: Box::new(e),
    });
    show.save_settings();
    let error = show.error.take();
    let gpu_error_count = show.gpu_errors.as_ref().map_or(0, |l| l.count());
    let gpu_error_last = show.gpu_errors.as_ref().and_then(|l| l.last());
    // Joins the simulation thread (and its pool) and any export started from the console;
    // the GPU side went in `exiting`, or never existed when the loop failed early.
    show.release_gpu();
    drop(show);
    ran?;
    match error {
        Some(e) => Err(e),
        None if gpu_error_count > 0 => Err(AppError::GpuErrors {
            count: gpu_error_count,
            last: gpu_error_last.unwrap_or_default(),
        }),
        None => Ok(()),
    }
}

fn window_error(context: &'static str) -> impl FnOnce(winit::error::OsError) -> AppError {
    move |e| AppError::Window {
        context,
        source: Box::new(e),
    }
}

impl Show {
    /// The GPU half of the orderly end of the show, run from winit's
    /// `exiting` while the event loop and its display connection still exist: every GPU
    /// resource, then the surfaces with their windows, and last the device, adapter and
    /// instance (the context waits for the device first). Nothing GPU-side is left to
    /// the process's exit handlers. The threads (simulation with its worker pool, an
    /// export started from the console) are joined when `run` drops the show.
    fn release_gpu(&mut self) {
        drop(self.egui.take());
        drop(self.view.take());
        drop(self.blitter.take());
        drop(self.dome.take());
        drop(self.console_window.take());
        drop(self.gpu.take());
    }

    /// Quits when SIGINT, SIGTERM or SIGHUP has arrived: settings are saved and the show
    /// exits 0 through the same path as the Quit dialog.
    fn quit_on_signal(&mut self, event_loop: &ActiveEventLoop) {
        if !self.done && self.quit_signal.load(std::sync::atomic::Ordering::SeqCst) {
            eprintln!("vplanet show: quit signal received; saving settings and exiting");
            self.done = true;
            event_loop.exit();
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: AppError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        self.done = true;
        event_loop.exit();
    }

    fn save_settings(&mut self) {
        let Some(path) = &self.settings_path else {
            return;
        };
        // Without the values a show wrote (the operator's own settings are saved).
        let settings = self.console.settings_to_save();
        if settings == self.saved {
            return;
        }
        if let Err(e) = settings.save(path) {
            eprintln!("warning: {e}");
            self.console.notify(e.to_string());
        }
        // Saved, or failed and reported: either way, do not retry every frame.
        self.saved = settings;
    }

    fn dome_fullscreen_target(&self, event_loop: &ActiveEventLoop) -> Option<Fullscreen> {
        let monitors: Vec<_> = event_loop.available_monitors().collect();
        let chosen = match self.console.settings().console.dome_monitor {
            Some(i) => monitors.get(i).cloned(),
            // Without a choice: the last monitor when there are several (the console
            // stays on the first), else none (a single screen stays windowed).
            None if monitors.len() > 1 => monitors.last().cloned(),
            None => None,
        };
        chosen.map(|m| Fullscreen::Borderless(Some(m)))
    }

    fn open_dome_window(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let [w, h] = self.options.dome_size_px;
        let attrs = Window::default_attributes()
            .with_title("Virtual Planetarium — dome")
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(window_error("opening the dome window"))?,
        );
        window.set_cursor_visible(false);
        if !self.options.windowed
            && let Some(fs) = self.dome_fullscreen_target(event_loop)
        {
            window.set_fullscreen(Some(fs));
            self.dome_fullscreen = true;
        }
        let Some(gpu) = &self.gpu else {
            return Err(AppError::Window {
                context: "opening the dome window",
                source: "GPU not ready".into(),
            });
        };
        self.dome = Some(WindowSurface::new(gpu, window, true)?);
        self.window_state.frame.dome_open = true;
        Ok(())
    }

    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let single = self.options.single_window;
        let [cw, ch] = if single {
            self.options.dome_size_px
        } else {
            self.options.console_size_px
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
        for w in self.startup_warnings.drain(..) {
            eprintln!("warning: {w}");
        }
        self.console.on_adapter(adapter.software);
        let frame = &mut self.window_state.frame;
        frame.adapter = adapter.name;
        frame.software = adapter.software;
        frame.monitors = event_loop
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
            .collect();
        let console_surface =
            WindowSurface::with_surface(&gpu, console_window.clone(), surface, false)?;
        let format = console_surface.config.format;
        self.egui = Some(EguiLayer::new(&gpu, &console_window, format));
        self.view = Some(DomeView::new(
            &gpu,
            self.console.settings().dome.clone(),
            &self.options.output,
        )?);
        self.blitter = Some(Blitter::new(&gpu.device));
        self.gpu = Some(gpu);
        self.console_window = Some(console_surface);
        if !single {
            self.open_dome_window(event_loop)?;
        }
        self.last_frame = Instant::now();
        Ok(())
    }

    /// Size of the dome image: the dome window's (or the single window's) surface.
    fn dome_target_size(&self) -> [u32; 2] {
        if self.options.single_window {
            return self
                .console_window
                .as_ref()
                .map_or(self.options.dome_size_px, |w| w.size_px());
        }
        let image = self.view.as_ref().and_then(|v| v.image());
        match &self.dome {
            Some(d) => d.size_px(),
            None => image.map_or(self.options.dome_size_px, |i| i.size_px),
        }
    }

    fn toggle_fullscreen(&mut self, event_loop: &ActiveEventLoop) {
        let window = if self.options.single_window {
            self.console_window.as_ref().map(|w| w.window.clone())
        } else {
            self.dome.as_ref().map(|w| w.window.clone())
        };
        let Some(w) = window else { return };
        if self.dome_fullscreen {
            w.set_fullscreen(None);
            self.dome_fullscreen = false;
        } else {
            let target = self
                .dome_fullscreen_target(event_loop)
                .unwrap_or(Fullscreen::Borderless(None));
            w.set_fullscreen(Some(target));
            self.dome_fullscreen = true;
        }
    }

    fn set_dome_monitor(&mut self, event_loop: &ActiveEventLoop, monitor: Option<usize>) {
        let Some(d) = &self.dome else { return };
        match monitor {
            None => {
                d.window.set_fullscreen(None);
                self.dome_fullscreen = false;
            }
            Some(_) => {
                if let Some(fs) = self.dome_fullscreen_target(event_loop) {
                    d.window.set_fullscreen(Some(fs));
                    self.dome_fullscreen = true;
                }
            }
        }
    }

    /// Starts the console's export on its own thread (`vplanet-export`); "from now"
    /// asks the simulation for a copy of the live run first.
    fn start_export(&mut self, request: ExportRequest) {
        let start = match request.from {
            ExportFrom::Start(preset) => ExportStart::FromStart(preset),
            ExportFrom::Now => {
                let (tx, rx) = crossbeam_channel::bounded(1);
                self.sim.control.send(SimCommand::Snapshot(tx));
                ExportStart::FromNow(rx)
            }
        };
        match ExportJob::start(request.options, start) {
            Ok(job) => {
                self.export.job = Some(job);
                self.export.status = ExportStatus::default();
            }
            Err(e) => {
                self.export.job = None;
                self.export.status = ExportStatus {
                    message: Some(e),
                    ..ExportStatus::default()
                };
            }
        }
    }

    /// Carries out what the console asked for this frame.
    fn window_actions(&mut self, event_loop: &ActiveEventLoop) {
        for a in self.console.take_actions() {
            match a {
                WindowAction::Quit => {
                    self.done = true;
                    event_loop.exit();
                }
                WindowAction::OpenDomeWindow => {
                    if self.dome.is_none()
                        && !self.options.single_window
                        && let Err(e) = self.open_dome_window(event_loop)
                    {
                        self.console.notify(e.to_string());
                    }
                }
                WindowAction::ToggleDomeFullscreen => self.toggle_fullscreen(event_loop),
                WindowAction::SetDomeMonitor(m) => self.set_dome_monitor(event_loop, m),
                WindowAction::BudgetChanged => {
                    let budget = self.console.settings().console.particle_budget;
                    self.playback.clear();
                    if let Ok(Some(state)) = self.sim.reader.current() {
                        self.playback.receive(&state, budget, Instant::now());
                    }
                    if let Some(v) = &mut self.view {
                        v.invalidate_upload();
                    }
                }
                WindowAction::StartExport(request) => self.start_export(*request),
                WindowAction::CancelExport => {
                    if let Some(j) = &self.export.job {
                        j.cancel();
                    }
                }
            }
        }
    }

    /// Takes the simulation's events and newest state (neither waits), and advances the
    /// display clock by `wall_s`. Returns the displayed time.
    fn take_simulation(&mut self, wall_s: f64, now: Instant) -> f64 {
        while let Ok(e) = self.sim.events.try_recv() {
            self.console.on_sim_event(e);
        }
        if self.sim.reader.fetch() {
            let budget = self.console.settings().console.particle_budget;
            match self.sim.reader.current() {
                Ok(Some(state)) => {
                    self.playback.receive(&state, budget, now);
                    self.console.on_state(state.time, state.step, state.stats);
                }
                Ok(None) => {}
                Err(e) => self.console.notify(e.to_string()),
            }
        }
        self.playback.clock.sim_seconds_per_second =
            self.console.settings().console.sim_seconds_per_second;
        self.playback.clock.paused = self.console.paused;
        let t = self.playback.advance(wall_s);
        if let Some(k) = self.playback.newest() {
            self.sim.display.set(k.generation, t);
        }
        t
    }

    /// Renders the dome image (when anything changed) and registers a new image with
    /// egui as the console's preview. Returns whether it drew.
    fn render_dome(&mut self) -> Result<bool, AppError> {
        let size = self.dome_target_size();
        let (Some(gpu), Some(view)) = (&self.gpu, &mut self.view) else {
            return Ok(false);
        };
        // The operator's settings (a show writes into them), dimmed by Blackout.
        let settings = self.console.dome_to_render();
        // The current show frame's caption; the renderer multiplies its
        // opacity by `settings.fade`, so Blackout hides it too.
        let caption = self
            .console
            .show_frame()
            .and_then(|f| f.caption.as_ref().map(|c| c.spec()));
        let r = view.render(gpu, size, settings, caption, &self.playback)?;
        if let Some(w) = r.warning {
            // The renderer kept the last valid settings; say what was wrong.
            self.console.notify(w);
        }
        if let Some(n) = r.uploaded {
            self.window_state.frame.drawn_particles = n;
        }
        if r.new_image
            && let Some(image) = view.image()
        {
            self.window_state.frame.dome_size_px = image.size_px;
            if let Some(egui) = &mut self.egui {
                egui.set_preview(gpu, image, &mut self.window_state.preview);
            }
        }
        Ok(r.drew)
    }

    /// Blits the dome image onto the dome window and presents it.
    fn present_dome_window(&mut self) {
        let image = self.view.as_ref().and_then(|v| v.image());
        if let (Some(gpu), Some(dome), Some(image), Some(blitter)) =
            (&self.gpu, &mut self.dome, image, &mut self.blitter)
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

    /// One frame of the show.
    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let wall_s = now.duration_since(self.last_frame).as_secs_f64();
        self.last_frame = now;
        let work_start = Instant::now();

        // The show first: its time scale sets this frame's speed.
        if let Some(h) = &mut self.show_hook {
            let shown = self.playback.newest().is_some();
            self.show_done |= h.frame(&mut self.console, wall_s, shown);
        }
        let t = self.take_simulation(wall_s, now);
        self.window_state.frame.display_time = t;
        if let Some(link) = &self.osc {
            super::remote::apply(link, &mut self.console, t, &mut self.window_state);
        }

        if self.options.debug_gpu_error_at_frame == Some(self.frame_index)
            && let Some(gpu) = &self.gpu
        {
            crate::render::gpu::provoke_validation_error(&gpu.device);
        }
        // The dome image, rendered once.
        let dome_start = Instant::now();
        let rendered = self.render_dome().unwrap_or_else(|e| {
            self.console.notify(e.to_string());
            false
        });
        let dome_ms = dome_start.elapsed().as_secs_f64() * 1e3;
        self.present_dome_window();
        let dome_window_ms = work_start.elapsed().as_secs_f64() * 1e3 - dome_ms;

        // Console window (or the single window: dome image under the panels).
        // Frames are counted from the first one that shows a simulation state.
        if self.playback.newest().is_some() {
            self.shown_frames += 1;
        }
        let last = self.show_done
            || self
                .options
                .exit_after_frames
                .is_some_and(|n| self.shown_frames >= n);
        if let Some(job) = &mut self.export.job {
            self.export.status = job.status();
        }
        self.window_state.export = self.export.status.clone();
        if let Some(log) = &self.gpu_errors {
            super::gpu::record_gpu_errors(log, &mut self.window_state.frame, self.frame_index);
        }
        self.console.set_window_state(self.window_state.clone());
        if let Err(e) = self.draw_console(last) {
            self.console.notify(e.to_string());
        }
        self.window_actions(event_loop);

        let work_ms = work_start.elapsed().as_secs_f64() * 1e3;
        let f = &mut self.window_state.frame;
        smooth_frame_times(f, wall_s * 1e3, rendered.then_some(dome_ms));
        if let Some(log) = &mut self.frame_log {
            log.write(&FrameRow {
                frame: self.frame_index,
                wall_ms: wall_s * 1e3,
                frame_work_ms: work_ms,
                dome_ms,
                dome_window_ms,
                console_ms: work_ms - dome_ms - dome_window_ms,
                display_time: t,
                newest_sim_time: self.playback.newest_time().unwrap_or(0.0),
                steps_per_s: self.console.status.stats.steps_per_s,
                drawn: f.drawn_particles,
                dome_w: f.dome_size_px[0],
                dome_h: f.dome_size_px[1],
            });
        }
        if self.last_save.elapsed() >= SAVE_EVERY {
            self.save_settings();
            self.last_save = Instant::now();
        }
        self.frame_index += 1;
        if last {
            if let Some(log) = &mut self.frame_log {
                log.flush();
            }
            self.done = true;
            event_loop.exit();
        }
    }

    /// Draws the console into its window (and, with `screenshot`, saves the console
    /// and dome screenshots).
    fn draw_console(&mut self, screenshot: bool) -> Result<(), AppError> {
        let (Some(gpu), Some(win), Some(egui)) =
            (&self.gpu, &mut self.console_window, &mut self.egui)
        else {
            return Ok(());
        };
        let image = self.view.as_ref().and_then(|v| v.image());
        let under = match (self.options.single_window, self.blitter.as_mut(), image) {
            (true, Some(b), Some(image)) => Some((b, image)),
            _ => None,
        };
        let dir = self
            .options
            .screenshot_dir
            .as_deref()
            .filter(|_| screenshot);
        egui.draw(gpu, win, &mut self.console, under, dir, image)
    }

    fn sim_crashed(&self) -> bool {
        !self.done && !self.sim.is_running()
    }
}

impl ApplicationHandler for Show {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gpu.is_some() || self.done {
            return;
        }
        if let Err(e) = self.start(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let is_console = self
            .console_window
            .as_ref()
            .is_some_and(|w| w.window.id() == id);
        let is_dome = self.dome.as_ref().is_some_and(|w| w.window.id() == id);
        if is_console && let (Some(egui), Some(w)) = (&mut self.egui, &self.console_window) {
            egui.on_window_event(&w.window, &event);
        }
        match event {
            // Closing the console asks first.
            WindowEvent::CloseRequested if is_console => self.console.ask_quit(),
            WindowEvent::CloseRequested if is_dome => {
                // Losing the dome output is not fatal: the console can reopen it.
                self.dome = None;
                self.window_state.frame.dome_open = false;
                self.dome_fullscreen = false;
            }
            WindowEvent::Resized(size) => {
                if let Some(gpu) = &self.gpu {
                    if is_console && let Some(w) = &mut self.console_window {
                        w.resize(gpu, size);
                    }
                    if is_dome && let Some(w) = &mut self.dome {
                        w.resize(gpu, size);
                    }
                }
            }
            WindowEvent::KeyboardInput { event, .. } if is_dome => {
                if let Some(a) = key_action(&event) {
                    self.console.apply_key(a);
                }
            }
            WindowEvent::RedrawRequested if is_console && !self.done => {
                self.frame(event_loop);
            }
            _ => {}
        }
        if self.sim_crashed() {
            self.fail(
                event_loop,
                AppError::Window {
                    context: "running the show",
                    source: "the simulation thread stopped unexpectedly".into(),
                },
            );
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.quit_on_signal(event_loop);
        if let Some(w) = &self.console_window
            && !self.done
        {
            w.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.sim.control.send(SimCommand::Shutdown);
        self.release_gpu();
    }
}
