//! The dome panel: projection, camera, look, colour, fade, output monitor and the
//! rendered-particle budget. Each numeric setting's slider span comes from the dome
//! settings' field table ([`DomeNumber::spec`]), each discrete setting's choices from
//! its enum ([`Variants`]).

use egui::RichText;

use super::{Fade, Intent, View, WindowAction};
use crate::protocol::ConsoleSettings;
use crate::render::settings::{DomeNumber, Variants};
use crate::render::{ColorRange, DomeSettings, Projection};

/// Budgets offered (0 = all particles).
const BUDGETS: [usize; 7] = [0, 50_000, 100_000, 200_000, 500_000, 1_000_000, 2_000_000];
/// Fade speed of the Fade in / Fade out buttons, fraction per second.
pub const FADE_PER_S: f32 = 0.5;

fn budget_label(b: usize) -> String {
    match b {
        0 => "all".into(),
        b if b % 1_000_000 == 0 => format!("{}M", b / 1_000_000),
        b => format!("{}k", b / 1000),
    }
}

/// The dome panel (its state is all in the console's settings).
#[derive(Debug, Default)]
pub struct DomePanel;

impl DomePanel {
    /// Draws the panel; the settings as its widgets leave them come back as intents.
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        ui.heading("Dome");
        ui.separator();
        let mut dome = view.settings.dome.clone();
        let mut console = view.settings.console.clone();
        let mut intents = Vec::new();
        egui::Grid::new("dome params")
            .num_columns(2)
            .spacing([10.0, 6.0])
            .show(ui, |ui| {
                camera_rows_ui(ui, &mut dome);
                look_rows_ui(ui, &mut dome, view.snapshot_mode);
            });
        ui.add_space(6.0);
        fade_ui(ui, &mut dome, view, &mut intents);
        ui.add_space(6.0);
        output_ui(ui, &mut console, view, &mut intents);
        if dome != view.settings.dome {
            intents.insert(0, Intent::Dome(Box::new(dome)));
        }
        if console != view.settings.console {
            intents.insert(0, Intent::Console(Box::new(console)));
        }
        super::remote::remote_ui(view, ui);
        intents
    }
}

/// A row with the slider of a numeric field: its span from the field table, clamping
/// only what the operator edits (a value a show wrote outside the span, a heading of
/// 270° or an orbit yaw winding past 360°, is shown, not clamped by merely drawing
/// it, which would count as a take-over by hand).
fn number_row_ui(
    ui: &mut egui::Ui,
    d: &mut DomeSettings,
    field: DomeNumber,
    label: &str,
    suffix: &str,
) {
    ui.label(label);
    number_ui(ui, d, field, suffix);
    ui.end_row();
}

/// A field's slider, its span from the table (no slider for a field without one).
fn number_ui(ui: &mut egui::Ui, d: &mut DomeSettings, field: DomeNumber, suffix: &str) {
    let Some(span) = field.spec().slider else {
        return;
    };
    let mut v = field.get(d);
    let slider = egui::Slider::new(&mut v, span.min..=span.max)
        .clamping(egui::SliderClamping::Edits)
        .logarithmic(span.logarithmic)
        .suffix(suffix);
    if ui.add(slider).changed() {
        field.set(d, v);
    }
}

/// A row of selectable buttons, one per variant of the enum (named as files name it).
fn variants_ui<T: Variants>(ui: &mut egui::Ui, value: &mut T) {
    ui.horizontal(|ui| {
        for &v in T::ALL {
            ui.selectable_value(value, v, v.file_name());
        }
    });
}

/// Projection and camera.
fn camera_rows_ui(ui: &mut egui::Ui, d: &mut DomeSettings) {
    ui.label("Projection");
    variants_ui(ui, &mut d.projection);
    ui.end_row();
    if d.projection == Projection::Fisheye {
        number_row_ui(ui, d, DomeNumber::ApertureDeg, "Aperture", "°");
        number_row_ui(ui, d, DomeNumber::TiltDeg, "Tilt", "°");
        number_row_ui(ui, d, DomeNumber::HeadingDeg, "Heading", "°");
    } else {
        number_row_ui(ui, d, DomeNumber::PerspectiveFovDeg, "Field of view", "°");
    }
    number_row_ui(ui, d, DomeNumber::OrbitYawDeg, "Orbit yaw", "°");
    number_row_ui(ui, d, DomeNumber::OrbitPitchDeg, "Orbit pitch", "°");
    number_row_ui(ui, d, DomeNumber::DistanceBoxSides, "Distance", " box");
}

/// Exposure, tone curve, sprites and colour.
fn look_rows_ui(ui: &mut egui::Ui, d: &mut DomeSettings, snapshots: bool) {
    number_row_ui(ui, d, DomeNumber::Exposure, "Exposure", "");
    number_row_ui(ui, d, DomeNumber::Gamma, "Gamma", "");
    ui.label("Tone curve");
    ui.checkbox(&mut d.log_scaling, "logarithmic");
    ui.end_row();
    number_row_ui(ui, d, DomeNumber::SpriteSizeDeg, "Sprite size", "°");
    ui.label("");
    ui.checkbox(&mut d.adaptive_sprites, "density-adaptive sprites");
    ui.end_row();
    ui.label("Colour by");
    variants_ui(ui, &mut d.color_quantity);
    ui.end_row();
    if snapshots {
        // The window colours snapshots by type unless the colour is fixed.
        ui.label("");
        ui.label(RichText::new("snapshots: by particle type").small());
        ui.end_row();
    }
    ui.label("Colormap");
    variants_ui(ui, &mut d.colormap);
    ui.end_row();
    ui.label("Colour range");
    let mut auto = d.color_range == ColorRange::Auto;
    if ui.checkbox(&mut auto, "automatic").changed() {
        d.color_range = if auto {
            ColorRange::Auto
        } else {
            ColorRange::Manual {
                min: -1.0,
                max: 2.0,
            }
        };
    }
    ui.end_row();
    if let ColorRange::Manual { min, max } = &mut d.color_range {
        ui.label("");
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(min).speed(0.05).prefix("min "));
            ui.add(egui::DragValue::new(max).speed(0.05).prefix("max "));
        });
        if *max <= *min {
            *max = *min + 0.01;
        }
        ui.end_row();
    }
}

/// The fade slider and the fade buttons.
fn fade_ui(ui: &mut egui::Ui, d: &mut DomeSettings, view: &View, intents: &mut Vec<Intent>) {
    ui.label(RichText::new("Fade").strong());
    ui.horizontal(|ui| {
        number_ui(ui, d, DomeNumber::Fade, "");
    });
    ui.horizontal(|ui| {
        if ui.button("Fade to black").clicked() {
            intents.push(Intent::Fade(Some(Fade::buttons(0.0))));
        }
        if ui.button("Fade in").clicked() {
            intents.push(Intent::Fade(Some(Fade::buttons(1.0))));
        }
        if view.fade.is_some() && ui.button("Stop").clicked() {
            intents.push(Intent::Fade(None));
        }
    });
}

/// The dome monitor, the rendered-particle budget and what is drawn.
fn output_ui(ui: &mut egui::Ui, c: &mut ConsoleSettings, view: &View, intents: &mut Vec<Intent>) {
    let frame = &view.window.frame;
    ui.label(RichText::new("Output").strong());
    egui::Grid::new("dome output")
        .num_columns(2)
        .spacing([10.0, 6.0])
        .show(ui, |ui| {
            ui.label("Dome monitor");
            let monitors = &frame.monitors;
            let name = |i: Option<usize>| match i {
                None => "windowed".to_string(),
                Some(i) => monitors
                    .get(i)
                    .map(|m| format!("{i}: {m}"))
                    .unwrap_or_else(|| format!("{i}: (not connected)")),
            };
            let current = c.dome_monitor;
            egui::ComboBox::from_id_salt("monitor picker")
                .selected_text(name(current))
                .show_ui(ui, |ui| {
                    let mut choice = None;
                    if ui.selectable_label(current.is_none(), name(None)).clicked() {
                        choice = Some(None);
                    }
                    for i in 0..monitors.len() {
                        if ui
                            .selectable_label(current == Some(i), name(Some(i)))
                            .clicked()
                        {
                            choice = Some(Some(i));
                        }
                    }
                    if let Some(m) = choice {
                        c.dome_monitor = m;
                        intents.push(Intent::Window(WindowAction::SetDomeMonitor(m)));
                    }
                });
            ui.end_row();

            ui.label("Rendered particles");
            egui::ComboBox::from_id_salt("budget picker")
                .selected_text(budget_label(c.particle_budget))
                .show_ui(ui, |ui| {
                    for choice in BUDGETS {
                        if ui
                            .selectable_value(&mut c.particle_budget, choice, budget_label(choice))
                            .clicked()
                        {
                            intents.push(Intent::Window(WindowAction::BudgetChanged));
                        }
                    }
                });
            ui.end_row();
            ui.label("Drawn");
            ui.monospace(format!(
                "{} at {}×{}",
                frame.drawn_particles, frame.dome_size_px[0], frame.dome_size_px[1]
            ));
            ui.end_row();
        });
    if frame.software {
        ui.label(
            RichText::new(
                "Software adapter: a particle budget keeps the show responsive \
                 (a deterministic subsample).",
            )
            .small()
            .weak(),
        );
    }
}
