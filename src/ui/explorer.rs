//! The δ explorer's console (egui only): the runs as a grid of previews, each with its
//! δ to change, the time to scrub across everything computed so far, and every run's
//! A2(t) on one shared plot.
//!
//! The console never touches the runs: it draws the latest [`ExplorerStatus`] the
//! explorer's simulation thread published and returns what the operator asked for as
//! [`PlayerCommand`]s, which the window sends to that thread (the one place commands
//! are carried out, as for keys and OSC).

use egui::{Color32, RichText};
use egui_plot::{HLine, Legend, Line, LineStyle, Plot, PlotPoints, VLine};

use crate::render::thumbnail::Thumbnail;
use crate::sim::ensemble::{A2Sample, DISPERSION_RANGE, PlayerCommand, sample_at};

/// One run as the console shows it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunStatus {
    /// The dome caption's text ("δ = 0.3", or with the preset's name on a second line).
    pub label: String,
    /// The run's δ.
    pub delta: f64,
    /// Its A2 series so far.
    pub samples: Vec<A2Sample>,
    /// Particles in the run.
    pub particles: usize,
}

/// What the explorer's simulation thread publishes for the console.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExplorerStatus {
    /// The time every run shows.
    pub shown_time: f64,
    /// The latest time computed (live stepping resumes here).
    pub frontier_time: f64,
    /// The earliest time a scrub reaches.
    pub earliest_time: f64,
    /// Playing (the shown time moves on).
    pub playing: bool,
    /// The runs, in ring order.
    pub runs: Vec<RunStatus>,
    /// Work in progress that holds the runs (a δ change catching up), if any.
    pub busy: Option<String>,
    /// The last command refused, and why.
    pub refused: Option<String>,
    /// Keyframes held, their bytes and the interval between them.
    pub keyframes: (usize, usize, f64),
    /// Commands the simulation thread has carried out (or refused) so far, from every
    /// source, in the order they were sent.
    pub commands_done: u64,
}

impl ExplorerStatus {
    /// One line for the log: the shown time, the frontier, playing or paused, and
    /// each run's label, δ and A2 at the shown time.
    pub fn summary(&self) -> String {
        let runs: Vec<String> = self
            .runs
            .iter()
            .map(|r| {
                let a2 = sample_at(&r.samples, self.shown_time).map_or(f64::NAN, |s| s.a2);
                format!("{} (A2 {a2:.4})", r.label.replace('\n', " "))
            })
            .collect();
        format!(
            "explorer: t = {:.3} (computed to {:.3}), {}; runs: {}",
            self.shown_time,
            self.frontier_time,
            if self.playing { "playing" } else { "paused" },
            runs.join(", ")
        )
    }
}

/// The console's state between frames.
#[derive(Default)]
pub struct ExplorerConsole {
    status: ExplorerStatus,
    /// Per run: the δ being edited (applied with its Restart button).
    edits: Vec<f64>,
    /// The scrub slider's value while it is dragged.
    scrub: Option<f64>,
    textures: Vec<Option<egui::TextureHandle>>,
    pending_thumbnails: Option<Vec<Thumbnail>>,
    half_width: f32,
    dropped_commands: u64,
}

/// Line colours of the runs (the same order as on the dome's ring).
const RUN_COLOURS: [Color32; 6] = [
    Color32::from_rgb(110, 170, 255),
    Color32::from_rgb(120, 220, 140),
    Color32::from_rgb(250, 200, 80),
    Color32::from_rgb(240, 110, 110),
    Color32::from_rgb(200, 140, 250),
    Color32::from_rgb(240, 240, 240),
];

/// The colour of run `k` on the console's plot and previews.
pub fn run_colour(k: usize) -> Color32 {
    RUN_COLOURS[k % RUN_COLOURS.len()]
}

impl ExplorerConsole {
    /// The newest status; a run whose δ changed gets its edit reset to the new value.
    pub fn set_status(&mut self, status: ExplorerStatus) {
        self.edits.resize(status.runs.len(), 0.0);
        for (k, run) in status.runs.iter().enumerate() {
            let changed = self
                .status
                .runs
                .get(k)
                .is_none_or(|old| old.delta != run.delta);
            if changed {
                self.edits[k] = run.delta;
            }
        }
        self.status = status;
    }

    /// `count` commands so far were refused because the simulation thread's command
    /// channel was full (it is catching a run up): shown on the console.
    pub fn note_dropped(&mut self, count: u64) {
        self.dropped_commands = count;
    }

    /// The status shown.
    pub fn status(&self) -> &ExplorerStatus {
        &self.status
    }

    /// New previews, uploaded at the next [`Self::ui`].
    pub fn set_thumbnails(&mut self, thumbnails: Vec<Thumbnail>) {
        self.pending_thumbnails = Some(thumbnails);
    }

    /// Draws the console; returns the commands asked for.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Vec<PlayerCommand> {
        self.upload_thumbnails(ui.ctx());
        let mut commands = Vec::new();
        egui::Panel::top("explorer time").show(ui, |ui| {
            self.time_ui(ui, &mut commands);
        });
        egui::Panel::bottom("explorer plot")
            .resizable(true)
            .default_size(320.0)
            .show(ui, |ui| a2_plot_ui(ui, &self.status));
        egui::CentralPanel::default().show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.runs_ui(ui, &mut commands));
        });
        commands
    }

    fn upload_thumbnails(&mut self, ctx: &egui::Context) {
        let Some(thumbs) = self.pending_thumbnails.take() else {
            return;
        };
        self.textures.resize_with(thumbs.len(), || None);
        for (k, t) in thumbs.iter().enumerate() {
            self.half_width = t.half_width;
            let image = egui::ColorImage::from_rgba_unmultiplied(t.size_px, &t.rgba);
            match &mut self.textures[k] {
                Some(handle) => handle.set(image, egui::TextureOptions::LINEAR),
                slot => {
                    *slot = Some(ctx.load_texture(
                        format!("explorer run {k}"),
                        image,
                        egui::TextureOptions::LINEAR,
                    ));
                }
            }
        }
    }

    fn time_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<PlayerCommand>) {
        let s = &self.status;
        let idle = s.busy.is_none();
        ui.horizontal(|ui| {
            ui.label(RichText::new("δ explorer").strong());
            ui.separator();
            let live = s.shown_time >= s.frontier_time;
            ui.label(
                RichText::new(format!("t = {:.2}", s.shown_time))
                    .monospace()
                    .strong(),
            );
            ui.label(if live {
                RichText::new("live").color(Color32::from_rgb(120, 220, 140))
            } else {
                RichText::new(format!("replay (computed to {:.2})", s.frontier_time))
                    .color(Color32::from_rgb(240, 190, 60))
            });
            ui.separator();
            ui.add_enabled_ui(idle, |ui| {
                let (text, command) = if s.playing {
                    ("Pause", PlayerCommand::Pause)
                } else {
                    ("Play", PlayerCommand::Play)
                };
                if ui.button(text).clicked() {
                    commands.push(command);
                }
                if ui
                    .add_enabled(!live || !s.playing, egui::Button::new("Live"))
                    .on_hover_text("jump to the latest time computed and play")
                    .clicked()
                {
                    commands.push(PlayerCommand::Live);
                }
            });
            if let Some(busy) = &s.busy {
                ui.spinner();
                ui.label(RichText::new(busy).color(Color32::from_rgb(240, 190, 60)));
            }
        });
        ui.add_enabled_ui(idle, |ui| {
            ui.horizontal(|ui| {
                let (lo, hi) = (s.earliest_time, s.frontier_time.max(s.earliest_time));
                let mut value = self.scrub.unwrap_or(s.shown_time);
                ui.spacing_mut().slider_width = (ui.available_width() - 200.0).max(120.0);
                // No fixed decimals: egui rounds a slider's value to them, which
                // would read as a change (a scrub) every frame.
                let slider = ui.add(
                    egui::Slider::new(&mut value, lo..=hi)
                        .text("time")
                        .custom_formatter(|v, _| format!("{v:.2}")),
                );
                if slider.dragged() {
                    self.scrub = Some(value);
                }
                // A scrub replays up to one keyframe interval of every run: sent when
                // the drag ends (or on a click or key), not on every pixel of it.
                let by_hand = slider.is_pointer_button_down_on() || slider.has_focus();
                if slider.drag_stopped() || (slider.changed() && !slider.dragged() && by_hand) {
                    self.scrub = None;
                    commands.push(PlayerCommand::ScrubTo(value));
                }
            });
        });
        if self.dropped_commands > 0 {
            ui.label(
                RichText::new(format!(
                    "{} commands not taken: the runs were busy (try again)",
                    self.dropped_commands
                ))
                .color(Color32::from_rgb(240, 110, 110)),
            );
        }
        if let Some(refused) = &s.refused {
            ui.label(RichText::new(refused).color(Color32::from_rgb(240, 110, 110)));
        }
        let (count, bytes, interval) = s.keyframes;
        ui.label(
            RichText::new(format!(
                "history: {count} keyframes, {:.0} MB, one every {interval:.2}",
                bytes as f64 / 1e6
            ))
            .weak()
            .small(),
        );
    }

    fn runs_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<PlayerCommand>) {
        let count = self.status.runs.len();
        if count == 0 {
            ui.label("building the runs' initial conditions…");
            return;
        }
        // As many columns as make the previews largest in the space there is.
        let (width, height) = (ui.available_width(), ui.available_height());
        let size_for = |columns: usize| {
            let rows = count.div_ceil(columns) as f32;
            (width / columns as f32 - 20.0).min(height / rows - 64.0)
        };
        let columns = (1..=count)
            .max_by(|&a, &b| size_for(a).total_cmp(&size_for(b)))
            .unwrap_or(2);
        let thumb = size_for(columns).max(80.0);
        let card_w = thumb + 8.0;
        let idle = self.status.busy.is_none();
        egui::Grid::new("explorer runs")
            .num_columns(columns)
            .spacing([12.0, 12.0])
            .show(ui, |ui| {
                for k in 0..count {
                    ui.vertical(|ui| {
                        ui.set_width(card_w);
                        self.run_card_ui(ui, k, thumb, idle, commands);
                    });
                    if (k + 1) % columns == 0 {
                        ui.end_row();
                    }
                }
            });
    }

    fn run_card_ui(
        &mut self,
        ui: &mut egui::Ui,
        k: usize,
        thumb: f32,
        idle: bool,
        commands: &mut Vec<PlayerCommand>,
    ) {
        let run = &self.status.runs[k];
        let (rect, _) = ui.allocate_exact_size(egui::vec2(thumb, thumb), egui::Sense::hover());
        let painter = ui.painter();
        painter.rect_filled(rect, 0.0, Color32::BLACK);
        match self.textures.get(k).and_then(Option::as_ref) {
            Some(tex) => {
                painter.image(
                    tex.id(),
                    rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    Color32::WHITE,
                );
            }
            None => {
                painter.text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    "no preview yet",
                    egui::FontId::proportional(13.0),
                    Color32::GRAY,
                );
            }
        }
        painter.rect_stroke(
            rect,
            0.0,
            egui::Stroke::new(2.0, run_colour(k)),
            egui::StrokeKind::Inside,
        );
        painter.text(
            rect.left_top() + egui::vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            run.label.replace('\n', " · "),
            egui::FontId::proportional(14.0),
            Color32::WHITE,
        );
        if self.half_width > 0.0 {
            painter.text(
                rect.left_bottom() + egui::vec2(6.0, -4.0),
                egui::Align2::LEFT_BOTTOM,
                format!("face-on, {:.2} across", 2.0 * self.half_width),
                egui::FontId::proportional(11.0),
                Color32::GRAY,
            );
        }
        // The sample at the shown time (the series runs on to the frontier).
        let shown = self.status.shown_time;
        let now = sample_at(&run.samples, shown).or(run.samples.first());
        ui.label(
            RichText::new(match now {
                Some(s) => format!("A2 {:.3}   r50 {:.3}   (t = {:.2})", s.a2, s.r50, s.time),
                None => "A2 —".to_string(),
            })
            .monospace()
            .small(),
        );
        ui.add_enabled_ui(idle, |ui| {
            ui.horizontal(|ui| {
                let edit = &mut self.edits[k];
                let label = ui.label("δ");
                ui.add(
                    egui::DragValue::new(edit)
                        .range(DISPERSION_RANGE)
                        .speed(0.01)
                        .min_decimals(2),
                )
                .labelled_by(label.id);
                let changed = *edit != run.delta;
                if ui
                    .add_enabled(changed, egui::Button::new("Restart this run"))
                    .on_hover_text(
                        "restarts only this run at the new δ and catches it up to the \
                         others (the others keep their states)",
                    )
                    .clicked()
                {
                    commands.push(PlayerCommand::SetDelta {
                        run: k,
                        delta: *edit,
                    });
                }
            });
        });
    }
}

/// Every run's A2(t) on one plot, the shown time as a vertical line and the particle
/// noise floor of A2 (sqrt(π / 4N) for the N particles within r90) dashed.
fn a2_plot_ui(ui: &mut egui::Ui, status: &ExplorerStatus) {
    ui.label(RichText::new("A2 (m = 2 amplitude within r90) against simulation time").strong());
    Plot::new("explorer a2")
        .legend(Legend::default().text_style(egui::TextStyle::Small))
        .allow_scroll(false)
        .include_y(0.0)
        .show(ui, |p| {
            for (k, run) in status.runs.iter().enumerate() {
                let points: Vec<[f64; 2]> = run.samples.iter().map(|s| [s.time, s.a2]).collect();
                p.line(
                    Line::new(run.label.replace('\n', " "), PlotPoints::from(points))
                        .color(run_colour(k))
                        .width(1.8),
                );
            }
            if let Some(n) = status.runs.iter().map(|r| r.particles).max() {
                let floor = crate::analysis::spectrum::mode_noise_floor(0.9 * n as f64);
                p.hline(
                    HLine::new("noise floor", floor)
                        .color(Color32::GRAY)
                        .style(LineStyle::dashed_loose()),
                );
            }
            p.vline(
                VLine::new("shown time", status.shown_time)
                    .color(Color32::from_rgb(240, 190, 60))
                    .width(1.0),
            );
        });
}
