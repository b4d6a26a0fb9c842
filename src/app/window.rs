//! The winit application of `vplanet show` (`ShowApp`): the dome output window, the
//! operator console window (or one window with both), and the frame loop that ties the
//! simulation, the renderer and egui together on the main thread.
//!
//! One frame: drain simulation events → take the newest published state (never waits)
//! → advance the display clock → interpolate positions → upload and render the dome
//! image once ([`super::dome_view`]) → blit it onto the dome window → hand the console
//! its state and draw it (its preview shows the same image) → carry out the console's
//! intents ([`WindowAction`]) → present.
//!
//! The application is made of parts, one job each: `Screens` (device, dome image,
//! windows, the console's egui layer), `SimLink` (the thread that feeds the show,
//! keyframes and display clock), `ConsoleExport` (the export panel's job),
//! `SettingsFile` (saving the settings), `Frames` (frame counts and `--frame-log`) and
//! `Ending` (quit, signals, the first error); the console itself ([`Console`]) and the
//! `--osc`, `--web` and `--show` hooks.

mod console_export;
mod screens;
mod settings_file;
mod sim_link;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::WindowId;

use super::frame_log::{FrameLog, FrameRow, smooth_frame_times};
use super::live_show::ShowHook;
use super::startup::{load_settings, spawn_source};
use super::window_keys::key_action;
use super::{AppError, ShowOptions};
use crate::protocol::SimCommand;
use crate::ui::{Console, Intent, WindowAction, WindowState};
use console_export::ConsoleExport;
use screens::{Screens, Which};
use settings_file::SettingsFile;
use sim_link::SimLink;

/// Frame counts and the `--frame-log`.
struct Frames {
    /// When the last frame started.
    last: Instant,
    /// Frames drawn.
    index: u64,
    /// Frames that showed a simulation state (for `--exit-after-frames`).
    shown: u64,
    /// `--frame-log`: one CSV row per frame.
    log: Option<FrameLog>,
}

/// How the show ends: the Quit dialog, a signal, the last frame of a test, or the
/// first error (which `run` returns).
struct Ending {
    /// The event loop was asked to exit.
    done: bool,
    /// The first error that ended the show.
    error: Option<AppError>,
    /// Set by SIGINT/SIGTERM/SIGHUP (see [`super::signals`]).
    quit_signal: Arc<AtomicBool>,
}

impl Ending {
    /// Ends the show.
    fn quit(&mut self, event_loop: &ActiveEventLoop) {
        self.done = true;
        event_loop.exit();
    }

    /// Ends the show with `e` (the first error is the one kept).
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: AppError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        self.quit(event_loop);
    }

    /// Quits when SIGINT, SIGTERM or SIGHUP has arrived: settings are saved and the show
    /// exits 0 through the same path as the Quit dialog.
    fn quit_on_signal(&mut self, event_loop: &ActiveEventLoop) {
        if !self.done && self.quit_signal.load(Ordering::SeqCst) {
            eprintln!("vplanet show: quit signal received; saving settings and exiting");
            self.quit(event_loop);
        }
    }
}

/// The show's winit application.
struct ShowApp {
    options: ShowOptions,
    /// Device, dome image, windows and the console's egui layer.
    screens: Screens,
    /// Warnings of the start (settings file), printed after the adapter line.
    startup_warnings: Vec<String>,
    /// The thread that feeds the show, keyframes and display clock.
    sim: SimLink,
    /// The operator console.
    console: Console,
    /// What the console is shown of the window layer.
    window_state: WindowState,
    /// The export panel's job.
    export: ConsoleExport,
    frames: Frames,
    settings_file: SettingsFile,
    /// `--osc`: the listener, drained every frame ([`super::remote`]).
    osc: Option<crate::osc::OscLink>,
    /// `--web`: the web remote, drained every frame ([`super::web`]).
    web: Option<super::web::WebHook>,
    /// `--show`: the live show's log and exit time ([`super::live_show`]).
    show_hook: Option<ShowHook>,
    /// `--chase artnet|mtc`: the receiver of the external clock, drained every frame.
    timecode: Option<crate::osc::timecode::TimecodeReceiver>,
    /// The show time reached `--exit-after-show-s`.
    show_done: bool,
    ending: Ending,
}

/// Runs the show's event loop (called by [`super::run`] once a display is known).
pub fn run(mut options: ShowOptions) -> Result<(), AppError> {
    let live_show = options.show.take();
    let timecode = match live_show.as_ref().and_then(|l| l.timecode.as_ref()) {
        Some(input) => Some(input.start()?),
        None => None,
    };
    let event_loop = EventLoop::new().map_err(|e| AppError::NoDisplay {
        reason: e.to_string(),
        export_args: options.export_hint(),
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let quit_signal = super::signals::quit_flag()?;

    let (settings_path, settings, messages) = load_settings(&options);
    let osc = options
        .osc
        .map(|a| super::remote::start(a, &options.osc_feedback))
        .transpose()?;
    let web = options.web.as_ref().map(super::web::start).transpose()?;
    let handle = spawn_source(&options, &settings)?;
    let mut console = Console::new(
        settings.clone(),
        handle.control.clone_sender(),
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
    let sim = SimLink::new(handle, settings.console.sim_seconds_per_second);
    let mut app = ShowApp {
        options,
        screens: Screens::default(),
        startup_warnings,
        sim,
        console,
        window_state: WindowState::default(),
        export: ConsoleExport::default(),
        frames: Frames {
            last: Instant::now(),
            index: 0,
            shown: 0,
            log: frame_log,
        },
        settings_file: SettingsFile::new(settings_path, settings),
        osc,
        web,
        show_hook,
        timecode,
        show_done: false,
        ending: Ending {
            done: false,
            error: None,
            quit_signal,
        },
    };
    let ran = event_loop.run_app(&mut app).map_err(|e| AppError::Window {
        context: "running the event loop",
        source: Box::new(e),
    });
    app.settings_file.save(&mut app.console);
    let error = app.ending.error.take();
    let (gpu_error_count, gpu_error_last) = app.screens.gpu_errors();
    // The GPU side went in `exiting`, or never existed when the loop failed early.
    // Dropping the application joins the simulation thread (and its pool) and any
    // export started from the console.
    app.screens.release();
    drop(app);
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

impl ShowApp {
    /// Carries out what the console asked for this frame.
    fn window_actions(&mut self, event_loop: &ActiveEventLoop) {
        for a in self.console.take_actions() {
            match a {
                WindowAction::Quit => self.ending.quit(event_loop),
                WindowAction::OpenDomeWindow => {
                    if !self.screens.dome_window_open()
                        && !self.options.single_window
                        && let Err(e) = self.screens.open_dome_window(
                            event_loop,
                            &self.options,
                            &self.console,
                            &mut self.window_state.frame,
                        )
                    {
                        self.console.notify(e.to_string());
                    }
                }
                WindowAction::ToggleDomeFullscreen => self.screens.toggle_fullscreen(
                    event_loop,
                    self.options.single_window,
                    &self.console,
                ),
                WindowAction::SetDomeMonitor(m) => {
                    self.screens.set_dome_monitor(event_loop, m, &self.console)
                }
                WindowAction::BudgetChanged => {
                    let budget = self.console.settings().console.particle_budget;
                    self.sim.resample(budget);
                    self.screens.invalidate_upload();
                }
                WindowAction::StartExport(request) => self.export.start(*request, &mut self.sim),
                WindowAction::CancelExport => self.export.cancel(),
            }
        }
    }

    /// One frame of the show.
    fn frame(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        let wall_s = now.duration_since(self.frames.last).as_secs_f64();
        self.frames.last = now;
        let work_start = Instant::now();

        // The chased clock's samples, then the show: its time scale sets this frame's
        // speed.
        if let Some(r) = &self.timecode {
            let samples: Vec<(f64, Instant)> =
                r.drain().into_iter().map(|s| (s.time_s, s.at)).collect();
            self.console.chase_samples(&samples);
            self.window_state.timecode = Some((r.origin.clone(), r.counts()));
        }
        if let Some(h) = &mut self.show_hook {
            let shown = self.sim.playback.newest().is_some();
            self.show_done |= h.frame(&mut self.console, wall_s, shown);
        }
        let t = self.sim.take(&mut self.console, wall_s, now);
        self.window_state.frame.display_time = t;
        if let Some(link) = &self.osc {
            super::remote::apply(link, &mut self.console, t, &mut self.window_state);
        }
        if let Some(web) = &mut self.web {
            web.apply(&mut self.console, t, &mut self.window_state);
        }

        if self.options.debug_gpu_error_at_frame == Some(self.frames.index) {
            self.screens.provoke_validation_error();
        }
        // The dome image, rendered once.
        let dome_start = Instant::now();
        let rendered = self
            .screens
            .render_dome(
                &self.options,
                &mut self.console,
                &self.sim.playback,
                &mut self.window_state,
            )
            .unwrap_or_else(|e| {
                self.console.notify(e.to_string());
                false
            });
        let dome_ms = dome_start.elapsed().as_secs_f64() * 1e3;
        if let (Some(web), Some((gpu, image))) = (&mut self.web, self.screens.dome_image()) {
            web.preview(gpu, image);
        }
        self.screens.present_dome_window();
        let dome_window_ms = work_start.elapsed().as_secs_f64() * 1e3 - dome_ms;

        // Console window (or the single window: dome image under the panels).
        // Frames are counted from the first one that shows a simulation state.
        if self.sim.playback.newest().is_some() {
            self.frames.shown += 1;
        }
        let last = self.show_done
            || self
                .options
                .exit_after_frames
                .is_some_and(|n| self.frames.shown >= n);
        self.window_state.export = self.export.status();
        self.screens
            .record_gpu_errors(&mut self.window_state.frame, self.frames.index);
        self.console.set_window_state(self.window_state.clone());
        if let Err(e) = self
            .screens
            .draw_console(&self.options, &mut self.console, last)
        {
            self.console.notify(e.to_string());
        }
        self.window_actions(event_loop);

        let work_ms = work_start.elapsed().as_secs_f64() * 1e3;
        let f = &mut self.window_state.frame;
        smooth_frame_times(f, wall_s * 1e3, rendered.then_some(dome_ms));
        if let Some(log) = &mut self.frames.log {
            log.write(&FrameRow {
                frame: self.frames.index,
                wall_ms: wall_s * 1e3,
                frame_work_ms: work_ms,
                dome_ms,
                dome_window_ms,
                console_ms: work_ms - dome_ms - dome_window_ms,
                display_time: t,
                newest_sim_time: self.sim.playback.newest_time().unwrap_or(0.0),
                steps_per_s: self.console.status().stats.steps_per_s,
                drawn: f.drawn_particles,
                dome_w: f.dome_size_px[0],
                dome_h: f.dome_size_px[1],
            });
        }
        self.settings_file.save_when_due(&mut self.console);
        self.frames.index += 1;
        if last {
            if let Some(log) = &mut self.frames.log {
                log.flush();
            }
            self.ending.quit(event_loop);
        }
    }

    fn sim_crashed(&self) -> bool {
        !self.ending.done && !self.sim.is_running()
    }
}

impl ApplicationHandler for ShowApp {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.screens.started() || self.ending.done {
            return;
        }
        let warnings = std::mem::take(&mut self.startup_warnings);
        let started = self.screens.start(
            event_loop,
            &self.options,
            &mut self.console,
            &mut self.window_state.frame,
            warnings,
        );
        match started {
            Ok(()) => self.frames.last = Instant::now(),
            Err(e) => self.ending.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, id: WindowId, event: WindowEvent) {
        let which = self.screens.which(id);
        if which == Which::Console {
            self.screens.console_event(&event);
        }
        match event {
            // Closing the console asks first.
            WindowEvent::CloseRequested if which == Which::Console => self.console.ask_quit(),
            WindowEvent::CloseRequested if which == Which::Dome => {
                self.screens.close_dome_window(&mut self.window_state.frame);
            }
            WindowEvent::Resized(size) => self.screens.resize(which, size),
            WindowEvent::KeyboardInput { event, .. } if which == Which::Dome => {
                if let Some(a) = key_action(&event) {
                    self.console.apply(Intent::Key(a));
                }
            }
            WindowEvent::RedrawRequested if which == Which::Console && !self.ending.done => {
                self.frame(event_loop);
            }
            _ => {}
        }
        if self.sim_crashed() {
            self.ending.fail(
                event_loop,
                AppError::Window {
                    context: "running the show",
                    source: "the simulation thread stopped unexpectedly".into(),
                },
            );
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.ending.quit_on_signal(event_loop);
        if !self.ending.done {
            self.screens.request_redraw();
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.sim.send(SimCommand::Shutdown);
        // The web server stops, and its preview read-back goes before the GPU.
        self.web = None;
        self.screens.release();
    }
}
