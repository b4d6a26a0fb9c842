//! The dome panel: projection, camera, look, colour, fade, output monitor and the
//! rendered-particle budget.

use egui::RichText;

use super::{Console, WindowAction};
use crate::render::{ColorQuantity, ColorRange, Colormap, Projection};

/// Budgets offered (0 = all particles).
const BUDGETS: [usize; 7] = [0, 50_000, 100_000, 200_000, 500_000, 1_000_000, 2_000_000];
/// Fade speed of the Fade in / Fade out buttons, fraction per second.
pub const FADE_PER_S: f32 = 0.5;

/// A slider that clamps only what the operator edits: a value a show wrote outside the
/// slider's span (a heading of 270°, an orbit yaw winding past 360°) is shown, not
/// clamped by merely drawing it (which would count as a take-over by hand).
fn slider(value: &mut f32, range: std::ops::RangeInclusive<f32>) -> egui::Slider<'_> {
    egui::Slider::new(value, range).clamping(egui::SliderClamping::Edits)
}

fn budget_label(b: usize) -> String {
    match b {
        0 => "all".into(),
        b if b % 1_000_000 == 0 => format!("{}M", b / 1_000_000),
        b => format!("{}k", b / 1000),
    }
}

/// Draws the dome panel.
pub fn dome_ui(c: &mut Console, ui: &mut egui::Ui) {
    ui.heading("Dome");
    ui.separator();
    let monitors = c.window.frame.monitors.clone();
    let snapshots = c.snapshot_mode;
    let d = &mut c.settings.dome;
    egui::Grid::new("dome params")
        .num_columns(2)
        .spacing([10.0, 6.0])
        .show(ui, |ui| {
            ui.label("Projection");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut d.projection, Projection::Fisheye, "fisheye");
                ui.selectable_value(&mut d.projection, Projection::Perspective, "perspective");
            });
            ui.end_row();
            if d.projection == Projection::Fisheye {
                ui.label("Aperture");
                ui.add(slider(&mut d.aperture_deg, 90.0..=360.0).suffix("°"));
                ui.end_row();
                ui.label("Tilt");
                ui.add(slider(&mut d.tilt_deg, -90.0..=90.0).suffix("°"));
                ui.end_row();
                ui.label("Heading");
                ui.add(slider(&mut d.heading_deg, -180.0..=180.0).suffix("°"));
                ui.end_row();
            } else {
                ui.label("Field of view");
                ui.add(slider(&mut d.perspective_fov_deg, 10.0..=150.0).suffix("°"));
                ui.end_row();
            }
            ui.label("Orbit yaw");
            ui.add(slider(&mut d.orbit_yaw_deg, 0.0..=360.0).suffix("°"));
            ui.end_row();
            ui.label("Orbit pitch");
            ui.add(slider(&mut d.orbit_pitch_deg, -89.0..=89.0).suffix("°"));
            ui.end_row();
            ui.label("Distance");
            ui.add(
                slider(&mut d.distance_box_sides, 0.05..=5.0)
                    .logarithmic(true)
                    .suffix(" box"),
            );
            ui.end_row();
            ui.label("Exposure");
            ui.add(slider(&mut d.exposure, 0.05..=20.0).logarithmic(true));
            ui.end_row();
            ui.label("Gamma");
            ui.add(slider(&mut d.gamma, 0.3..=3.0));
            ui.end_row();
            ui.label("Tone curve");
            ui.checkbox(&mut d.log_scaling, "logarithmic");
            ui.end_row();
            ui.label("Sprite size");
            ui.add(
                slider(&mut d.sprite_size_deg, 0.02..=2.0)
                    .logarithmic(true)
                    .suffix("°"),
            );
            ui.end_row();
            ui.label("");
            ui.checkbox(&mut d.adaptive_sprites, "density-adaptive sprites");
            ui.end_row();
            ui.label("Colour by");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut d.color_quantity, ColorQuantity::Density, "density");
                ui.selectable_value(&mut d.color_quantity, ColorQuantity::Speed, "speed");
                ui.selectable_value(&mut d.color_quantity, ColorQuantity::Fixed, "fixed");
            });
            ui.end_row();
            if snapshots {
                // The window colours snapshots by type unless the colour is fixed.
                ui.label("");
                ui.label(RichText::new("snapshots: by particle type").small());
                ui.end_row();
            }
            ui.label("Colormap");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut d.colormap, Colormap::Inferno, "inferno");
                ui.selectable_value(&mut d.colormap, Colormap::Magma, "magma");
                ui.selectable_value(&mut d.colormap, Colormap::Viridis, "viridis");
            });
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
        });

    ui.add_space(6.0);
    ui.label(RichText::new("Fade").strong());
    ui.horizontal(|ui| {
        ui.add(slider(&mut c.settings.dome.fade, 0.0..=1.0).show_value(true));
    });
    ui.horizontal(|ui| {
        if ui.button("Fade to black").clicked() {
            c.fade_target = Some(super::Fade::buttons(0.0));
        }
        if ui.button("Fade in").clicked() {
            c.fade_target = Some(super::Fade::buttons(1.0));
        }
        if c.fade_target.is_some() && ui.button("Stop").clicked() {
            c.fade_target = None;
        }
    });

    ui.add_space(6.0);
    ui.label(RichText::new("Output").strong());
    egui::Grid::new("dome output")
        .num_columns(2)
        .spacing([10.0, 6.0])
        .show(ui, |ui| {
            ui.label("Dome monitor");
            let current = c.settings.console.dome_monitor;
            let name = |i: Option<usize>| match i {
                None => "windowed".to_string(),
                Some(i) => monitors
                    .get(i)
                    .map(|m| format!("{i}: {m}"))
                    .unwrap_or_else(|| format!("{i}: (not connected)")),
            };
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
                        c.settings.console.dome_monitor = m;
                        c.push_action(WindowAction::SetDomeMonitor(m));
                    }
                });
            ui.end_row();

            ui.label("Rendered particles");
            let b = c.settings.console.particle_budget;
            egui::ComboBox::from_id_salt("budget picker")
                .selected_text(budget_label(b))
                .show_ui(ui, |ui| {
                    for choice in BUDGETS {
                        if ui
                            .selectable_value(
                                &mut c.settings.console.particle_budget,
                                choice,
                                budget_label(choice),
                            )
                            .clicked()
                        {
                            c.push_action(WindowAction::BudgetChanged);
                        }
                    }
                });
            ui.end_row();
            ui.label("Drawn");
            ui.monospace(format!(
                "{} at {}×{}",
                c.window.frame.drawn_particles,
                c.window.frame.dome_size_px[0],
                c.window.frame.dome_size_px[1]
            ));
            ui.end_row();
        });
    if c.window.frame.software {
        ui.label(
            RichText::new(
                "Software adapter: a particle budget keeps the show responsive \
                 (a deterministic subsample).",
            )
            .small()
            .weak(),
        );
    }
    super::remote::osc_ui(c, ui);
}
