//! The operator console (egui): the top bar, the show, simulation, export, dome and
//! plots panels, the preview and the keyboard. It holds no window or GPU objects: it
//! draws into any `egui::Ui` (the console window, the single-window overlay, or a test
//! harness).
//!
//! Each panel is a struct that owns its own state and draws with
//! `ui(&mut self, ui, &View) -> Vec<Intent>`: it reads the console's [`View`] and
//! returns the [`Intent`]s it raises, which [`Console::apply`] carries out (as it does
//! the keys', OSC's and a live show's). State in, intents out: the window layer feeds
//! the console the simulation's events ([`Console::on_sim_event`],
//! [`Console::on_state`]), its own measurements once per frame
//! ([`Console::set_window_state`]) and messages ([`Console::notify`]); the console sends
//! commands to the simulation through [`SimControl`] and returns what the window must
//! do as [`WindowAction`]s (fullscreen, export, quit, …). It depends on
//! [`crate::protocol`], never on the window layer (`src/app`).

pub mod dome;
pub mod explorer;
pub mod export;
pub mod help;
mod intent;
pub mod keys;
pub mod plots;
mod preview;
pub mod remote;
pub mod show;
pub mod simulation;
mod state;
mod top_bar;
mod view;

use crate::protocol::{ShowSettings, SimCommand, SimControl, SimEvent, StepStats};
use crate::sim::Preset;

pub use dome::DomePanel;
pub use export::{ExportFrom, ExportPanel, ExportRequest, ExportStatus};
pub use intent::Intent;
pub use keys::KeyAction;
pub use plots::History;
pub use remote::{Fade, OscPanel, WebPanel};
pub use show::{ShowCommandError, ShowPanel};
pub use simulation::SimulationPanel;
pub use state::{FrameStats, SimStatus, WindowAction, WindowState, gpu_error_banner};
pub use top_bar::TopBar;
pub use view::View;

/// Budget applied the first time the show runs on a software adapter. Measured at 1024²
/// on lavapipe (docs/performance.md, "Sprites"): the CPU sprite path (`auto` there)
/// draws 500k particles in 240 ms, less than the triangles took for 200k (365 ms).
pub const SOFTWARE_BUDGET: usize = 500_000;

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

/// The operator console: the state the panels read ([`View`]), the panels, and the
/// intents' ends (the simulation's command channel, the window's actions).
pub struct Console {
    /// What every panel reads: settings, draft, the simulation's and the window's
    /// reports, messages.
    view: View,
    /// Commands to the simulation.
    control: SimControl,
    /// Requests to the window layer, taken once per frame.
    actions: Vec<WindowAction>,
    /// The top bar, with the help window and the quit dialog.
    top_bar: TopBar,
    /// The simulation panel.
    simulation: SimulationPanel,
    /// The export panel.
    export: ExportPanel,
    /// The dome panel.
    dome: DomePanel,
    /// The plots: diagnostics of this run and the previous one.
    history: History,
    /// The show panel with its live show (`vplanet show --show`), if one is loaded.
    show: Option<Box<ShowPanel>>,
}

impl Console {
    /// A console for `draft` (the preset the show starts with) sending to `control`.
    pub fn new(settings: ShowSettings, control: SimControl, draft: Preset) -> Self {
        Self {
            view: View::new(settings, draft),
            control,
            actions: Vec::new(),
            top_bar: TopBar::default(),
            simulation: SimulationPanel::new(),
            export: ExportPanel,
            dome: DomePanel,
            history: History::default(),
            show: None,
        }
    }

    /// Sets up the console of a show that is starting: one window or two, simulating or
    /// playing snapshots; the first run is being built.
    pub fn for_show(mut self, single_window: bool, snapshot_mode: bool) -> Self {
        self.view.single_window = single_window;
        self.view.snapshot_mode = snapshot_mode;
        self.view.status.generating = true;
        self
    }

    /// The settings as the operator has them now (the window renders with them and
    /// saves them).
    pub fn settings(&self) -> &ShowSettings {
        &self.view.settings
    }

    /// The parameters of the next run.
    pub fn draft(&self) -> &Preset {
        &self.view.draft
    }

    /// What the simulation reported last.
    pub fn status(&self) -> &SimStatus {
        &self.view.status
    }

    /// Paused by the operator.
    pub fn paused(&self) -> bool {
        self.view.paused
    }

    /// Shows a message to the operator (newest on top).
    pub fn notify(&mut self, message: impl Into<String>) {
        self.view.messages.push(message.into());
    }

    /// The window's measurements, preview image and export status for this frame.
    pub fn set_window_state(&mut self, state: WindowState) {
        self.view.window = state;
    }

    /// The adapter is known: on a software rasteriser the rendered-particle budget is
    /// lowered to [`SOFTWARE_BUDGET`], once (an operator's later choice is kept).
    pub fn on_adapter(&mut self, software: bool) {
        let c = &mut self.view.settings.console;
        if software && !c.budget_set_for_software {
            c.particle_budget = SOFTWARE_BUDGET;
            c.budget_set_for_software = true;
        }
    }

    /// The operator closed the console window: ask before quitting.
    pub fn ask_quit(&mut self) {
        self.top_bar.ask_quit();
    }

    /// Takes the window actions requested since the last call.
    pub fn take_actions(&mut self) -> Vec<WindowAction> {
        std::mem::take(&mut self.actions)
    }

    /// Restarts the simulation from the draft's initial conditions.
    pub fn restart(&mut self) {
        self.control
            .send(SimCommand::Restart(Box::new(self.view.draft.clone())));
        self.view.status.generating = true;
    }

    /// Runs the explorer's `runs` side by side in place of the run (the next restart
    /// goes back to one run, of the draft).
    pub fn explore(&mut self, runs: Vec<crate::sim::ensemble::RunSpec>) {
        self.control.send(SimCommand::Explore(Box::new(runs)));
        self.view.status.generating = true;
    }

    /// Loads a preset (built-in name or path) into the draft and restarts.
    pub fn load_preset(&mut self, name: &str) {
        match Preset::load(name, &[]) {
            Ok(p) => {
                self.view.draft = p;
                self.view.settings.console.preset = name.to_string();
                self.restart();
            }
            Err(e) => self.notify(e.to_string()),
        }
    }

    /// Pauses or resumes.
    pub fn set_paused(&mut self, paused: bool) {
        self.view.paused = paused;
        self.control.send(SimCommand::Pause(paused));
    }

    /// Applies a keyboard command (from the console or the dome window).
    pub fn apply_key(&mut self, key: KeyAction) {
        match key {
            KeyAction::TogglePause => self.set_paused(!self.view.paused),
            KeyAction::Restart => self.restart(),
            KeyAction::ToggleFullscreen => self.actions.push(WindowAction::ToggleDomeFullscreen),
            KeyAction::TogglePanels => {
                let c = &mut self.view.settings.console;
                c.panels_visible = !c.panels_visible;
            }
            KeyAction::PaperPreset(_) if self.view.snapshot_mode => {
                self.notify("playing snapshots: presets do not apply (keys 1-4)")
            }
            KeyAction::PaperPreset(i) => {
                let running = self.view.settings.console.preset.clone();
                if let Some(name) = family_presets(&running).get(i) {
                    self.load_preset(name);
                }
            }
            KeyAction::Orbit { yaw_deg, pitch_deg } => {
                let d = &mut self.view.settings.dome;
                d.orbit_yaw_deg = (d.orbit_yaw_deg + yaw_deg).rem_euclid(360.0);
                d.orbit_pitch_deg = (d.orbit_pitch_deg + pitch_deg).clamp(-89.0, 89.0);
            }
            KeyAction::Zoom(f) => {
                let d = &mut self.view.settings.dome;
                d.distance_box_sides = (d.distance_box_sides * f).clamp(0.05, 20.0);
                d.framing_radius_deg = (d.framing_radius_deg / f).clamp(2.0, 80.0);
            }
            KeyAction::CycleView => {
                let d = &mut self.view.settings.dome;
                d.view_axis = d.view_axis.next();
            }
            KeyAction::ToggleRangeFreeze => {
                let d = &mut self.view.settings.dome;
                d.freeze_range = !d.freeze_range;
            }
        }
    }

    /// Takes one event from the simulation thread.
    pub fn on_sim_event(&mut self, e: SimEvent) {
        let snapshots = self.view.snapshot_mode;
        let status = &mut self.view.status;
        match e {
            SimEvent::Generating {
                generation,
                preset,
                runs,
            } => {
                status.generation = generation;
                status.generating = true;
                status.error = None;
                let label = if runs.is_empty() {
                    run_label(&preset)
                } else {
                    format!("explorer: {}", runs.join(", "))
                };
                self.history.start_run(generation, label);
                status.running = Some(*preset);
                status.exploring = runs;
            }
            SimEvent::Started {
                generation,
                particles,
                grid,
                generate_ms,
            } => {
                if generation == status.generation {
                    status.generating = false;
                    status.particles = particles;
                    status.grid = grid;
                    status.generate_ms = generate_ms;
                }
            }
            SimEvent::Diagnostics {
                generation,
                diagnostics,
            } => self.history.push(generation, diagnostics),
            SimEvent::TemperatureSet(value) => {
                // The value is read by the running model: T, or S for adiabatic runs.
                if let Some(p) = &mut status.running {
                    match p.simulation.model {
                        crate::sim::Model::Adiabatic => p.simulation.entropy = value,
                        _ => p.simulation.temperature = value,
                    }
                }
            }
            SimEvent::Playback { generation, info } => {
                if generation != status.generation {
                    self.history.start_run(generation, "snapshots".into());
                }
                status.generation = generation;
                status.generating = false;
                status.error = None;
                status.particles = info.counts.iter().sum();
                status.grid = [0; 3];
                self.view.playback = Some(*info);
            }
            SimEvent::Warning(message) => self.view.messages.push(message),
            SimEvent::Paused(p) => status.paused = p,
            SimEvent::Error {
                generation,
                message,
            } => {
                // (A sequence that cannot be opened has no run yet: loading is over.)
                if generation == status.generation || snapshots {
                    status.generating = false;
                }
                let source = if snapshots { "playback" } else { "simulation" };
                status.error = Some(message.clone());
                self.view.messages.push(format!("{source}: {message}"));
            }
        }
    }

    /// Records the newest published state's time, steps and timings.
    pub fn on_state(&mut self, time: f64, step: u64, stats: StepStats) {
        let s = &mut self.view.status;
        s.time = time;
        s.step = step;
        s.stats = stats;
    }

    /// Draws the whole console into `ui` (the root of a window or harness), carrying
    /// out each panel's intents as it returns them.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if !self.top_bar.quitting() {
            let keys = keys::read_keys(&ctx);
            self.apply_all(keys);
        }
        self.control.flush();
        if self.advance_fade(ctx.input(|i| i.stable_dt).min(0.1)) {
            ctx.request_repaint();
        }

        let intents = self.top_bar.ui(ui, &self.view);
        self.apply_all(intents);
        let view = &self.view;
        if !view.single_window || view.settings.console.panels_visible {
            egui::Panel::left("simulation panel")
                .resizable(true)
                .default_size(310.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| self.left_panels_ui(ui));
                });
            egui::Panel::right("dome panel")
                .resizable(true)
                .default_size(290.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        let intents = self.dome.ui(ui, &self.view);
                        self.apply_all(intents);
                        ui.add_space(8.0);
                        help::keys_ui(ui);
                    });
                });
        }
        if self.view.single_window {
            egui::CentralPanel::no_frame().show(ui, |ui| {
                let intents = preview::orbit_area_ui(ui, ui.max_rect());
                self.apply_all(intents);
            });
            if self.top_bar.plots_open {
                let mut open = true;
                egui::Window::new("Plots")
                    .open(&mut open)
                    .default_size([640.0, 420.0])
                    .show(&ctx, |ui| plots::plots_ui(&self.history, ui));
                self.top_bar.plots_open = open;
            }
        } else {
            egui::Panel::bottom("plots panel")
                .resizable(true)
                .default_size(300.0)
                .show(ui, |ui| plots::plots_ui(&self.history, ui));
            egui::CentralPanel::default_margins().show(ui, |ui| {
                let intents = preview::preview_ui(ui, &self.view);
                self.apply_all(intents);
            });
        }
        self.top_bar.help_ui(&ctx);
        let intents = self.top_bar.quit_dialog_ui(&ctx, &self.view);
        self.apply_all(intents);
    }

    /// The left column: the show panel (with a show), simulation and export.
    fn left_panels_ui(&mut self, ui: &mut egui::Ui) {
        if let Some(show) = &mut self.show {
            let intents = show.ui(ui, &self.view);
            self.apply_all(intents);
        }
        let intents = self.simulation.ui(ui, &self.view);
        self.apply_all(intents);
        ui.add_space(8.0);
        let intents = self.export.ui(ui, &self.view);
        self.apply_all(intents);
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
