//! The simulation panel: preset, parameters of the next run, run controls, readings.

use egui::{Color32, RichText};

use super::{Intent, View};
use crate::sim::config::{
    DispersionMode, GridCells, InitialKind, Limiter, Model, Reconstruction, Surface, builtin,
};
use crate::sim::initial::edge_dispersion;

/// Particle counts offered by the picker.
const PARTICLE_CHOICES: [i64; 7] = [
    10_000, 50_000, 100_000, 250_000, 500_000, 1_000_000, 2_000_000,
];
/// Grid sizes offered by the picker.
const GRID_CHOICES: [i64; 5] = [32, 64, 96, 128, 256];

fn count_label(n: i64) -> String {
    if n >= 1_000_000 && n % 1_000_000 == 0 {
        format!("{}M", n / 1_000_000)
    } else if n >= 1000 && n % 1000 == 0 {
        format!("{}k", n / 1000)
    } else {
        n.to_string()
    }
}

/// A striped two-column grid of readings; `rows` adds them with [`row`].
fn readings_grid(ui: &mut egui::Ui, id: &str, rows: impl FnOnce(&mut egui::Ui)) {
    egui::Grid::new(id)
        .num_columns(2)
        .striped(true)
        .spacing([10.0, 2.0])
        .show(ui, rows);
}

/// One reading: its name and its value (monospace).
fn row(ui: &mut egui::Ui, name: &str, value: String) {
    ui.label(name);
    ui.monospace(value);
    ui.end_row();
}

/// Readings of δ offered.
const READINGS: [(DispersionMode, &str); 2] = [
    (DispersionMode::Absolute, "absolute"),
    (DispersionMode::Relative, "relative"),
];
/// Models offered.
const MODELS: [(Model, &str); 4] = [
    (Model::Kinetic, "kinetic"),
    (Model::Isothermal, "isothermal"),
    (Model::Adiabatic, "adiabatic"),
    (Model::Ideal, "ideal"),
];

/// Pressure-flux reconstructions offered (`docs/method.md`).
const RECONSTRUCTIONS: [(Reconstruction, &str); 2] = [
    (Reconstruction::Constant, "constant"),
    (Reconstruction::Linear, "linear"),
];
/// Slope limiters offered for the linear reconstruction.
const LIMITERS: [(Limiter, &str); 3] = [
    (Limiter::VanLeer, "van Leer"),
    (Limiter::Minmod, "minmod"),
    (Limiter::Mc, "MC"),
];
/// Surface rules offered (faces touching an empty cell).
const SURFACES: [(Surface, &str); 2] = [(Surface::Vacuum, "vacuum"), (Surface::Literal, "literal")];

/// A row of selectable buttons for `value`; true when the operator changed it.
fn choice<T: Copy + PartialEq>(ui: &mut egui::Ui, value: &mut T, options: &[(T, &str)]) -> bool {
    let before = *value;
    ui.horizontal(|ui| {
        for &(v, label) in options {
            ui.selectable_value(value, v, label);
        }
    });
    *value != before
}

/// The simulation panel: preset, parameters of the next run, run controls, speed,
/// readings (or the snapshot sequence being played).
pub struct SimulationPanel {
    /// Apply temperature changes live (no restart).
    temperature_live: bool,
    /// Presets the picker offers: the built-in ones, then `./presets/*.toml` that are
    /// not built in.
    preset_names: Vec<String>,
}

impl SimulationPanel {
    /// The panel, its preset picker listing the built-in presets and `./presets`.
    pub fn new() -> Self {
        Self {
            temperature_live: true,
            preset_names: preset_names(),
        }
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        ui.heading("Simulation");
        ui.separator();
        let snapshots = view.snapshot_mode;
        if snapshots {
            snapshot_info_ui(view, ui);
            ui.add_space(4.0);
            ui.label(
                RichText::new("Simulation parameters do not apply while playing snapshots.")
                    .small()
                    .color(Color32::GRAY),
            );
        }
        let mut edit = Edit {
            draft: view.draft.clone(),
            live_temperature: None,
            restart: false,
            intents: Vec::new(),
        };
        ui.add_enabled_ui(!snapshots, |ui| {
            egui::Grid::new("sim params")
                .num_columns(2)
                .spacing([10.0, 6.0])
                .show(ui, |ui| self.params_ui(ui, view, &mut edit));
        });
        // Nothing in the disabled grid restarts anything.
        edit.restart &= !snapshots;
        ui.add_space(6.0);
        controls_ui(ui, view, &mut edit);
        // The live temperature goes first: the draft as the slider left it (T, or S for
        // the adiabatic and ideal gas) then replaces the whole draft.
        let mut intents: Vec<Intent> = edit
            .live_temperature
            .map(Intent::Temperature)
            .into_iter()
            .collect();
        if edit.draft != view.draft {
            intents.push(Intent::Draft(Box::new(edit.draft)));
        }
        intents.append(&mut edit.intents);
        if edit.restart {
            intents.push(Intent::Restart);
        }
        ui.add_space(4.0);
        intents.extend(speed_ui(ui, view));
        if !snapshots {
            ui.add_space(6.0);
            readings_ui(ui, view);
        }
        if let Some(e) = &view.status.error {
            ui.label(RichText::new(e).color(Color32::from_rgb(230, 80, 70)));
        }
        intents
    }

    /// The grid of the next run's parameters.
    fn params_ui(&mut self, ui: &mut egui::Ui, view: &View, edit: &mut Edit) {
        self.preset_row_ui(ui, view, edit);
        dispersion_rows_ui(ui, edit);
        self.temperature_rows_ui(ui, edit);
        size_rows_ui(ui, edit);
        ui.label("Model");
        edit.restart |= choice(ui, &mut edit.draft.simulation.model, &MODELS);
        ui.end_row();
        flux_rows_ui(ui, edit);
        ui.label("Seed");
        let r = ui.add(egui::DragValue::new(&mut edit.draft.simulation.seed).range(0..=i64::MAX));
        if r.drag_stopped() || r.lost_focus() {
            edit.restart = true;
        }
        ui.end_row();
    }

    /// The preset picker: a preset chosen loads and restarts (the draft's other edits
    /// this frame give way to it).
    fn preset_row_ui(&self, ui: &mut egui::Ui, view: &View, edit: &mut Edit) {
        ui.label("Preset");
        let current = &view.settings.console.preset;
        egui::ComboBox::from_id_salt("preset picker")
            .selected_text(current)
            .width(190.0)
            .show_ui(ui, |ui| {
                for name in &self.preset_names {
                    if ui.selectable_label(name == current, name).clicked() {
                        edit.intents.push(Intent::LoadPreset(name.clone()));
                    }
                }
            });
        ui.end_row();
    }

    /// T (or S for the adiabatic and ideal gas), live or at the next restart.
    fn temperature_rows_ui(&mut self, ui: &mut egui::Ui, edit: &mut Edit) {
        let gas = edit.draft.simulation.model != Model::Kinetic;
        // The ideal gas starts from the same S (then each particle carries its own).
        let adiabatic = matches!(edit.draft.simulation.model, Model::Adiabatic | Model::Ideal);
        let label = ui.label(if adiabatic {
            "Entropy S"
        } else {
            "Temperature T"
        });
        ui.add_enabled_ui(gas, |ui| {
            let value = if adiabatic {
                &mut edit.draft.simulation.entropy
            } else {
                &mut edit.draft.simulation.temperature
            };
            let r = ui
                .add(
                    egui::Slider::new(value, 0.0..=1.0)
                        .step_by(0.005)
                        .fixed_decimals(3),
                )
                .labelled_by(label.id);
            let value = *value;
            let done = r.drag_stopped() || (r.changed() && !r.dragged());
            if self.temperature_live && r.changed() {
                edit.live_temperature = Some(value);
            } else if !self.temperature_live && done {
                edit.restart = true;
            }
        });
        ui.end_row();
        ui.label("");
        ui.checkbox(&mut self.temperature_live, "change T / S live (no restart)");
        ui.end_row();
    }
}

impl Default for SimulationPanel {
    fn default() -> Self {
        Self::new()
    }
}

/// What the parameter widgets did this frame: the draft as they left it, a temperature
/// to apply live, whether the run restarts, and other intents in the order raised.
struct Edit {
    draft: crate::sim::Preset,
    live_temperature: Option<f64>,
    restart: bool,
    intents: Vec<Intent>,
}

/// δ (restarts when the slider is let go) and how it is read.
fn dispersion_rows_ui(ui: &mut egui::Ui, edit: &mut Edit) {
    let sphere = edit.draft.initial.kind == InitialKind::RotatingSphere;
    let label = ui.label("Dispersion δ");
    ui.add_enabled_ui(sphere, |ui| {
        let r = ui
            .add(
                egui::Slider::new(&mut edit.draft.initial.dispersion, 0.0..=1.0)
                    .step_by(0.01)
                    .fixed_decimals(2),
            )
            .labelled_by(label.id);
        // Restart when the operator lets go of the slider (or types a value).
        if r.drag_stopped() || (r.changed() && !r.dragged()) {
            edit.restart = true;
        }
    });
    ui.end_row();
    ui.label("δ reading");
    edit.restart |= choice(ui, &mut edit.draft.initial.dispersion_mode, &READINGS);
    ui.end_row();
}

/// Particle count and grid.
fn size_rows_ui(ui: &mut egui::Ui, edit: &mut Edit) {
    ui.label("Particles");
    let sim = &mut edit.draft.simulation;
    egui::ComboBox::from_id_salt("particles picker")
        .selected_text(count_label(sim.particles))
        .show_ui(ui, |ui| {
            for choice in PARTICLE_CHOICES {
                if ui
                    .selectable_value(&mut sim.particles, choice, count_label(choice))
                    .clicked()
                {
                    edit.restart = true;
                }
            }
        });
    ui.end_row();

    ui.label("Grid");
    let cube = match sim.grid {
        GridCells::Cube(n) => Some(n),
        GridCells::Cells(_) => None,
    };
    let label = match sim.grid {
        GridCells::Cube(n) => format!("{n}³"),
        GridCells::Cells([a, b, d]) => format!("{a}×{b}×{d}"),
    };
    egui::ComboBox::from_id_salt("grid picker")
        .selected_text(label)
        .show_ui(ui, |ui| {
            for g in GRID_CHOICES {
                if ui
                    .selectable_label(cube == Some(g), format!("{g}³"))
                    .clicked()
                {
                    sim.grid = GridCells::Cube(g);
                    edit.restart = true;
                }
            }
        });
    ui.end_row();
}

/// The pressure flux (only for the gas models): reconstruction, limiter, surface.
fn flux_rows_ui(ui: &mut egui::Ui, edit: &mut Edit) {
    let sim = &mut edit.draft.simulation;
    let gas = sim.model != Model::Kinetic;
    let linear = sim.reconstruction == Reconstruction::Linear;
    ui.label("Flux").on_hover_text(
        "Reconstruction to the faces: constant is the paper's first-order flux, \
         linear the second-order one (docs/method.md)",
    );
    ui.add_enabled_ui(gas, |ui| {
        edit.restart |= choice(ui, &mut sim.reconstruction, &RECONSTRUCTIONS);
    });
    ui.end_row();
    ui.label("Limiter");
    ui.add_enabled_ui(gas && linear, |ui| {
        edit.restart |= choice(ui, &mut sim.limiter, &LIMITERS);
    });
    ui.end_row();
    ui.label("Surface").on_hover_text(
        "Faces touching an empty cell: vacuum carries no pressure, literal is \
         the paper's eq. (14) as printed",
    );
    ui.add_enabled_ui(gas, |ui| {
        edit.restart |= choice(ui, &mut sim.surface, &SURFACES);
    });
    ui.end_row();
}

/// Restart, Pause / Resume, Step.
fn controls_ui(ui: &mut egui::Ui, view: &View, edit: &mut Edit) {
    let snapshots = view.snapshot_mode;
    ui.horizontal(|ui| {
        if ui
            .add(egui::Button::new(RichText::new("Restart").strong()).min_size([90.0, 26.0].into()))
            .on_hover_text(if snapshots {
                "Back to the first snapshot (R)"
            } else {
                "New initial conditions from these parameters (R)"
            })
            .clicked()
        {
            edit.restart = true;
        }
        let label = if view.paused { "Resume" } else { "Pause" };
        if ui
            .add(egui::Button::new(label).min_size([90.0, 26.0].into()))
            .on_hover_text("Space")
            .clicked()
        {
            edit.intents.push(Intent::TogglePause);
        }
        if ui
            .add_enabled(
                view.paused,
                egui::Button::new("Step").min_size([60.0, 26.0].into()),
            )
            .on_hover_text(if snapshots {
                "To the next snapshot (when paused)"
            } else {
                "One step (when paused)"
            })
            .clicked()
        {
            edit.intents.push(Intent::Step);
        }
    });
    if !snapshots {
        explorer_row_ui(ui, view, edit);
    }
}

/// The explorer's row: Compare δ runs the draft at the paper's four δ side by side
/// (one cloud each on the dome, one camera rule, one exposure); while it runs, the
/// runs are named and Restart goes back to one run.
fn explorer_row_ui(ui: &mut egui::Ui, view: &View, edit: &mut Edit) {
    use crate::sim::ensemble::{DEFAULT_DELTAS, RunSpec};
    ui.horizontal(|ui| {
        let deltas = DEFAULT_DELTAS.map(|d| d.to_string()).join(", ");
        if ui
            .button("Compare δ")
            .on_hover_text(format!(
                "The explorer: these parameters at δ = {deltas} side by side on the \
                 dome, one camera rule and one exposure for all; Restart goes back to \
                 one run"
            ))
            .clicked()
        {
            let runs: Result<Vec<RunSpec>, _> = DEFAULT_DELTAS
                .iter()
                .map(|&d| RunSpec::with_dispersion(&edit.draft, d))
                .collect();
            edit.intents.push(match runs {
                Ok(runs) => Intent::Explore(Box::new(runs)),
                Err(e) => Intent::Notify(format!("Compare δ: {e}")),
            });
        }
        if !view.status.exploring.is_empty() {
            ui.label(
                RichText::new(format!("Explorer: {}", view.status.exploring.join(" · ")))
                    .color(Color32::from_rgb(120, 190, 255)),
            );
        }
    });
}

/// The speed slider (simulation or snapshot time per real second).
fn speed_ui(ui: &mut egui::Ui, view: &View) -> Option<Intent> {
    let mut speed = view.settings.console.sim_seconds_per_second;
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label("Speed");
        let r = ui.add(
            egui::Slider::new(&mut speed, 0.01..=5.0)
                .logarithmic(true)
                // A show's time scale (0 ..= 1000) is shown, not clamped by drawing it.
                .clamping(egui::SliderClamping::Edits)
                .suffix(" t/s"),
        );
        changed = r.changed();
    })
    .response
    .on_hover_text(if view.snapshot_mode {
        "Snapshot time per real second"
    } else {
        "Simulation time per real second"
    });
    changed.then_some(Intent::Speed(speed))
}

/// The running simulation's readings and its phase timings.
fn readings_ui(ui: &mut egui::Ui, view: &View) {
    ui.label(RichText::new("Readings").strong());
    let s = &view.status;
    readings_grid(ui, "sim readings", |ui| {
        row(ui, "sim time", format!("{:.4}", s.time));
        row(ui, "steps", s.step.to_string());
        row(ui, "steps/s", format!("{:.2}", s.stats.steps_per_s));
        row(ui, "dt", format!("{:.3e}", s.stats.time_step));
        row(ui, "particles", count_label(s.particles as i64));
        row(
            ui,
            "grid",
            format!("{}×{}×{}", s.grid[0], s.grid[1], s.grid[2]),
        );
        if let Some(p) = s.running.as_ref() {
            running_rows(ui, p);
        }
        row(ui, "generate", format!("{:.0} ms", s.generate_ms));
        row(ui, "publish", format!("{:.1} ms", s.stats.publish_ms));
    });
    ui.collapsing("ms per phase", |ui| {
        egui::Grid::new("phases")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                for (name, t) in s.stats.phases.named() {
                    ui.label(name);
                    ui.monospace(format!("{:8.2}", t.as_secs_f64() * 1e3));
                    ui.end_row();
                }
            });
    });
}

/// The running preset's δ, σ at the edge and thermal parameter.
fn running_rows(ui: &mut egui::Ui, p: &crate::sim::Preset) {
    let mode = match p.initial.dispersion_mode {
        DispersionMode::Absolute => "abs",
        DispersionMode::Relative => "rel",
    };
    row(
        ui,
        "δ (running)",
        format!("{:.3} {mode}", p.initial.dispersion),
    );
    // Both readings of σ at the edge, as the initial conditions use it.
    let (abs, rel) = edge_dispersion(p);
    let rel = rel.map_or_else(|| "–".to_string(), |r| format!("{r:.3}"));
    row(ui, "σ(edge) abs / rel", format!("{abs:.3} / {rel}"));
    match p.simulation.model {
        Model::Kinetic => {}
        Model::Isothermal => row(
            ui,
            "T (running)",
            format!("{:.3}", p.simulation.temperature),
        ),
        Model::Adiabatic => row(ui, "S (running)", format!("{:.3}", p.simulation.entropy)),
        Model::Ideal => row(ui, "γ (ideal)", format!("{:.3}", p.simulation.gamma)),
    }
}

/// The built-in presets' names, then the files in `./presets` that are not built in.
fn preset_names() -> Vec<String> {
    let mut names: Vec<String> = builtin().iter().map(|b| b.name.to_string()).collect();
    if let Ok(dir) = std::fs::read_dir("presets") {
        let mut extra: Vec<String> = dir
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .filter(|p| {
                p.file_stem()
                    .is_some_and(|s| !names.iter().any(|n| n.as_str() == s))
            })
            .map(|p| p.display().to_string())
            .collect();
        extra.sort();
        names.extend(extra);
    }
    names
}

/// The snapshot sequence being played: files, time range, particle counts, units.
fn snapshot_info_ui(view: &View, ui: &mut egui::Ui) {
    ui.label(
        RichText::new("PLAYING SNAPSHOTS")
            .strong()
            .color(Color32::from_rgb(90, 200, 120)),
    );
    let Some(p) = &view.playback else {
        ui.label(if view.status.error.is_some() {
            "no usable snapshot (see the message)"
        } else {
            "opening the sequence…"
        });
        return;
    };
    let shown = view.window.frame.display_time;
    readings_grid(ui, "snapshot readings", |ui| {
        row(ui, "snapshots", p.times.len().to_string());
        let first = p.files.first().map_or("", String::as_str);
        let last = p.files.last().map_or("", String::as_str);
        let name = |f: &str| {
            std::path::Path::new(f)
                .file_name()
                .map_or_else(|| f.to_string(), |n| n.to_string_lossy().into_owned())
        };
        row(
            ui,
            "files",
            if p.files.len() > 1 {
                format!("{} … {}", name(first), name(last))
            } else {
                name(first)
            },
        );
        if let Some(dir) = std::path::Path::new(first).parent() {
            row(ui, "folder", dir.display().to_string());
        }
        row(
            ui,
            "time range",
            format!("{:.4} … {:.4}", p.start_time(), p.end_time()),
        );
        row(
            ui,
            "shown",
            format!(
                "{:.4} (snapshot {} of {})",
                shown,
                p.snapshot_index(shown).max(1),
                p.times.len()
            ),
        );
        let [g, d, s, o] = p.counts;
        row(ui, "gas (0)", count_label(g as i64));
        row(ui, "dark matter (1)", count_label(d as i64));
        row(ui, "stars (4)", count_label(s as i64));
        if o > 0 {
            row(ui, "other types", count_label(o as i64));
        }
        if p.subsampled {
            row(
                ui,
                "subsample",
                format!("≈ {} (--max-particles)", count_label(p.budget as i64)),
            );
        }
        row(
            ui,
            "box",
            format!(
                "{:.3} × {:.3} × {:.3}{}",
                p.box_size[0],
                p.box_size[1],
                p.box_size[2],
                if p.periodic { "" } else { " (fitted)" }
            ),
        );
        row(ui, "units", p.units.clone());
        row(ui, "skipped", p.skipped.len().to_string());
    });
    if !p.skipped.is_empty() {
        ui.collapsing(
            format!("{} damaged snapshot(s) skipped", p.skipped.len()),
            |ui| {
                for m in &p.skipped {
                    ui.label(
                        RichText::new(m)
                            .small()
                            .color(Color32::from_rgb(240, 190, 60)),
                    );
                }
            },
        );
    }
    ui.label(
        RichText::new("colour by particle type: dark matter · gas · stars")
            .small()
            .color(Color32::GRAY),
    );
}
