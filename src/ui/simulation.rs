//! The simulation panel: preset, parameters of the next run, run controls, readings.

use egui::{Color32, RichText};

use super::Console;
use crate::protocol::SimCommand;
use crate::sim::config::{
    DispersionMode, GridCells, InitialKind, Limiter, Model, Reconstruction, Surface,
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

/// Draws the simulation panel.
pub fn simulation_ui(c: &mut Console, ui: &mut egui::Ui) {
    ui.heading("Simulation");
    ui.separator();
    let mut restart = false;
    let snapshots = c.snapshot_mode;
    if snapshots {
        snapshot_info_ui(c, ui);
        ui.add_space(4.0);
        ui.label(
            RichText::new("Simulation parameters do not apply while playing snapshots.")
                .small()
                .color(Color32::GRAY),
        );
    }

    ui.add_enabled_ui(!snapshots, |ui| {
        egui::Grid::new("sim params")
            .num_columns(2)
            .spacing([10.0, 6.0])
            .show(ui, |ui| {
                ui.label("Preset");
                let current = c.settings.console.preset.clone();
                let mut chosen: Option<String> = None;
                egui::ComboBox::from_id_salt("preset picker")
                    .selected_text(&current)
                    .width(190.0)
                    .show_ui(ui, |ui| {
                        for name in &c.preset_names {
                            if ui.selectable_label(*name == current, name).clicked() {
                                chosen = Some(name.clone());
                            }
                        }
                    });
                ui.end_row();
                if let Some(name) = chosen {
                    c.load_preset(&name);
                }

                let sphere = c.draft.initial.kind == InitialKind::RotatingSphere;
                let label = ui.label("Dispersion δ");
                ui.add_enabled_ui(sphere, |ui| {
                    let r = ui
                        .add(
                            egui::Slider::new(&mut c.draft.initial.dispersion, 0.0..=1.0)
                                .step_by(0.01)
                                .fixed_decimals(2),
                        )
                        .labelled_by(label.id);
                    // Restart when the operator lets go of the slider (or types a value).
                    if r.drag_stopped() || (r.changed() && !r.dragged()) {
                        restart = true;
                    }
                });
                ui.end_row();

                ui.label("δ reading");
                restart |= choice(ui, &mut c.draft.initial.dispersion_mode, &READINGS);
                ui.end_row();

                let gas = c.draft.simulation.model != Model::Kinetic;
                // The ideal gas starts from the same S (then each particle carries its own).
                let adiabatic = matches!(c.draft.simulation.model, Model::Adiabatic | Model::Ideal);
                let label = ui.label(if adiabatic {
                    "Entropy S"
                } else {
                    "Temperature T"
                });
                ui.add_enabled_ui(gas, |ui| {
                    let value = if adiabatic {
                        &mut c.draft.simulation.entropy
                    } else {
                        &mut c.draft.simulation.temperature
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
                    if c.temperature_live && r.changed() {
                        c.control.send(SimCommand::SetTemperature(value));
                    } else if !c.temperature_live && done {
                        restart = true;
                    }
                });
                ui.end_row();
                ui.label("");
                ui.checkbox(&mut c.temperature_live, "change T / S live (no restart)");
                ui.end_row();

                ui.label("Particles");
                let n = c.draft.simulation.particles;
                egui::ComboBox::from_id_salt("particles picker")
                    .selected_text(count_label(n))
                    .show_ui(ui, |ui| {
                        for choice in PARTICLE_CHOICES {
                            if ui
                                .selectable_value(
                                    &mut c.draft.simulation.particles,
                                    choice,
                                    count_label(choice),
                                )
                                .clicked()
                            {
                                restart = true;
                            }
                        }
                    });
                ui.end_row();

                ui.label("Grid");
                let cube = match c.draft.simulation.grid {
                    GridCells::Cube(n) => Some(n),
                    GridCells::Cells(_) => None,
                };
                let label = match c.draft.simulation.grid {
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
                                c.draft.simulation.grid = GridCells::Cube(g);
                                restart = true;
                            }
                        }
                    });
                ui.end_row();

                ui.label("Model");
                restart |= choice(ui, &mut c.draft.simulation.model, &MODELS);
                ui.end_row();

                // The pressure flux only exists for the gas models.
                let gas = c.draft.simulation.model != Model::Kinetic;
                let linear = c.draft.simulation.reconstruction == Reconstruction::Linear;
                ui.label("Flux").on_hover_text(
                    "Reconstruction to the faces: constant is the paper's first-order flux, \
                     linear the second-order one (docs/method.md)",
                );
                ui.add_enabled_ui(gas, |ui| {
                    restart |= choice(ui, &mut c.draft.simulation.reconstruction, &RECONSTRUCTIONS);
                });
                ui.end_row();
                ui.label("Limiter");
                ui.add_enabled_ui(gas && linear, |ui| {
                    restart |= choice(ui, &mut c.draft.simulation.limiter, &LIMITERS);
                });
                ui.end_row();
                ui.label("Surface").on_hover_text(
                    "Faces touching an empty cell: vacuum carries no pressure, literal is \
                     the paper's eq. (14) as printed",
                );
                ui.add_enabled_ui(gas, |ui| {
                    restart |= choice(ui, &mut c.draft.simulation.surface, &SURFACES);
                });
                ui.end_row();

                ui.label("Seed");
                let r =
                    ui.add(egui::DragValue::new(&mut c.draft.simulation.seed).range(0..=i64::MAX));
                if r.drag_stopped() || r.lost_focus() {
                    restart = true;
                }
                ui.end_row();
            })
    });
    if snapshots {
        // Nothing in the disabled grid restarts anything.
        restart = false;
    }

    ui.add_space(6.0);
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
            restart = true;
        }
        let label = if c.paused { "Resume" } else { "Pause" };
        if ui
            .add(egui::Button::new(label).min_size([90.0, 26.0].into()))
            .on_hover_text("Space")
            .clicked()
        {
            c.set_paused(!c.paused);
        }
        if ui
            .add_enabled(
                c.paused,
                egui::Button::new("Step").min_size([60.0, 26.0].into()),
            )
            .on_hover_text(if snapshots {
                "To the next snapshot (when paused)"
            } else {
                "One step (when paused)"
            })
            .clicked()
        {
            c.control.send(SimCommand::Step);
        }
    });
    if restart {
        c.restart();
    }

    ui.add_space(4.0);
    ui.horizontal(|ui| {
        ui.label("Speed");
        let r = ui.add(
            egui::Slider::new(&mut c.settings.console.sim_seconds_per_second, 0.01..=5.0)
                .logarithmic(true)
                // A show's time scale (0 ..= 1000) is shown, not clamped by drawing it.
                .clamping(egui::SliderClamping::Edits)
                .suffix(" t/s"),
        );
        if r.changed() {
            c.control.send(SimCommand::SetSimSecondsPerSecond(
                c.settings.console.sim_seconds_per_second,
            ));
        }
    })
    .response
    .on_hover_text(if snapshots {
        "Snapshot time per real second"
    } else {
        "Simulation time per real second"
    });

    if snapshots {
        if let Some(e) = &c.status.error {
            ui.label(RichText::new(e).color(Color32::from_rgb(230, 80, 70)));
        }
        return;
    }
    ui.add_space(6.0);
    ui.label(RichText::new("Readings").strong());
    let s = &c.status;
    let running = s.running.as_ref();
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
        if let Some(p) = running {
            row(
                ui,
                "δ (running)",
                format!(
                    "{:.3} {}",
                    p.initial.dispersion,
                    match p.initial.dispersion_mode {
                        DispersionMode::Absolute => "abs",
                        DispersionMode::Relative => "rel",
                    }
                ),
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
        row(ui, "generate", format!("{:.0} ms", s.generate_ms));
        row(ui, "publish", format!("{:.1} ms", s.stats.publish_ms));
    });
    ui.collapsing("ms per phase", |ui| {
        egui::Grid::new("phases")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                for (name, t) in c.status.stats.phases.named() {
                    ui.label(name);
                    ui.monospace(format!("{:8.2}", t.as_secs_f64() * 1e3));
                    ui.end_row();
                }
            });
    });
    if let Some(e) = &c.status.error {
        ui.label(RichText::new(e).color(Color32::from_rgb(230, 80, 70)));
    }
}

/// The snapshot sequence being played: files, time range, particle counts, units.
fn snapshot_info_ui(c: &Console, ui: &mut egui::Ui) {
    ui.label(
        RichText::new("PLAYING SNAPSHOTS")
            .strong()
            .color(Color32::from_rgb(90, 200, 120)),
    );
    let Some(p) = &c.playback else {
        ui.label(if c.status.error.is_some() {
            "no usable snapshot (see the message)"
        } else {
            "opening the sequence…"
        });
        return;
    };
    let shown = c.window.frame.display_time;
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
