//! The export panel: record the live run from now (or re-simulate from t = 0) into a
//! numbered PNG sequence with the engine of `vplanet export`.

use egui::{Color32, RichText};

use super::{Intent, View, WindowAction};
use crate::export::ExportOptions;
use crate::protocol::ConsoleSettings;
use crate::sim::Preset;

/// Where a console export starts.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportFrom {
    /// Re-simulate this preset from t = 0.
    Start(Box<Preset>),
    /// Continue from a copy of the live run (the window asks the simulation for it).
    Now,
}

/// What the Record button asks the window to run.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportRequest {
    /// The export, as `vplanet export` would run it.
    pub options: ExportOptions,
    /// Where it starts.
    pub from: ExportFrom,
}

/// The export as the window reports it each frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportStatus {
    /// An export is running.
    pub running: bool,
    /// Frames finished.
    pub frames_done: u64,
    /// Frames in all.
    pub frames_total: u64,
    /// Last message (error or summary).
    pub message: Option<String>,
}

/// The export panel (its fields are the console's persistent settings).
#[derive(Debug, Default)]
pub struct ExportPanel;

impl ExportPanel {
    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        ui.heading("Export");
        ui.separator();
        let mut intents = Vec::new();
        let status = &view.window.export;
        let running = status.running;
        if view.snapshot_mode && !running {
            ui.label(
                RichText::new(
                    "Playing snapshots: record them with\n  vplanet export --snapshots DIR --out frames",
                )
                .small()
                .color(Color32::LIGHT_GRAY),
            );
            return intents;
        }
        let mut s = view.settings.console.clone();
        ui.add_enabled_ui(!running, |ui| params_ui(ui, &mut s));
        if s != view.settings.console {
            intents.push(Intent::Console(Box::new(s)));
        }
        ui.horizontal(|ui| {
            if !running && ui.button("Record").clicked() {
                intents.push(start_export(view));
            }
            if running && ui.button("Cancel export").clicked() {
                intents.push(Intent::Window(WindowAction::CancelExport));
            }
        });
        if running {
            let (done, total) = (status.frames_done, status.frames_total);
            let f = if total > 0 {
                done as f32 / total as f32
            } else {
                0.0
            };
            ui.add(egui::ProgressBar::new(f).text(format!("{done} / {total} frames")));
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(250));
        }
        if let Some(m) = &status.message {
            ui.label(RichText::new(m).small().color(Color32::LIGHT_GRAY));
        }
        intents
    }
}

/// The export's folder, size, frame rate, duration and start.
fn params_ui(ui: &mut egui::Ui, s: &mut ConsoleSettings) {
    egui::Grid::new("export params")
        .num_columns(2)
        .spacing([10.0, 6.0])
        .show(ui, |ui| {
            ui.label("Folder");
            let mut dir = s.export_dir.display().to_string();
            if ui.text_edit_singleline(&mut dir).changed() {
                s.export_dir = dir.into();
            }
            ui.end_row();
            ui.label("Size");
            egui::ComboBox::from_id_salt("export size")
                .selected_text(format!("{} px", s.export_size_px))
                .show_ui(ui, |ui| {
                    for px in [1024u32, 2048, 4096, 8192] {
                        ui.selectable_value(&mut s.export_size_px, px, format!("{px} px"));
                    }
                });
            ui.end_row();
            ui.label("Frame rate");
            ui.add(
                egui::DragValue::new(&mut s.export_fps)
                    .range(1.0..=240.0)
                    .suffix(" fps"),
            );
            ui.end_row();
            ui.label("Duration");
            ui.add(
                egui::DragValue::new(&mut s.export_duration_s)
                    .range(0.1..=3600.0)
                    .suffix(" s"),
            );
            ui.end_row();
            ui.label("Start");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut s.export_from_start, false, "from now");
                ui.selectable_value(&mut s.export_from_start, true, "from t = 0");
            });
            ui.end_row();
        });
}

/// The window's request to record with the panel's parameters.
fn start_export(view: &View) -> Intent {
    let s = &view.settings.console;
    let preset = view
        .status
        .running
        .clone()
        .unwrap_or_else(|| view.draft.clone());
    let options = ExportOptions {
        preset: preset.source_name.clone(),
        out_dir: s.export_dir.clone(),
        fps: s.export_fps,
        duration_s: s.export_duration_s,
        time_scale: s.sim_seconds_per_second,
        size_px: s.export_size_px,
        settings: view.settings.dome.clone(),
        ..Default::default()
    };
    let from = if s.export_from_start {
        ExportFrom::Start(Box::new(preset))
    } else {
        ExportFrom::Now
    };
    Intent::Window(WindowAction::StartExport(Box::new(ExportRequest {
        options,
        from,
    })))
}
