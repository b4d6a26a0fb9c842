//! The operator console (egui): simulation, dome, plots, export and help panels, and
//! the keyboard. It holds no window or GPU objects: it draws into any `egui::Ui` (the
//! console window, the single-window overlay, or a test harness).
//!
//! State in, intents out: the window layer feeds it the simulation's events
//! ([`Console::on_sim_event`], [`Console::on_state`]), its own measurements once per
//! frame ([`Console::set_window_state`]) and messages ([`Console::notify`]); the console
//! sends commands to the simulation through [`SimControl`] and returns what the window
//! must do as [`WindowAction`]s (fullscreen, export, quit, …). It depends on
//! [`crate::protocol`], never on the window layer (`src/app`).

pub mod dome;
pub mod export;
pub mod help;
pub mod keys;
pub mod plots;
pub mod remote;
pub mod show;
pub mod simulation;
mod state;

use egui::{Color32, RichText};

use crate::protocol::{PlaybackInfo, ShowSettings, SimCommand, SimControl, SimEvent, StepStats};
use crate::sim::Preset;
use crate::sim::config::builtin;

pub use export::{ExportFrom, ExportRequest, ExportStatus};
pub use keys::KeyAction;
pub use plots::History;
pub use remote::{Fade, OscPanel};
pub use state::{FrameStats, SimStatus, WindowAction, WindowState, gpu_error_banner};

/// Budget applied the first time the show runs on a software adapter.
pub const SOFTWARE_BUDGET: usize = 200_000;

/// The four paper presets on keys 1-4 (while a preset outside the two-arm family runs).
pub const PAPER_PRESETS: [&str; 4] = [
    "paper-delta-0.1",
    "paper-delta-0.3",
    "paper-delta-0.5",
    "paper-delta-0.8",
];

/// The two-arm family (the flagship's set-up at four δ) on keys 1-4 while one of it runs.
pub const TWO_ARMS_PRESETS: [&str; 4] = [
    "two-arms-delta-0.1",
    "two-arms-delta-0.3",
    "two-arms-delta-0.5",
    "two-arms-delta-0.8",
];

/// The presets on keys 1-4: δ = 0.1, 0.3, 0.5, 0.8 within the family of the running
/// preset (the two-arm flagship family, otherwise the paper's literal set-up). Like the δ
/// slider, which restarts the running preset with a new δ, the keys stay in the family.
pub fn family_presets(running: &str) -> &'static [&'static str; 4] {
    if running.trim_end_matches(".toml").starts_with("two-arms") {
        &TWO_ARMS_PRESETS
    } else {
        &PAPER_PRESETS
    }
}

/// The operator console's state.
pub struct Console {
    /// Persistent settings (dome look, console choices).
    settings: ShowSettings,
    /// Commands to the simulation.
    control: SimControl,
    /// Parameters of the next run (edited by the simulation panel).
    pub draft: Preset,
    /// Apply temperature changes live (no restart).
    temperature_live: bool,
    /// What the simulation reported.
    pub status: SimStatus,
    /// Diagnostics of this run and the previous one.
    history: History,
    /// What the window reported this frame.
    window: WindowState,
    /// Paused by the operator.
    pub paused: bool,
    /// Messages for the operator (bad settings file, errors), newest last.
    messages: Vec<String>,
    /// Presets the picker offers.
    preset_names: Vec<String>,
    /// Single-window mode: panels over the dome view.
    single_window: bool,
    /// The quit confirmation is open.
    pub confirm_quit: bool,
    /// The help window is open.
    help_open: bool,
    /// The plots window is open (single-window mode).
    plots_open: bool,
    /// A fade in progress (buttons or OSC).
    fade_target: Option<Fade>,
    /// Playing a snapshot sequence (`vplanet show --snapshots`) instead of simulating:
    /// the simulation's parameters do not apply (their controls are disabled), Restart
    /// goes back to the first snapshot, Step to the next snapshot.
    pub snapshot_mode: bool,
    /// The sequence being played, once the playback thread has opened it.
    playback: Option<PlaybackInfo>,
    /// The live show (`vplanet show --show`), if one is loaded.
    show: Option<Box<show::ShowPanel>>,
    actions: Vec<WindowAction>,
}

impl Console {
    /// A console for `draft` (the preset the show starts with) sending to `control`.
    pub fn new(settings: ShowSettings, control: SimControl, draft: Preset) -> Self {
        let mut preset_names: Vec<String> = builtin().iter().map(|b| b.name.to_string()).collect();
        // Extra presets in ./presets that are not built in.
        if let Ok(dir) = std::fs::read_dir("presets") {
            let mut extra: Vec<String> = dir
                .filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter(|p| {
                    p.file_stem()
                        .is_some_and(|s| !preset_names.iter().any(|n| n.as_str() == s))
                })
                .map(|p| p.display().to_string())
                .collect();
            extra.sort();
            preset_names.extend(extra);
        }
        Self {
            settings,
            control,
            draft,
            temperature_live: true,
            status: SimStatus::default(),
            history: History::default(),
            window: WindowState::default(),
            paused: false,
            messages: Vec::new(),
            preset_names,
            single_window: false,
            confirm_quit: false,
            help_open: false,
            plots_open: false,
            fade_target: None,
            snapshot_mode: false,
            playback: None,
            show: None,
            actions: Vec::new(),
        }
    }

    /// Sets up the console of a show that is starting: one window or two, simulating or
    /// playing snapshots; the first run is being built.
    pub fn for_show(mut self, single_window: bool, snapshot_mode: bool) -> Self {
        self.single_window = single_window;
        self.snapshot_mode = snapshot_mode;
        self.status.generating = true;
        self
    }

    /// The settings as the operator has them now (the window renders with them and
    /// saves them).
    pub fn settings(&self) -> &ShowSettings {
        &self.settings
    }

    /// Shows a message to the operator (newest on top).
    pub fn notify(&mut self, message: impl Into<String>) {
        self.messages.push(message.into());
    }

    /// The window's measurements, preview image and export status for this frame.
    pub fn set_window_state(&mut self, state: WindowState) {
        self.window = state;
    }

    /// The adapter is known: on a software rasteriser the rendered-particle budget is
    /// lowered to [`SOFTWARE_BUDGET`], once (an operator's later choice is kept).
    pub fn on_adapter(&mut self, software: bool) {
        let c = &mut self.settings.console;
        if software && !c.budget_set_for_software {
            c.particle_budget = SOFTWARE_BUDGET;
            c.budget_set_for_software = true;
        }
    }

    /// The operator closed the console window: ask before quitting.
    pub fn ask_quit(&mut self) {
        self.confirm_quit = true;
    }

    /// Takes the window actions requested since the last call.
    pub fn take_actions(&mut self) -> Vec<WindowAction> {
        std::mem::take(&mut self.actions)
    }

    /// Queues a window action.
    pub fn push_action(&mut self, a: WindowAction) {
        self.actions.push(a);
    }

    /// Restarts the simulation from the draft's initial conditions.
    pub fn restart(&mut self) {
        self.control
            .send(SimCommand::Restart(Box::new(self.draft.clone())));
        self.status.generating = true;
    }

    /// Loads a preset (built-in name or path) into the draft and restarts.
    pub fn load_preset(&mut self, name: &str) {
        match Preset::load(name, &[]) {
            Ok(p) => {
                self.draft = p;
                self.settings.console.preset = name.to_string();
                self.restart();
            }
            Err(e) => self.messages.push(e.to_string()),
        }
    }

    /// Pauses or resumes.
    pub fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
        self.control.send(SimCommand::Pause(paused));
    }

    /// Applies a keyboard command (from the console or the dome window).
    pub fn apply_key(&mut self, key: KeyAction) {
        match key {
            KeyAction::TogglePause => self.set_paused(!self.paused),
            KeyAction::Restart => self.restart(),
            KeyAction::ToggleFullscreen => self.actions.push(WindowAction::ToggleDomeFullscreen),
            KeyAction::TogglePanels => {
                let c = &mut self.settings.console;
                c.panels_visible = !c.panels_visible;
            }
            KeyAction::PaperPreset(_) if self.snapshot_mode => self
                .messages
                .push("playing snapshots: presets do not apply (keys 1-4)".into()),
            KeyAction::PaperPreset(i) => {
                let running = self.settings.console.preset.clone();
                if let Some(name) = family_presets(&running).get(i) {
                    self.load_preset(name);
                }
            }
            KeyAction::Orbit { yaw_deg, pitch_deg } => {
                let d = &mut self.settings.dome;
                d.orbit_yaw_deg = (d.orbit_yaw_deg + yaw_deg).rem_euclid(360.0);
                d.orbit_pitch_deg = (d.orbit_pitch_deg + pitch_deg).clamp(-89.0, 89.0);
            }
            KeyAction::Zoom(f) => {
                let d = &mut self.settings.dome;
                d.distance_box_sides = (d.distance_box_sides * f).clamp(0.05, 20.0);
                d.framing_radius_deg = (d.framing_radius_deg / f).clamp(2.0, 80.0);
            }
            KeyAction::CycleView => {
                let d = &mut self.settings.dome;
                d.view_axis = d.view_axis.next();
            }
            KeyAction::ToggleRangeFreeze => {
                let d = &mut self.settings.dome;
                d.freeze_range = !d.freeze_range;
            }
        }
    }

    /// Takes one event from the simulation thread.
    pub fn on_sim_event(&mut self, e: SimEvent) {
        match e {
            SimEvent::Generating { generation, preset } => {
                self.status.generation = generation;
                self.status.generating = true;
                self.status.error = None;
                self.history.start_run(generation, run_label(&preset));
                self.status.running = Some(*preset);
            }
            SimEvent::Started {
                generation,
                particles,
                grid,
                generate_ms,
            } => {
                if generation == self.status.generation {
                    self.status.generating = false;
                    self.status.particles = particles;
                    self.status.grid = grid;
                    self.status.generate_ms = generate_ms;
                }
            }
            SimEvent::Diagnostics {
                generation,
                diagnostics,
            } => self.history.push(generation, diagnostics),
            SimEvent::TemperatureSet(value) => {
                // The value is read by the running model: T, or S for adiabatic runs.
                if let Some(p) = &mut self.status.running {
                    match p.simulation.model {
                        crate::sim::Model::Adiabatic => p.simulation.entropy = value,
                        _ => p.simulation.temperature = value,
                    }
                }
            }
            SimEvent::Playback { generation, info } => {
                if generation != self.status.generation {
                    self.history.start_run(generation, "snapshots".into());
                }
                self.status.generation = generation;
                self.status.generating = false;
                self.status.error = None;
                self.status.particles = info.counts.iter().sum();
                self.status.grid = [0; 3];
                self.playback = Some(*info);
            }
            SimEvent::Warning(message) => self.messages.push(message),
            SimEvent::Paused(p) => self.status.paused = p,
            SimEvent::Error {
                generation,
                message,
            } => {
                // (A sequence that cannot be opened has no run yet: loading is over.)
                if generation == self.status.generation || self.snapshot_mode {
                    self.status.generating = false;
                }
                self.messages.push(format!(
                    "{}: {message}",
                    if self.snapshot_mode {
                        "playback"
                    } else {
                        "simulation"
                    }
                ));
                self.status.error = Some(message);
            }
        }
    }

    /// Records the newest published state's time, steps and timings.
    pub fn on_state(&mut self, time: f64, step: u64, stats: StepStats) {
        self.status.time = time;
        self.status.step = step;
        self.status.stats = stats;
    }

    /// Reads the console's keys (when no text field has focus), with the same table as
    /// the dome window ([`keys::KEY_BINDINGS`]); held arrows orbit continuously.
    fn keys(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() || self.confirm_quit {
            return;
        }
        let (pressed, held, dt) = ctx.input(|i| {
            let down = |name: &str| egui::Key::from_name(name).is_some_and(|k| i.key_down(k));
            let pressed: Vec<KeyAction> = keys::KEY_BINDINGS
                .iter()
                .filter(|(name, _)| egui::Key::from_name(name).is_some_and(|k| i.key_pressed(k)))
                .map(|(_, a)| *a)
                .collect();
            let mut held = [0.0f32; 2];
            for (name, dir) in keys::ORBIT_KEYS {
                if down(name) {
                    held[0] += dir[0];
                    held[1] += dir[1];
                }
            }
            (pressed, held, i.stable_dt.min(0.1))
        });
        for a in pressed {
            self.apply_key(a);
        }
        if held != [0.0, 0.0] {
            self.apply_key(KeyAction::Orbit {
                yaw_deg: held[0] * keys::ORBIT_DEG_PER_S * dt,
                pitch_deg: held[1] * keys::ORBIT_DEG_PER_S * dt,
            });
            ctx.request_repaint();
        }
    }

    /// Draws the whole console into `ui` (the root of a window or harness).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.keys(&ctx);
        self.control.flush();
        if self.advance_fade(ctx.input(|i| i.stable_dt).min(0.1)) {
            ctx.request_repaint();
        }

        self.top_bar_ui(ui);
        let panels = !self.single_window || self.settings.console.panels_visible;
        if panels {
            egui::Panel::left("simulation panel")
                .resizable(true)
                .default_size(310.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        show::show_ui(self, ui);
                        simulation::simulation_ui(self, ui);
                        ui.add_space(8.0);
                        export::export_ui(self, ui);
                    });
                });
            egui::Panel::right("dome panel")
                .resizable(true)
                .default_size(290.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        dome::dome_ui(self, ui);
                        ui.add_space(8.0);
                        help::keys_ui(ui);
                    });
                });
        }
        if self.single_window {
            egui::CentralPanel::no_frame().show(ui, |ui| {
                self.orbit_area_ui(ui, ui.max_rect());
            });
            if self.plots_open {
                let mut open = true;
                egui::Window::new("Plots")
                    .open(&mut open)
                    .default_size([640.0, 420.0])
                    .show(&ctx, |ui| plots::plots_ui(&self.history, ui));
                self.plots_open = open;
            }
        } else {
            egui::Panel::bottom("plots panel")
                .resizable(true)
                .default_size(300.0)
                .show(ui, |ui| plots::plots_ui(&self.history, ui));
            egui::CentralPanel::default_margins().show(ui, |ui| self.preview_ui(ui));
        }
        if self.help_open {
            let mut open = true;
            egui::Window::new("Keys")
                .open(&mut open)
                .show(&ctx, help::keys_ui);
            self.help_open = open;
        }
        self.quit_dialog_ui(&ctx);
    }

    fn top_bar_ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::top("top bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(RichText::new("VIRTUAL PLANETARIUM").strong().size(15.0));
                ui.separator();
                let (text, colour) = if self.status.error.is_some() {
                    ("ERROR", Color32::from_rgb(230, 80, 70))
                } else if self.status.generating && self.snapshot_mode {
                    ("LOADING", Color32::from_rgb(240, 190, 60))
                } else if self.status.generating {
                    ("GENERATING", Color32::from_rgb(240, 190, 60))
                } else if self.paused {
                    ("PAUSED", Color32::from_rgb(120, 170, 240))
                } else if self.snapshot_mode {
                    ("PLAYING SNAPSHOTS", Color32::from_rgb(90, 200, 120))
                } else {
                    ("RUNNING", Color32::from_rgb(90, 200, 120))
                };
                ui.label(RichText::new(text).strong().color(colour));
                ui.separator();
                ui.monospace(format!(
                    "t = {:8.4}  shown {:8.4}",
                    self.status.time, self.window.frame.display_time
                ));
                ui.separator();
                ui.monospace(format!(
                    "frame {:6.1} ms  dome {:6.1} ms",
                    self.window.frame.frame_ms, self.window.frame.dome_ms
                ));
                ui.separator();
                ui.label(format!("fade {:.0} %", self.settings.dome.fade * 100.0));
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    if ui.button("Quit…").clicked() {
                        self.confirm_quit = true;
                    }
                    if ui.button("Keys").clicked() {
                        self.help_open = !self.help_open;
                    }
                    if self.single_window && ui.button("Plots").clicked() {
                        self.plots_open = !self.plots_open;
                    }
                    if !self.single_window
                        && !self.window.frame.dome_open
                        && ui.button("Open dome window").clicked()
                    {
                        self.actions.push(WindowAction::OpenDomeWindow);
                    }
                    ui.label(
                        RichText::new(&self.window.frame.adapter)
                            .small()
                            .color(Color32::GRAY),
                    );
                });
            });
            if self.window.frame.gpu_errors > 0 {
                ui.horizontal(|ui| {
                    ui.label(
                        RichText::new(gpu_error_banner(&self.window.frame))
                            .strong()
                            .color(Color32::WHITE)
                            .background_color(Color32::from_rgb(170, 30, 30)),
                    );
                });
            }
            if let Some(m) = self.messages.last().cloned() {
                ui.horizontal(|ui| {
                    ui.label(RichText::new(m).color(Color32::from_rgb(240, 190, 60)));
                    if ui.small_button("dismiss").clicked() {
                        self.messages.clear();
                    }
                });
            }
        });
    }

    /// The dome preview (the dome window's own image), with drag to orbit and scroll
    /// to zoom.
    fn preview_ui(&mut self, ui: &mut egui::Ui) {
        let avail = ui.available_size();
        let [w, h] = self.window.frame.dome_size_px;
        let aspect = if w > 0 && h > 0 {
            w as f32 / h as f32
        } else {
            1.0
        };
        let mut size = egui::vec2(avail.x, avail.x / aspect);
        if size.y > avail.y {
            size = egui::vec2(avail.y * aspect, avail.y);
        }
        ui.vertical_centered(|ui| {
            let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
            ui.painter().rect_filled(rect, 0.0, Color32::BLACK);
            if let Some(id) = self.window.preview {
                ui.painter().image(
                    id,
                    rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    Color32::WHITE,
                );
            } else {
                ui.painter().text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    "no dome image",
                    egui::FontId::proportional(14.0),
                    Color32::GRAY,
                );
            }
            if self.status.generating {
                ui.painter().text(
                    rect.left_top() + egui::vec2(8.0, 8.0),
                    egui::Align2::LEFT_TOP,
                    if self.snapshot_mode {
                        "loading snapshots…"
                    } else {
                        "generating initial conditions…"
                    },
                    egui::FontId::proportional(14.0),
                    Color32::from_rgb(240, 190, 60),
                );
            }
            self.orbit_area_ui(ui, rect);
        });
    }

    fn orbit_area_ui(&mut self, ui: &mut egui::Ui, rect: egui::Rect) {
        let r = ui.interact(rect, ui.scope_id().with("orbit area"), egui::Sense::drag());
        if r.dragged() {
            let d = r.drag_delta();
            self.apply_key(KeyAction::Orbit {
                yaw_deg: -d.x * 0.3,
                pitch_deg: d.y * 0.3,
            });
        }
        if r.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.apply_key(KeyAction::Zoom((-scroll * 0.002).exp()));
            }
        }
    }

    fn quit_dialog_ui(&mut self, ctx: &egui::Context) {
        if !self.confirm_quit {
            return;
        }
        let r = egui::Modal::new(egui::Id::unique("quit dialog")).show(ctx, |ui| {
            ui.set_width(300.0);
            ui.heading("Quit the show?");
            ui.label("The dome output closes and the simulation stops.");
            if self.window.export.running {
                ui.label(
                    RichText::new("An export is running and will be cancelled.")
                        .color(Color32::from_rgb(240, 190, 60)),
                );
            }
            ui.add_space(8.0);
            ui.horizontal(|ui| {
                if ui.button("Quit").clicked() {
                    self.actions.push(WindowAction::Quit);
                }
                if ui.button("Cancel").clicked() {
                    self.confirm_quit = false;
                }
            });
        });
        if r.should_close() {
            self.confirm_quit = false;
        }
    }
}

/// A short label of a run for plot legends: preset name and δ.
pub fn run_label(p: &Preset) -> String {
    let source = p.source_name.trim_end_matches(" (with --set overrides)");
    let name = match source.strip_prefix("preset '") {
        Some(rest) => rest.trim_end_matches('\'').to_string(),
        None => std::path::Path::new(source)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| source.to_string()),
    };
    format!("{name}, δ = {:.2}", p.initial.dispersion)
}
