//! Diagnostics over simulation time for the current run and the previous one (so a
//! change of δ can be compared live), drawn with egui_plot.

use egui::Color32;
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints};

use crate::sim::Diagnostics;

/// Samples kept per run; beyond it every other sample is dropped (the plot keeps its
/// whole time span at half the resolution).
pub const MAX_SAMPLES: usize = 4096;

/// The diagnostics of one run.
#[derive(Clone, Debug, Default)]
pub struct RunHistory {
    /// Run number (the simulation's generation).
    pub generation: u64,
    /// Legend label (preset and δ).
    pub label: String,
    /// Samples in time order.
    pub samples: Vec<Diagnostics>,
}

/// The current run and the previous one.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// The run on the dome.
    pub current: Option<RunHistory>,
    /// The run before it (kept for comparison).
    pub previous: Option<RunHistory>,
}

impl History {
    /// A new run starts: the current one becomes the previous one (if it has samples).
    pub fn start_run(&mut self, generation: u64, label: String) {
        if let Some(c) = self.current.take() {
            if c.generation == generation {
                self.current = Some(c);
                return;
            }
            if c.samples.len() > 1 {
                self.previous = Some(c);
            }
        }
        self.current = Some(RunHistory {
            generation,
            label,
            samples: Vec::new(),
        });
    }

    /// Adds a sample of run `generation` (ignored for other runs and out-of-order times).
    pub fn push(&mut self, generation: u64, d: Diagnostics) {
        let Some(c) = &mut self.current else { return };
        if c.generation != generation || c.samples.last().is_some_and(|l| l.time > d.time) {
            return;
        }
        c.samples.push(d);
        if c.samples.len() > MAX_SAMPLES {
            let kept: Vec<Diagnostics> = c.samples.iter().step_by(2).copied().collect();
            c.samples = kept;
        }
    }
}

type Getter = fn(&Diagnostics) -> f64;

fn series(run: &RunHistory, get: Getter) -> PlotPoints<'static> {
    PlotPoints::from(
        run.samples
            .iter()
            .map(|d| [d.time, get(d)])
            .collect::<Vec<[f64; 2]>>(),
    )
}

fn plot_ui(
    ui: &mut egui::Ui,
    id: &str,
    title: &str,
    history: &History,
    curves: &[(&str, Color32, Getter)],
    size: egui::Vec2,
) {
    ui.vertical(|ui| {
        ui.label(egui::RichText::new(title).strong());
        let mut plot = Plot::new(id)
            .width(size.x)
            .height(size.y)
            .allow_scroll(false)
            .show_x(false);
        if curves.len() > 1 {
            plot = plot.legend(Legend::default().text_style(egui::TextStyle::Small));
        }
        plot.show(ui, |p| {
            for (name, colour, get) in curves {
                if let Some(prev) = &history.previous {
                    p.line(
                        Line::new(name.to_string(), series(prev, *get))
                            .color(colour.gamma_multiply(0.5))
                            .style(LineStyle::dashed_loose())
                            .allow_hover(false),
                    );
                }
                if let Some(cur) = &history.current {
                    p.line(
                        Line::new(name.to_string(), series(cur, *get))
                            .color(*colour)
                            .width(1.6),
                    );
                }
            }
        });
    });
}

/// Draws the four plots in a 2 × 2 grid filling the available space.
pub fn plots_ui(history: &History, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.label(egui::RichText::new("Diagnostics vs sim time").strong());
        ui.separator();
        let label = |r: &Option<RunHistory>| {
            r.as_ref()
                .map_or_else(|| "—".to_string(), |r| r.label.clone())
        };
        ui.label(format!("solid: {}", label(&history.current)));
        ui.separator();
        ui.label(
            egui::RichText::new(format!(
                "dashed: previous run ({})",
                label(&history.previous)
            ))
            .weak(),
        );
    });
    let avail = ui.available_size();
    let size = egui::vec2(
        ((avail.x - 16.0) / 2.0).max(120.0),
        ((avail.y - 52.0) / 2.0).max(60.0),
    );
    let energy: [(&str, Color32, Getter); 4] = [
        ("total", Color32::from_rgb(240, 240, 240), |d| {
            d.total_energy
        }),
        ("kinetic", Color32::from_rgb(240, 140, 60), |d| d.kinetic),
        ("potential", Color32::from_rgb(90, 150, 240), |d| {
            d.potential
        }),
        ("thermal", Color32::from_rgb(220, 80, 120), |d| d.thermal),
    ];
    ui.horizontal(|ui| {
        plot_ui(ui, "energy plot", "Energy", history, &energy, size);
        plot_ui(
            ui,
            "a2 plot",
            "A2 (m = 2 amplitude)",
            history,
            &[("A2", Color32::from_rgb(120, 220, 140), |d| d.a2)],
            size,
        );
    });
    ui.horizontal(|ui| {
        plot_ui(
            ui,
            "density plot",
            "Max density",
            history,
            &[("max ρ", Color32::from_rgb(250, 200, 80), |d| d.max_density)],
            size,
        );
        plot_ui(
            ui,
            "r50 plot",
            "Half-mass radius r50",
            history,
            &[("r50", Color32::from_rgb(180, 140, 250), |d| d.r50)],
            size,
        );
    });
}
