//! The export panel: record the live run from now (or re-simulate from t = 0) into a
//! numbered PNG sequence with the engine of `vplanet export`.

use crossbeam_channel::bounded;
use egui::{Color32, RichText};

use super::Console;
use crate::app::export_job::{ExportJob, ExportStart};
use crate::app::sim_thread::SimCommand;
use crate::export::ExportOptions;

/// State of the export panel.
#[derive(Default)]
pub struct ExportPanel {
    /// The running or last export.
    pub job: Option<ExportJob>,
    /// Last message (error or summary).
    pub message: Option<String>,
    progress: (u64, u64),
}

impl ExportPanel {
    /// Whether an export is running.
    pub fn is_running(&self) -> bool {
        self.job.as_ref().is_some_and(|j| !j.is_finished())
    }

    /// Polls the job (progress, completion).
    pub fn poll(&mut self) {
        if let Some(job) = &mut self.job {
            let was_running = !job.is_finished();
            self.progress = job.poll();
            if was_running && let Some(outcome) = &job.outcome {
                self.message = Some(match outcome {
                    Ok(s) if s.cancelled => format!(
                        "cancelled after {} frames in {}",
                        s.frames_written,
                        job.out_dir().display()
                    ),
                    Ok(s) => format!(
                        "{} frames in {} ({:.1} frames/s)",
                        s.frames_written,
                        job.out_dir().display(),
                        s.frames_per_s
                    ),
                    Err(e) => format!("export failed: {e}"),
                });
            }
        }
    }
}

/// Draws the export panel.
pub fn export_ui(c: &mut Console, ui: &mut egui::Ui) {
    ui.heading("Export");
    ui.separator();
    if c.snapshot_mode && !c.export.is_running() {
        ui.label(
            RichText::new(
                "Playing snapshots: record them with\n  vplanet export --snapshots DIR --out frames",
            )
            .small()
            .color(Color32::LIGHT_GRAY),
        );
        return;
    }
    let running = c.export.is_running();
    let s = &mut c.settings.console;
    ui.add_enabled_ui(!running, |ui| {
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
    });
    ui.horizontal(|ui| {
        if !running && ui.button("Record").clicked() {
            start_export(c);
        }
        if running
            && ui.button("Cancel export").clicked()
            && let Some(j) = &c.export.job
        {
            j.cancel();
        }
    });
    if running {
        let (done, total) = c.export.progress;
        let f = if total > 0 {
            done as f32 / total as f32
        } else {
            0.0
        };
        ui.add(egui::ProgressBar::new(f).text(format!("{done} / {total} frames")));
        ui.ctx()
            .request_repaint_after(std::time::Duration::from_millis(250));
    }
    if let Some(m) = &c.export.message {
        ui.label(RichText::new(m).small().color(Color32::LIGHT_GRAY));
    }
}

fn start_export(c: &mut Console) {
    let s = &c.settings.console;
    let preset = c.status.running.clone().unwrap_or_else(|| c.draft.clone());
    let options = ExportOptions {
        preset: preset.source_name.clone(),
        out_dir: s.export_dir.clone(),
        fps: s.export_fps,
        duration_s: s.export_duration_s,
        time_scale: s.speed,
        size_px: s.export_size_px,
        settings: c.settings.dome.clone(),
        ..Default::default()
    };
    let start = if s.export_from_start {
        ExportStart::FromStart(Box::new(preset))
    } else {
        let (tx, rx) = bounded(1);
        c.control.send(SimCommand::Snapshot(tx));
        ExportStart::FromNow(rx)
    };
    match ExportJob::start(options, start) {
        Ok(job) => {
            c.export.job = Some(job);
            c.export.message = None;
        }
        Err(e) => c.export.message = Some(e),
    }
}
