//! The console's top bar (state, times, frame timings, fade, the GPU error banner and
//! the newest message; buttons for Quit, Keys, Plots, the dome window), the keys window
//! it opens and the quit dialog.

use egui::{Color32, RichText};

use super::{Intent, View, WindowAction, gpu_error_banner, help};

/// The top bar and the windows it opens.
#[derive(Debug, Default)]
pub struct TopBar {
    /// The keys window is open.
    help_open: bool,
    /// The plots window is open (single-window mode).
    pub(super) plots_open: bool,
    /// The quit dialog is open.
    quit_open: bool,
}

impl TopBar {
    /// Opens the quit dialog.
    pub fn ask_quit(&mut self) {
        self.quit_open = true;
    }

    /// Whether the quit dialog is open (the console's keys wait meanwhile).
    pub fn quitting(&self) -> bool {
        self.quit_open
    }

    /// Draws the bar.
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        let mut intents = Vec::new();
        egui::Panel::top("top bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(RichText::new("VIRTUAL PLANETARIUM").strong().size(15.0));
                ui.separator();
                let (text, colour) = state_words(view);
                ui.label(RichText::new(text).strong().color(colour));
                ui.separator();
                let frame = &view.window.frame;
                ui.monospace(format!(
                    "t = {:8.4}  shown {:8.4}",
                    view.status.time, frame.display_time
                ));
                ui.separator();
                ui.monospace(format!(
                    "frame {:6.1} ms  dome {:6.1} ms",
                    frame.frame_ms, frame.dome_ms
                ));
                ui.separator();
                ui.label(format!("fade {:.0} %", view.settings.dome.fade * 100.0));
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    self.buttons_ui(ui, view, &mut intents);
                });
            });
            if view.window.frame.gpu_errors > 0 {
                ui.horizontal(|ui| {
                    ui.label(
                        RichText::new(gpu_error_banner(&view.window.frame))
                            .strong()
                            .color(Color32::WHITE)
                            .background_color(Color32::from_rgb(170, 30, 30)),
                    );
                });
            }
            if let Some(m) = view.messages.last() {
                ui.horizontal(|ui| {
                    ui.label(RichText::new(m).color(Color32::from_rgb(240, 190, 60)));
                    if ui.small_button("dismiss").clicked() {
                        intents.push(Intent::DismissMessages);
                    }
                });
            }
        });
        intents
    }

    /// The bar's buttons, right to left, and the adapter's name.
    fn buttons_ui(&mut self, ui: &mut egui::Ui, view: &View, intents: &mut Vec<Intent>) {
        if ui.button("Quit…").clicked() {
            self.quit_open = true;
        }
        if ui.button("Keys").clicked() {
            self.help_open = !self.help_open;
        }
        if view.single_window && ui.button("Plots").clicked() {
            self.plots_open = !self.plots_open;
        }
        let frame = &view.window.frame;
        if !view.single_window && !frame.dome_open && ui.button("Open dome window").clicked() {
            intents.push(Intent::Window(WindowAction::OpenDomeWindow));
        }
        ui.label(RichText::new(&frame.adapter).small().color(Color32::GRAY));
    }

    /// The keys window, while open.
    pub fn help_ui(&mut self, ctx: &egui::Context) {
        if self.help_open {
            let mut open = true;
            egui::Window::new("Keys")
                .open(&mut open)
                .show(ctx, help::keys_ui);
            self.help_open = open;
        }
    }

    /// The quit dialog, while open: Quit asks the window to end the show.
    pub fn quit_dialog_ui(&mut self, ctx: &egui::Context, view: &View) -> Vec<Intent> {
        let mut intents = Vec::new();
        if !self.quit_open {
            return intents;
        }
        let r = egui::Modal::new(egui::Id::unique("quit dialog")).show(ctx, |ui| {
            ui.set_width(300.0);
            ui.heading("Quit the show?");
            ui.label("The dome output closes and the simulation stops.");
            if view.window.export.running {
                ui.label(
                    RichText::new("An export is running and will be cancelled.")
                        .color(Color32::from_rgb(240, 190, 60)),
                );
            }
            ui.add_space(8.0);
            ui.horizontal(|ui| {
                if ui.button("Quit").clicked() {
                    intents.push(Intent::Window(WindowAction::Quit));
                }
                if ui.button("Cancel").clicked() {
                    self.quit_open = false;
                }
            });
        });
        if r.should_close() {
            self.quit_open = false;
        }
        intents
    }
}

/// The run's state in one word and its colour.
fn state_words(view: &View) -> (&'static str, Color32) {
    let s = &view.status;
    if s.error.is_some() {
        ("ERROR", Color32::from_rgb(230, 80, 70))
    } else if s.generating && view.snapshot_mode {
        ("LOADING", Color32::from_rgb(240, 190, 60))
    } else if s.generating {
        ("GENERATING", Color32::from_rgb(240, 190, 60))
    } else if view.paused {
        ("PAUSED", Color32::from_rgb(120, 170, 240))
    } else if view.snapshot_mode {
        ("PLAYING SNAPSHOTS", Color32::from_rgb(90, 200, 120))
    } else {
        ("RUNNING", Color32::from_rgb(90, 200, 120))
    }
}
