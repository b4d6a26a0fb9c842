//! `vplanet explore`: the δ explorer's windows. Several runs of one family
//! (`sim::ensemble`) on one dome (`render::explorer`), live, with an operator console
//! (`ui::explorer`): the runs as previews with their δ to change, the time to scrub,
//! every run's A2(t) on one plot.
//!
//! Threads: `vplanet-explore-sim` ([`super::explorer_sim`]) owns the runs and hands
//! each frame through a bounded channel of one; the main thread places, renders and
//! presents the newest frame in the dome window, draws the console in its own window
//! and sends the console's and the keys' commands back (bounded, 64).
//!
//! Keys (the dome window, and the console when no text field has the keyboard):
//! Space play/pause, L live, Left/Right scrub 0.5 back/on, Escape or Q quit.

use std::path::PathBuf;
use std::sync::Arc;

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::AppError;
use super::console_layer::EguiLayer;
use super::explorer_sim::{ExplorerSim, ExplorerSimOptions};
use super::surface::{Gpu, WindowSurface, open_for_window};
use crate::export::FrameData;
use crate::osc::{OscCommand, OscLink, OscRejection, OscStatus};
use crate::render::explorer::{Explorer, ExplorerLayout};
use crate::render::{DomeRenderer, DomeSettings};
use crate::sim::ensemble::{PlayerCommand, RunSpec};
use crate::ui::explorer::ExplorerConsole;

/// How far Left and Right scrub, simulation time.
const KEY_SCRUB: f64 = 0.5;
/// Longest time the dome window goes without being drawn again.
const DOME_REFRESH: std::time::Duration = std::time::Duration::from_millis(500);
/// The console window's size, pixels.
const CONSOLE_SIZE_PX: [u32; 2] = [1100, 860];

/// What `vplanet explore` opens.
pub struct ExplorerOptions {
    /// The runs, loaded and checked.
    pub runs: Vec<RunSpec>,
    /// Where the clouds go.
    pub layout: ExplorerLayout,
    /// How they look (one camera rule for all).
    pub settings: DomeSettings,
    /// Simulation worker threads (0: one per core).
    pub sim_threads: usize,
    /// Simulation time per second of show.
    pub time_scale: f64,
    /// Dome window size, pixels.
    pub size_px: [u32; 2],
    /// Open the operator console window beside the dome window.
    pub console: bool,
    /// Quit after this many redraws once the first frame is there (tests).
    pub exit_after_frames: Option<u64>,
    /// Quit once the runs show this simulation time (demos, the docs' screenshot).
    pub exit_at_time: Option<f64>,
    /// Memory budget of the scrub history's keyframes, bytes.
    pub history_budget_bytes: usize,
    /// Save the console's image (`console.png`) here on the last frame or on exit.
    pub screenshot_dir: Option<PathBuf>,
    /// OSC control on this UDP address (docs/osc.md, "The explorer").
    pub osc: Option<std::net::SocketAddr>,
    /// Commands carried out as if given on the console at the given redraw, counted
    /// from the first frame (tests and demos; `--at FRAME:COMMAND`).
    pub scripted: Vec<(u64, PlayerCommand)>,
}

/// The windows' GPU side.
struct Screen {
    renderer: DomeRenderer,
    explorer: Explorer,
    dome: WindowSurface,
    console: Option<(WindowSurface, EguiLayer)>,
    gpu: Gpu,
}

struct ExplorerApp {
    options: ExplorerOptions,
    sim: Option<ExplorerSim>,
    screen: Option<Screen>,
    console: ExplorerConsole,
    frame: Option<FrameData>,
    /// The dome needs drawing (a new frame, a resize).
    dome_stale: bool,
    /// When the dome was last drawn: it is drawn again at least every
    /// [`DOME_REFRESH`] (a window system that lost the image gets it back).
    dome_drawn: Option<std::time::Instant>,
    /// Redraws so far (what `--exit-after-frames` and `--at` count).
    presented: u64,
    /// Commands the channel refused (full): shown on the console.
    dropped_commands: u64,
    /// Commands sent to the simulation thread so far (every source).
    sent_commands: u64,
    osc: Option<OscLink>,
    /// OSC commands drained so far, and per drained command the count of sent commands
    /// once it was forwarded: it has taken effect when the simulation thread has done
    /// that many (`/vplanet/status`'s applied count).
    osc_drained: u64,
    osc_marks: std::collections::VecDeque<(u64, u64)>,
    osc_applied: u64,
    error: Option<AppError>,
}

/// Runs the explorer windows until the operator quits (or `exit_after_frames`).
pub fn run(options: ExplorerOptions) -> Result<(), AppError> {
    let event_loop = EventLoop::new().map_err(|e| AppError::NoDisplay {
        reason: e.to_string(),
        export_args: "--explore --out frames --size 2048".into(),
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    // Bound before the runs start: a port in use fails here, naming the address.
    let osc = match options.osc {
        Some(address) => {
            let link = OscLink::start(address, &[]).map_err(|e| AppError::Window {
                context: "starting OSC",
                source: Box::new(e),
            })?;
            eprintln!("vplanet explore: OSC listening on {}", link.local_addr());
            Some(link)
        }
        None => None,
    };
    let sim = ExplorerSim::spawn(ExplorerSimOptions {
        runs: options.runs.clone(),
        threads: options.sim_threads,
        time_scale: options.time_scale,
        colormap: options.settings.colormap,
        history_budget_bytes: options.history_budget_bytes,
    })?;
    let mut app = ExplorerApp {
        options,
        sim: Some(sim),
        screen: None,
        console: ExplorerConsole::default(),
        frame: None,
        dome_stale: false,
        dome_drawn: None,
        presented: 0,
        dropped_commands: 0,
        sent_commands: 0,
        osc,
        osc_drained: 0,
        osc_marks: std::collections::VecDeque::new(),
        osc_applied: 0,
        error: None,
    };
    let ran = event_loop.run_app(&mut app).map_err(|e| AppError::Window {
        context: "running the event loop",
        source: Box::new(e),
    });
    // The GPU goes before the thread is joined (it may be waiting on the channel).
    app.screen = None;
    if let Some(sim) = &app.sim {
        while let Ok(status) = sim.status.try_recv() {
            app.console.set_status(status);
        }
    }
    eprintln!("{}", app.console.status().summary());
    let sim_error = app.sim.take().and_then(ExplorerSim::finish);
    ran?;
    if let Some(e) = app.error {
        return Err(e);
    }
    match sim_error {
        Some(e) => Err(AppError::Window {
            context: "running the explorer's simulation",
            source: e.into(),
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

impl ExplorerApp {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: AppError) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let [w, h] = self.options.size_px;
        let labels: Vec<String> = self
            .options
            .runs
            .iter()
            .map(|r| r.label.replace('\n', " "))
            .collect();
        let attrs = Window::default_attributes()
            .with_title(format!(
                "Virtual Planetarium — explorer: {}",
                labels.join(", ")
            ))
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(window_error("opening the explorer window"))?,
        );
        let (gpu, surface, _errors) = open_for_window(event_loop, window.clone())?;
        let dome = WindowSurface::with_surface(&gpu, window, surface, true)?;
        let mut renderer = DomeRenderer::new(&gpu.device, &gpu.queue, dome.config.format)?;
        renderer.set_settings(self.options.settings.clone())?;
        let console = if self.options.console {
            let [cw, ch] = CONSOLE_SIZE_PX;
            let window = Arc::new(
                event_loop
                    .create_window(
                        Window::default_attributes()
                            .with_title("Virtual Planetarium — explorer console")
                            .with_inner_size(PhysicalSize::new(cw, ch)),
                    )
                    .map_err(window_error("opening the explorer's console window"))?,
            );
            let surface = WindowSurface::new(&gpu, window.clone(), false)?;
            let layer = EguiLayer::new(&gpu, &window, surface.config.format);
            Some((surface, layer))
        } else {
            None
        };
        self.screen = Some(Screen {
            renderer,
            explorer: Explorer::new(self.options.layout),
            dome,
            console,
            gpu,
        });
        Ok(())
    }

    fn send(&mut self, command: PlayerCommand) {
        let sent = self.sim.as_ref().is_some_and(|s| s.send(command));
        if sent {
            self.sent_commands += 1;
        } else {
            self.dropped_commands += 1;
        }
    }

    /// Takes the newest status and frame, places and draws the dome, draws the
    /// console, presents both, and sends what the console asked for.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), AppError> {
        let mut newest = None;
        if let Some(sim) = &self.sim {
            while let Ok(status) = sim.status.try_recv() {
                self.console.set_status(status);
            }
            while let Ok(f) = sim.frames.try_recv() {
                if let Some(t) = f.thumbnails {
                    self.console.set_thumbnails(t);
                }
                newest = Some(f.data);
            }
        }
        let Some(screen) = self.screen.as_mut() else {
            return Ok(());
        };
        if let Some(frame) = newest {
            let particles = frame.particle_set();
            screen.explorer.upload(
                &mut screen.renderer,
                &screen.gpu.device,
                &screen.gpu.queue,
                &particles,
                &frame.clouds,
                frame.box_size,
                None,
            )?;
            self.frame = Some(frame);
            self.dome_stale = true;
        }
        let at_time = self
            .options
            .exit_at_time
            .zip(self.frame.as_ref())
            .is_some_and(|(t, f)| f.time >= t);
        let last = at_time
            || self
                .options
                .exit_after_frames
                .is_some_and(|n| self.presented + 1 >= n);
        let mut commands = Vec::new();
        if let Some((surface, layer)) = screen.console.as_mut() {
            let dir = self.options.screenshot_dir.as_deref().filter(|_| last);
            let console = &mut self.console;
            let dropped = self.dropped_commands;
            layer.draw(
                &screen.gpu,
                surface,
                |ui| {
                    if dropped > 0 {
                        console.note_dropped(dropped);
                    }
                    commands = console.ui(ui);
                },
                None,
                dir,
                None,
            )?;
        }
        // The dome is drawn when there is something new to show: a paused explorer
        // does not redraw the same particles (on a software adapter that would take
        // the cores from the runs).
        let refresh = self.dome_drawn.is_none_or(|t| t.elapsed() >= DOME_REFRESH);
        if (self.dome_stale || refresh)
            && self.frame.is_some()
            && let Some(texture) = screen.dome.acquire(&screen.gpu)
        {
            let view = texture
                .texture
                .create_view(&wgpu::TextureViewDescriptor::default());
            let size = screen.dome.size_px();
            screen
                .renderer
                .render(&screen.gpu.device, &screen.gpu.queue, &view, size)?;
            screen.dome.window.pre_present_notify();
            screen.gpu.queue.present(texture);
            self.dome_stale = false;
            self.dome_drawn = Some(std::time::Instant::now());
        } else if screen.console.is_none() {
            // Nothing presented paces this loop: do not spin.
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        if self.frame.is_some() {
            self.presented += 1;
            let due: Vec<PlayerCommand> = self
                .options
                .scripted
                .iter()
                .filter(|(at, _)| *at == self.presented)
                .map(|(_, c)| c.clone())
                .collect();
            commands.extend(due);
        }
        for c in commands {
            self.send(c);
        }
        self.osc_commands(event_loop);
        self.publish_osc();
        if at_time
            || self
                .options
                .exit_after_frames
                .is_some_and(|n| self.presented >= n)
        {
            event_loop.exit();
        }
        Ok(())
    }

    /// Forwards the commands OSC sent since the last frame (a quit exits the event
    /// loop); what the explorer has no use for is refused and counted.
    fn osc_commands(&mut self, event_loop: &ActiveEventLoop) {
        let Some(drained) = self.osc.as_ref().map(OscLink::drain) else {
            return;
        };
        for command in drained {
            let forward = match command {
                OscCommand::Explore(c) => Some(c),
                OscCommand::Pause => Some(PlayerCommand::Pause),
                OscCommand::Resume => Some(PlayerCommand::Play),
                OscCommand::Quit => {
                    event_loop.exit();
                    None
                }
                other => {
                    if let Some(link) = &self.osc {
                        link.refuse(&OscRejection::NotInThisMode {
                            address: format!("{other:?}"),
                            reason: "vplanet explore takes /vplanet/explore/*, pause, \
                                     resume, quit and status"
                                .into(),
                        });
                    }
                    None
                }
            };
            if let Some(c) = forward {
                self.send(c);
            }
            self.osc_drained += 1;
            self.osc_marks
                .push_back((self.sent_commands, self.osc_drained));
        }
    }

    /// What `/vplanet/status` and the feedback say: the shown (scrub) time, paused or
    /// not, and the runs with their δ as the preset's name ("explore: δ = 0.1, ...").
    fn publish_osc(&mut self) {
        let Some(link) = &self.osc else {
            return;
        };
        let s = self.console.status();
        while let Some(&(sent, drained)) = self.osc_marks.front() {
            if sent > s.commands_done {
                break;
            }
            self.osc_applied = drained;
            self.osc_marks.pop_front();
        }
        let labels: Vec<String> = s.runs.iter().map(|r| r.label.replace('\n', " ")).collect();
        link.publish_counted(OscStatus {
            sim_time: s.shown_time as f32,
            paused: !s.playing,
            preset: format!("explore: {}", labels.join(", ")),
            delta: s.runs.first().map_or(0.0, |r| r.delta),
            commands_applied: self.osc_applied,
            ..OscStatus::default()
        });
    }

    /// The explorer's keys; true when the key asks to quit.
    fn key(&mut self, event: &KeyEvent) -> bool {
        let status = self.console.status();
        let command = match &event.logical_key {
            Key::Named(NamedKey::Escape) => return true,
            Key::Character(c) if c.eq_ignore_ascii_case("q") => return true,
            Key::Named(NamedKey::Space) => Some(if status.playing {
                PlayerCommand::Pause
            } else {
                PlayerCommand::Play
            }),
            Key::Character(c) if c.eq_ignore_ascii_case("l") => Some(PlayerCommand::Live),
            Key::Named(NamedKey::ArrowLeft) => {
                Some(PlayerCommand::ScrubTo(status.shown_time - KEY_SCRUB))
            }
            Key::Named(NamedKey::ArrowRight) => {
                Some(PlayerCommand::ScrubTo(status.shown_time + KEY_SCRUB))
            }
            _ => None,
        };
        if let Some(c) = command {
            self.send(c);
        }
        false
    }
}

impl ApplicationHandler for ExplorerApp {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.screen.is_some() || self.error.is_some() {
            return;
        }
        if let Err(e) = self.open(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let Some(screen) = self.screen.as_mut() else {
            if matches!(event, WindowEvent::CloseRequested) {
                event_loop.exit();
            }
            return;
        };
        let on_console = screen
            .console
            .as_ref()
            .is_some_and(|(s, _)| s.window.id() == id);
        let mut console_has_keys = false;
        if on_console && let Some((surface, layer)) = screen.console.as_mut() {
            layer.on_window_event(&surface.window, &event);
            console_has_keys = layer.wants_keyboard_input();
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && !console_has_keys
                    && self.key(&event) =>
            {
                event_loop.exit();
            }
            WindowEvent::Resized(size) => {
                if let Some(screen) = self.screen.as_mut() {
                    match screen.console.as_mut() {
                        Some((s, _)) if on_console => s.resize(&screen.gpu, size),
                        _ => {
                            screen.dome.resize(&screen.gpu, size);
                            self.dome_stale = true;
                        }
                    }
                }
            }
            WindowEvent::RedrawRequested if !on_console => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(s) = &self.screen {
            s.dome.window.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.screen = None;
    }
}
