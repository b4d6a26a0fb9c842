//! The winit application: the dome output window, the operator console window (or one
//! window with both), and the frame loop that ties the simulation, the renderer and
//! egui together on the main thread.
//!
//! One frame: drain simulation events → take the newest published state (never waits)
//! → advance the display clock → interpolate positions → upload and render the dome
//! image once → blit it onto the dome window → draw the console (whose preview shows
//! the same image) → present.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Fullscreen, Window, WindowId};

use super::gpu::{Blitter, DomeImage, read_rgba8, save_png};
use super::playback::{DisplayFrame, Playback};
use super::settings::{ShowSettings, default_path};
use super::sim_thread::{SimCommand, SimHandle};
use super::{AppError, ShowOptions};
use crate::render::{ColorQuantity, DomeRenderer, DomeSettings, ParticleSet, Scene};
use crate::ui::{Console, KeyAction, WindowAction};

/// Budget applied the first time the show runs on a software adapter.
const SOFTWARE_BUDGET: usize = 200_000;
/// Settings are saved at most this often (and on exit).
const SAVE_EVERY: Duration = Duration::from_secs(10);

struct Gpu {
    instance: wgpu::Instance,
    adapter: wgpu::Adapter,
    device: wgpu::Device,
    queue: wgpu::Queue,
}

struct WindowSurface {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
}

impl WindowSurface {
    fn new(gpu: &Gpu, window: Arc<Window>, prefer_srgb: bool) -> Result<Self, AppError> {
        let surface = gpu
            .instance
            .create_surface(window.clone())
            .map_err(|e| AppError::Window(format!("creating a surface: {e}")))?;
        Self::with_surface(gpu, window, surface, prefer_srgb)
    }

    fn with_surface(
        gpu: &Gpu,
        window: Arc<Window>,
        surface: wgpu::Surface<'static>,
        prefer_srgb: bool,
    ) -> Result<Self, AppError> {
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                f.is_srgb() == prefer_srgb
                    && matches!(
                        f.remove_srgb_suffix(),
                        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
                    )
            })
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| AppError::Window("the surface offers no format".into()))?;
        let size = window.inner_size();
        let present_mode = if caps.present_modes.contains(&wgpu::PresentMode::Mailbox) {
            wgpu::PresentMode::Mailbox
        } else {
            wgpu::PresentMode::Fifo
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        Ok(Self {
            window,
            surface,
            config,
        })
    }

    fn size_px(&self) -> [u32; 2] {
        [self.config.width, self.config.height]
    }

    fn resize(&mut self, gpu: &Gpu, size: PhysicalSize<u32>) {
        if size.width == 0 || size.height == 0 {
            return;
        }
        self.config.width = size.width;
        self.config.height = size.height;
        self.surface.configure(&gpu.device, &self.config);
    }

    /// The next surface texture, reconfiguring once when outdated or lost; `None` when
    /// the window cannot be drawn now (minimised, occluded, timeout).
    fn acquire(&mut self, gpu: &Gpu) -> Option<wgpu::SurfaceTexture> {
        for _ in 0..2 {
            match self.surface.get_current_texture() {
                wgpu::CurrentSurfaceTexture::Success(t) => return Some(t),
                wgpu::CurrentSurfaceTexture::Suboptimal(t) => {
                    self.surface.configure(&gpu.device, &self.config);
                    return Some(t);
                }
                wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                    let size = self.window.inner_size();
                    if size.width == 0 || size.height == 0 {
                        return None;
                    }
                    self.config.width = size.width;
                    self.config.height = size.height;
                    self.surface.configure(&gpu.device, &self.config);
                }
                _ => return None,
            }
        }
        None
    }
}

/// The egui side of the console window.
struct EguiLayer {
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
    format: wgpu::TextureFormat,
}

struct Show {
    options: ShowOptions,
    settings_path: Option<PathBuf>,
    gpu: Option<Gpu>,
    dome: Option<WindowSurface>,
    console_window: Option<WindowSurface>,
    egui_ctx: egui::Context,
    egui: Option<EguiLayer>,
    renderer: Option<DomeRenderer>,
    image: Option<DomeImage>,
    blitter: Option<Blitter>,
    sim: SimHandle,
    console: Console,
    playback: Playback,
    positions: DisplayFrame,
    last_frame: Instant,
    frame_index: u64,
    shown_frames: u64,
    frame_log: Option<std::io::BufWriter<std::fs::File>>,
    last_save: Instant,
    saved: ShowSettings,
    dome_fullscreen: bool,
    uploaded: Option<(u64, f64, f64, usize, ColorQuantity, bool)>,
    rendered_settings: Option<DomeSettings>,
    rendered_size: [u32; 2],
    error: Option<AppError>,
    done: bool,
}

/// Runs the show's event loop (called by [`super::run`] once a display is known).
pub fn run(options: ShowOptions) -> Result<(), AppError> {
    let event_loop = EventLoop::new().map_err(|e| AppError::NoDisplay {
        reason: e.to_string(),
        export_args: options.export_hint(),
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);

    let settings_path = if options.no_settings {
        None
    } else {
        options.settings_path.clone().or_else(default_path)
    };
    let mut messages = Vec::new();
    let mut settings = match &settings_path {
        Some(p) => {
            let (s, err) = ShowSettings::load(p);
            if let Some(e) = err {
                eprintln!("warning: {e}");
                messages.push(e.to_string());
            }
            s
        }
        None => ShowSettings::default(),
    };
    settings.console.preset = options.preset_name.clone();
    if let Some(b) = options.particle_budget {
        settings.console.particle_budget = b;
        // An explicit budget is the operator's choice: do not replace it.
        settings.console.budget_set_for_software = true;
    }
    if let Some(s) = options.speed {
        settings.console.speed = s;
    }
    if let Some(m) = options.dome_monitor {
        settings.console.dome_monitor = Some(m);
    }
    let mut sim_options = options.sim.clone();
    sim_options.speed = settings.console.speed;
    let sim = match &options.snapshots {
        None => SimHandle::spawn(options.preset.clone(), sim_options)?,
        Some(snapshots) => spawn_playback(snapshots, settings.console.speed)?,
    };
    let mut console = Console::new(
        settings.clone(),
        sim.control.clone_sender(),
        options.preset.clone(),
    );
    console.messages = messages;
    console.single_window = options.single_window;
    console.status.generating = true;
    console.snapshot_mode = options.snapshots.is_some();
    let frame_log = match &options.frame_log {
        Some(p) => {
            let f = std::fs::File::create(p).map_err(|e| AppError::Io {
                path: p.clone(),
                message: e.to_string(),
            })?;
            let mut w = std::io::BufWriter::new(f);
            let _ = writeln!(
                w,
                "frame,wall_ms,frame_work_ms,dome_ms,dome_window_ms,console_ms,display_time,newest_sim_time,steps_per_s,drawn,dome_w,dome_h"
            );
            Some(w)
        }
        None => None,
    };
    let playback = Playback::new(settings.console.speed);
    let mut show = Show {
        options,
        settings_path,
        gpu: None,
        dome: None,
        console_window: None,
        egui_ctx: egui::Context::default(),
        egui: None,
        renderer: None,
        image: None,
        blitter: None,
        sim,
        console,
        playback,
        positions: DisplayFrame::default(),
        last_frame: Instant::now(),
        frame_index: 0,
        shown_frames: 0,
        frame_log,
        last_save: Instant::now(),
        saved: settings,
        dome_fullscreen: false,
        uploaded: None,
        rendered_settings: None,
        rendered_size: [0, 0],
        error: None,
        done: false,
    };
    event_loop
        .run_app(&mut show)
        .map_err(|e| AppError::Window(e.to_string()))?;
    show.save_settings();
    match show.error.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The snapshot playback thread in the simulation thread's place.
#[cfg(feature = "snapshots")]
fn spawn_playback(s: &super::SnapshotShowOptions, speed: f64) -> Result<SimHandle, AppError> {
    use super::snapshot_thread::{PlaybackThreadOptions, spawn_playback};
    spawn_playback(PlaybackThreadOptions {
        inputs: s.inputs.clone(),
        budget: s.max_particles,
        fallback_units: s.fallback_units.map(|[l, m, v]| crate::snapshot::Units {
            length_cm: l,
            mass_g: m,
            velocity_cm_per_s: v,
        }),
        speed,
        free_run: false,
    })
}

#[cfg(not(feature = "snapshots"))]
fn spawn_playback(_s: &super::SnapshotShowOptions, _speed: f64) -> Result<SimHandle, AppError> {
    Err(AppError::Unsupported(
        "--snapshots: this vplanet was built without the `snapshots` feature (HDF5)".into(),
    ))
}

/// The dome settings the renderer uses: the console's, except that snapshot playback
/// colours by particle type (each type's colormap coordinate is in `speed`, on a
/// manual range 0..1, as `vplanet export --snapshots` does) unless the colour is fixed.
pub fn render_settings(dome: &DomeSettings, snapshot_mode: bool) -> DomeSettings {
    let mut s = dome.clone();
    if snapshot_mode && s.color_quantity != ColorQuantity::Fixed {
        s.color_quantity = ColorQuantity::Speed;
        s.color_range = crate::render::ColorRange::Manual { min: 0.0, max: 1.0 };
    }
    s
}

fn key_action(event: &KeyEvent) -> Option<KeyAction> {
    if event.state != ElementState::Pressed {
        return None;
    }
    const STEP_DEG: f32 = 3.0;
    match &event.logical_key {
        Key::Named(NamedKey::Space) => Some(KeyAction::TogglePause),
        Key::Named(NamedKey::ArrowLeft) => Some(KeyAction::Orbit {
            yaw_deg: -STEP_DEG,
            pitch_deg: 0.0,
        }),
        Key::Named(NamedKey::ArrowRight) => Some(KeyAction::Orbit {
            yaw_deg: STEP_DEG,
            pitch_deg: 0.0,
        }),
        Key::Named(NamedKey::ArrowUp) => Some(KeyAction::Orbit {
            yaw_deg: 0.0,
            pitch_deg: STEP_DEG,
        }),
        Key::Named(NamedKey::ArrowDown) => Some(KeyAction::Orbit {
            yaw_deg: 0.0,
            pitch_deg: -STEP_DEG,
        }),
        Key::Character(c) => match c.as_str() {
            "r" | "R" => Some(KeyAction::Restart),
            "f" | "F" => Some(KeyAction::ToggleFullscreen),
            "h" | "H" => Some(KeyAction::TogglePanels),
            "v" | "V" => Some(KeyAction::CycleView),
            "e" | "E" => Some(KeyAction::ToggleRangeFreeze),
            "1" => Some(KeyAction::PaperPreset(0)),
            "2" => Some(KeyAction::PaperPreset(1)),
            "3" => Some(KeyAction::PaperPreset(2)),
            "4" => Some(KeyAction::PaperPreset(3)),
            _ => None,
        },
        _ => None,
    }
}

impl Show {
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
        if self.console.settings == self.saved {
            return;
        }
        match self.console.settings.save(path) {
            Ok(()) => self.saved = self.console.settings.clone(),
            Err(e) => {
                eprintln!("warning: {e}");
                self.console.messages.push(e.to_string());
                // Do not retry every frame.
                self.saved = self.console.settings.clone();
            }
        }
    }

    fn dome_fullscreen_target(&self, event_loop: &ActiveEventLoop) -> Option<Fullscreen> {
        let monitors: Vec<_> = event_loop.available_monitors().collect();
        let chosen = match self.console.settings.console.dome_monitor {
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
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
        window.set_cursor_visible(false);
        if !self.options.windowed
            && let Some(fs) = self.dome_fullscreen_target(event_loop)
        {
            window.set_fullscreen(Some(fs));
            self.dome_fullscreen = true;
        }
        let Some(gpu) = &self.gpu else {
            return Err(AppError::Window("GPU not ready".into()));
        };
        self.dome = Some(WindowSurface::new(gpu, window, true)?);
        self.console.frame.dome_open = true;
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
                .map_err(|e| AppError::Window(e.to_string()))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(event_loop.owned_display_handle()),
            ));
        let surface = instance
            .create_surface(console_window.clone())
            .map_err(|e| AppError::Window(format!("creating a surface: {e}")))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| crate::render::RenderError::NoAdapter(e.to_string()))?;
        let wanted = wgpu::Features::FLOAT32_BLENDABLE;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("vplanet show device"),
            required_features: adapter.features() & wanted,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(crate::render::RenderError::from)?;
        // Validation errors are logged, not panics: a show must keep running.
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            eprintln!("GPU error: {e}");
        }));
        let info = adapter.get_info();
        self.console.frame.adapter = format!("{} ({:?})", info.name, info.backend);
        self.console.frame.software = info.device_type == wgpu::DeviceType::Cpu;
        let c = &mut self.console.settings.console;
        if self.console.frame.software && !c.budget_set_for_software {
            c.particle_budget = SOFTWARE_BUDGET;
            c.budget_set_for_software = true;
        }
        self.console.frame.monitors = event_loop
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
        let gpu = Gpu {
            instance,
            adapter,
            device,
            queue,
        };
        let console_surface =
            WindowSurface::with_surface(&gpu, console_window.clone(), surface, false)?;
        let format = console_surface.config.format;
        let state = egui_winit::State::new(
            self.egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &console_window,
            Some(console_window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let renderer = egui_wgpu::Renderer::new(&gpu.device, format, Default::default());
        self.egui = Some(EguiLayer {
            state,
            renderer,
            format,
        });
        self.egui_ctx.set_visuals(egui::Visuals::dark());
        let mut dome = DomeRenderer::new(&gpu.device, &gpu.queue, super::gpu::DOME_IMAGE_FORMAT)?;
        dome.set_settings(render_settings(
            &self.console.settings.dome,
            self.console.snapshot_mode,
        ))?;
        dome.set_live_smoothing(Some(crate::render::LiveSmoothing::default()));
        self.renderer = Some(dome);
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
        match &self.dome {
            Some(d) => d.size_px(),
            None => self
                .image
                .as_ref()
                .map_or(self.options.dome_size_px, |i| i.size_px),
        }
    }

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
                        self.console.messages.push(e.to_string());
                    }
                }
                WindowAction::ToggleDomeFullscreen => {
                    let window = if self.options.single_window {
                        self.console_window.as_ref().map(|w| w.window.clone())
                    } else {
                        self.dome.as_ref().map(|w| w.window.clone())
                    };
                    if let Some(w) = window {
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
                }
                WindowAction::SetDomeMonitor(m) => {
                    if let Some(d) = &self.dome {
                        match m {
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
                }
                WindowAction::BudgetChanged => {
                    let budget = self.console.settings.console.particle_budget;
                    self.playback.clear();
                    if let Ok(Some(state)) = self.sim.reader.current() {
                        self.playback.receive(&state, budget, Instant::now());
                    }
                    self.uploaded = None;
                }
            }
        }
    }

    /// One frame of the show.
    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let wall_s = now.duration_since(self.last_frame).as_secs_f64();
        self.last_frame = now;
        let work_start = Instant::now();

        // Simulation side: events and the newest state (neither waits).
        while let Ok(e) = self.sim.events.try_recv() {
            self.console.on_sim_event(e);
        }
        if self.sim.reader.fetch() {
            let budget = self.console.settings.console.particle_budget;
            match self.sim.reader.current() {
                Ok(Some(state)) => {
                    self.playback.receive(&state, budget, now);
                    self.console.on_state(state.time, state.step, state.stats);
                }
                Ok(None) => {}
                Err(e) => self.console.messages.push(e.to_string()),
            }
        }
        self.playback.clock.speed = self.console.settings.console.speed;
        self.playback.clock.paused = self.console.paused;
        let t = self.playback.advance(wall_s);
        if let Some(k) = self.playback.newest() {
            self.sim.display.set(k.generation, t);
        }
        self.console.frame.display_time = t;

        // The dome image, rendered once.
        let dome_start = Instant::now();
        let rendered = match self.render_dome_image() {
            Ok(r) => r,
            Err(e) => {
                self.console.messages.push(e.to_string());
                false
            }
        };
        let dome_ms = dome_start.elapsed().as_secs_f64() * 1e3;

        // Dome window.
        if let (Some(gpu), Some(dome), Some(image), Some(blitter)) =
            (&self.gpu, &mut self.dome, &self.image, &mut self.blitter)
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

        let dome_window_ms = work_start.elapsed().as_secs_f64() * 1e3 - dome_ms;
        // Console window (or the single window: dome image under the panels).
        // Frames are counted from the first one that shows a simulation state.
        if self.playback.newest().is_some() {
            self.shown_frames += 1;
        }
        let last = self
            .options
            .exit_after_frames
            .is_some_and(|n| self.shown_frames >= n);
        if let Err(e) = self.draw_console(last) {
            self.console.messages.push(e.to_string());
        }
        self.window_actions(event_loop);

        let work_ms = work_start.elapsed().as_secs_f64() * 1e3;
        let f = &mut self.console.frame;
        let smooth = |old: f64, new: f64| {
            if old == 0.0 {
                new
            } else {
                0.9 * old + 0.1 * new
            }
        };
        f.frame_ms = smooth(f.frame_ms, wall_s * 1e3);
        if rendered {
            f.dome_ms = smooth(f.dome_ms, dome_ms);
        }
        if let Some(log) = &mut self.frame_log {
            let _ = writeln!(
                log,
                "{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.6},{:.6},{:.3},{},{},{}",
                self.frame_index,
                wall_s * 1e3,
                work_ms,
                dome_ms,
                dome_window_ms,
                work_ms - dome_ms - dome_window_ms,
                t,
                self.playback.newest_time().unwrap_or(0.0),
                self.console.status.stats.steps_per_s,
                self.console.frame.drawn_particles,
                self.console.frame.dome_size_px[0],
                self.console.frame.dome_size_px[1],
            );
        }
        if self.last_save.elapsed() >= SAVE_EVERY {
            self.save_settings();
            self.last_save = Instant::now();
        }
        self.frame_index += 1;
        if last {
            if let Some(log) = &mut self.frame_log {
                let _ = log.flush();
            }
            self.done = true;
            event_loop.exit();
        }
    }

    /// Interpolates, uploads and renders into the dome image when anything changed.
    /// Returns whether it rendered.
    fn render_dome_image(&mut self) -> Result<bool, AppError> {
        let size = self.dome_target_size();
        let (Some(gpu), Some(renderer)) = (&self.gpu, &mut self.renderer) else {
            return Ok(false);
        };
        if size[0] == 0 || size[1] == 0 {
            return Ok(false);
        }
        let mut resized = false;
        if self.image.as_ref().is_none_or(|i| i.size_px != size) {
            let image = DomeImage::new(&gpu.device, size);
            if let Some(egui) = &mut self.egui {
                match self.console.preview {
                    Some(id) => egui.renderer.update_egui_texture_from_wgpu_texture(
                        &gpu.device,
                        &image.view,
                        wgpu::FilterMode::Linear,
                        id,
                    ),
                    None => {
                        self.console.preview = Some(egui.renderer.register_native_texture(
                            &gpu.device,
                            &image.view,
                            wgpu::FilterMode::Linear,
                        ))
                    }
                }
            }
            self.image = Some(image);
            self.console.frame.dome_size_px = size;
            resized = true;
        }
        let settings = render_settings(&self.console.settings.dome, self.console.snapshot_mode);
        let settings_changed = self.rendered_settings.as_ref() != Some(&settings);
        if settings_changed {
            if let Err(e) = renderer.set_settings(settings.clone()) {
                // Keep the last valid settings; say what was wrong.
                self.console.messages.push(e.to_string());
            }
            self.rendered_settings = Some(settings);
        }
        let Some(colour) = self.playback.colour_keyframe() else {
            // Nothing published yet: a black dome.
            if resized && let Some(image) = &self.image {
                renderer.render(&gpu.device, &gpu.queue, &image.view, size)?;
            }
            return Ok(resized);
        };
        let quantity_kind = renderer.settings().color_quantity;
        let adaptive = renderer.settings().adaptive_sprites;
        let key = (
            colour.generation,
            self.playback.clock.display_time,
            colour.time,
            colour.len(),
            quantity_kind,
            adaptive,
        );
        let needs_upload = self.uploaded != Some(key);
        if !(needs_upload || settings_changed || resized || self.rendered_size != size) {
            return Ok(false);
        }
        if needs_upload {
            if !self.playback.frame(&mut self.positions) {
                return Ok(false);
            }
            let n = self.positions.x.len();
            fn fits(v: &[f32], n: usize) -> Option<&[f32]> {
                (v.len() == n).then_some(v)
            }
            let quantity = match quantity_kind {
                ColorQuantity::Density => fits(&colour.density, n),
                ColorQuantity::Speed => fits(&colour.speed, n),
                ColorQuantity::Fixed => None,
            };
            renderer.set_scene(Scene::from_box_size(colour.box_size));
            renderer.upload_particles(
                &gpu.device,
                &gpu.queue,
                &ParticleSet {
                    x: &self.positions.x,
                    y: &self.positions.y,
                    z: &self.positions.z,
                    quantity,
                    density: fits(&colour.density, n),
                },
            )?;
            self.console.frame.drawn_particles = n;
            self.uploaded = Some(key);
        }
        if let Some(image) = &self.image {
            renderer.render(&gpu.device, &gpu.queue, &image.view, size)?;
        }
        self.rendered_size = size;
        Ok(true)
    }

    fn draw_console(&mut self, screenshot: bool) -> Result<(), AppError> {
        let (Some(gpu), Some(win), Some(egui_layer)) =
            (&self.gpu, &mut self.console_window, &mut self.egui)
        else {
            return Ok(());
        };
        let raw = egui_layer.state.take_egui_input(&win.window);
        let console = &mut self.console;
        let out = self.egui_ctx.run_ui(raw, |ui| console.ui(ui));
        egui_layer
            .state
            .handle_platform_output(&win.window, out.platform_output);
        let jobs = self.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
        let mut delta = out.textures_delta;
        for (id, deltas) in delta.set.drain() {
            for d in &deltas {
                egui_layer
                    .renderer
                    .update_texture(&gpu.device, &gpu.queue, id, d);
            }
        }
        let size = win.size_px();
        let descriptor = egui_wgpu::ScreenDescriptor {
            size_in_pixels: size,
            pixels_per_point: out.pixels_per_point,
        };
        let single = self.options.single_window;
        let paint = |encoder: &mut wgpu::CommandEncoder,
                     renderer: &mut egui_wgpu::Renderer,
                     blitter: &mut Option<Blitter>,
                     view: &wgpu::TextureView,
                     format: wgpu::TextureFormat| {
            let cmds =
                renderer.update_buffers(&gpu.device, &gpu.queue, encoder, &jobs, &descriptor);
            let load = match (single, blitter.as_mut(), &self.image) {
                (true, Some(b), Some(image)) => {
                    b.blit(&gpu.device, encoder, image, view, format);
                    wgpu::LoadOp::Load
                }
                _ => wgpu::LoadOp::Clear(wgpu::Color {
                    r: 0.02,
                    g: 0.02,
                    b: 0.025,
                    a: 1.0,
                }),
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
            cmds
        };
        if let Some(frame) = win.acquire(gpu) {
            let view = frame
                .texture
                .create_view(&wgpu::TextureViewDescriptor::default());
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("console"),
                });
            let cmds = paint(
                &mut encoder,
                &mut egui_layer.renderer,
                &mut self.blitter,
                &view,
                egui_layer.format,
            );
            gpu.queue.submit(cmds.into_iter().chain([encoder.finish()]));
            win.window.pre_present_notify();
            gpu.queue.present(frame);
        }
        let mut result = Ok(());
        if screenshot && let Some(dir) = self.options.screenshot_dir.clone() {
            // The console's own image: the same paint jobs into an offscreen texture.
            let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("console screenshot"),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: egui_layer.format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("console shot"),
                });
            let cmds = paint(
                &mut encoder,
                &mut egui_layer.renderer,
                &mut self.blitter,
                &view,
                egui_layer.format,
            );
            gpu.queue.submit(cmds.into_iter().chain([encoder.finish()]));
            result = std::fs::create_dir_all(&dir)
                .map_err(|e| AppError::Io {
                    path: dir.clone(),
                    message: e.to_string(),
                })
                .and_then(|()| {
                    let px = read_rgba8(&gpu.device, &gpu.queue, &texture)?;
                    save_png(&dir.join("console.png"), size, px)
                })
                .and_then(|()| match &self.image {
                    Some(image) => {
                        let px = read_rgba8(&gpu.device, &gpu.queue, &image.texture)?;
                        save_png(&dir.join("dome.png"), image.size_px, px)
                    }
                    None => Ok(()),
                });
        }
        for id in delta.free.drain() {
            egui_layer.renderer.free_texture(&id);
        }
        result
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
            let _ = egui.state.on_window_event(&w.window, &event);
        }
        match event {
            WindowEvent::CloseRequested if is_console => {
                // Closing the console asks first.
                self.console.confirm_quit = true;
            }
            WindowEvent::CloseRequested if is_dome => {
                // Losing the dome output is not fatal: the console can reopen it.
                self.dome = None;
                self.console.frame.dome_open = false;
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
                AppError::Window("the simulation thread stopped unexpectedly".into()),
            );
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(w) = &self.console_window
            && !self.done
        {
            w.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.sim.control.send(SimCommand::Shutdown);
    }
}

impl Show {
    fn sim_crashed(&self) -> bool {
        !self.done && !self.sim.is_running()
    }
}
