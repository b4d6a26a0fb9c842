//! The study's outputs from finished runs: combined CSVs, per-run summary, 2x2 density
//! figures (one colour scale) at a chosen time and as a sequence, A2(t), r50(t),
//! sigma_z(t) and the per-m power excess Z_m(t).

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use super::plot::{
    DensityPanel, LinePlot, Series, density_figure, line_plot, line_plot_grid, palette,
};
use super::spectrum::{MODES, mode_noise_floor};
use super::study::{MIN_BIN_COUNT, PANEL_LETTERS, PAPER_DELTAS, RunCode, RunRecord, StudyError};
use super::summary::{SUMMARY_HEADER, summarise, write_mode_columns};
use crate::sim::config::DispersionMode;

/// What to draw.
#[derive(Clone, Debug)]
pub struct FigureOptions {
    /// Readings of delta, one figure set each.
    pub readings: Vec<String>,
    /// Time of the 2x2 figures.
    pub figure_time: f64,
}

fn write(path: &Path, text: &str) -> Result<(), StudyError> {
    fs::write(path, text).map_err(|e| StudyError::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

/// "δ = 0.3 (b)": the paper's panel letter for its four deltas, none for the others.
fn delta_label(d: f64) -> String {
    match PAPER_DELTAS.iter().position(|&p| p == d) {
        Some(i) => format!("δ = {d} ({})", PANEL_LETTERS[i]),
        None => format!("δ = {d}"),
    }
}

/// The log10 colour range shared by a set of maps: from the largest surface density
/// down 3.5 decades.
fn colour_range<'a>(maps: impl Iterator<Item = &'a super::projection::ProjectedMap>) -> (f64, f64) {
    let max = maps.map(|m| m.max() as f64).fold(1e-30, f64::max);
    let hi = max.log10();
    (hi - 3.5, hi)
}

/// Half width shown in the density figures (the sphere has radius 1).
pub const SHOW_HALF_WIDTH: f64 = 1.4;

/// Writes every output of `records` into `out` and returns the paths written.
pub fn write_all(
    records: &[RunRecord],
    out: &Path,
    opt: &FigureOptions,
) -> Result<Vec<PathBuf>, StudyError> {
    let mut written = Vec::new();
    let fig_dir = out.join("figures");
    fs::create_dir_all(fig_dir.join("sequence")).map_err(|e| StudyError::Io {
        path: fig_dir.clone(),
        source: e,
    })?;
    for (name, text) in combined_tables(records, opt.figure_time) {
        let path = out.join(name);
        write(&path, &text)?;
        written.push(path);
    }
    for reading in &opt.readings {
        let runs: Vec<&RunRecord> = records
            .iter()
            .filter(|r| r.spec.reading_name() == reading)
            .collect();
        if runs.is_empty() {
            continue;
        }
        let family = Family {
            reading,
            setup: setup_label(&runs[0].spec),
            runs,
            dir: &fig_dir,
        };
        family.density_figures(opt.figure_time, &mut written)?;
        family.time_series(&mut written)?;
        family.radial_profiles(opt.figure_time, &mut written)?;
        family.power_excess(&mut written)?;
    }
    Ok(written)
}

/// The leading columns of every combined CSV: what the run was.
fn run_columns(r: &RunRecord) -> String {
    format!(
        "{},{},{},{},{},{},{},{},{}",
        r.spec.reading_name(),
        r.spec.delta,
        r.spec.particles,
        r.spec.kernel_name(),
        r.spec.grid,
        r.spec.box_size,
        if r.spec.isolated {
            "isolated"
        } else {
            "periodic"
        },
        r.spec.surface_name(),
        r.spec.reconstruction_name()
    )
}

/// Header of [`run_columns`].
const RUN_COLUMNS_HEADER: &str =
    "reading,delta,particles,kernel,grid,box_size,boundary,surface,reconstruction";

/// The combined CSVs of every run: diagnostics, spectra, mode summaries and the per-run
/// summary at `figure_time`, as (file name, contents).
fn combined_tables(records: &[RunRecord], figure_time: f64) -> [(&'static str, String); 4] {
    let mut diag = String::new();
    let mut spec = String::new();
    let mut modes = format!(
        "{RUN_COLUMNS_HEADER},time,bins_used,Z1,Z2,Z3,Z4,C1,C2,C3,C4,sig1,sig2,sig3,sig4,dominant_m,a2,a2_floor,r50\n",
    );
    let mut summary = format!("{SUMMARY_HEADER}\n");
    for (k, r) in records.iter().enumerate() {
        if k == 0 {
            let _ = writeln!(diag, "{RUN_COLUMNS_HEADER},{}", r.columns.join(","));
            let _ = writeln!(
                spec,
                "{RUN_COLUMNS_HEADER},{}",
                super::study::SPECTRUM_HEADER
            );
        }
        let p = run_columns(r);
        let leading = format!("{p},");
        for row in &r.rows {
            let vals: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
            let _ = writeln!(diag, "{p},{}", vals.join(","));
        }
        for sp in &r.spectra {
            super::study::spectrum_rows(sp, &leading, &mut spec);
            let s = sp.summary(MIN_BIN_COUNT);
            let _ = write!(modes, "{p},{:.4},{}", sp.time, s.bins_used);
            write_mode_columns(
                &mut modes,
                &s.power_excess,
                &s.coherence,
                &s.significant_bins,
            );
            let _ = writeln!(
                modes,
                ",{},{:.4e},{:.4e},{:.4}",
                s.dominant_m(),
                r.at("a2", sp.time),
                mode_noise_floor(0.9 * r.spec.particles as f64),
                r.at("r50", sp.time)
            );
        }
        let _ = writeln!(summary, "{}", summarise(r, figure_time).csv_row());
    }
    [
        ("diagnostics_all.csv", diag),
        ("spectra_all.csv", spec),
        ("modes.csv", modes),
        ("summary.csv", summary),
    ]
}

/// The figures' subtitle: what the runs of one reading share.
fn setup_label(s0: &super::study::RunSpec) -> String {
    format!(
        "{} particles, {}^3, L = {}, {}{}",
        s0.particles,
        s0.grid,
        s0.box_size,
        s0.kernel_name().to_uppercase(),
        s0.flux_label()
    )
}

/// The runs of one reading of delta, and where their figures go.
struct Family<'a> {
    reading: &'a str,
    setup: String,
    runs: Vec<&'a RunRecord>,
    dir: &'a Path,
}

impl Family<'_> {
    /// The 2x2 density figure at `figure_time` (one colour scale) and the sequence of
    /// them (one colour scale over the whole sequence).
    fn density_figures(
        &self,
        figure_time: f64,
        written: &mut Vec<PathBuf>,
    ) -> Result<(), StudyError> {
        let (reading, setup) = (self.reading, &self.setup);
        let maps: Vec<_> = self
            .runs
            .iter()
            .filter_map(|r| r.map_at(figure_time).map(|m| (r, m)))
            .collect();
        let (lo, hi) = colour_range(maps.iter().map(|(_, m)| *m));
        let panels: Vec<DensityPanel<'_>> = maps
            .iter()
            .map(|(r, m)| DensityPanel {
                map: m,
                label: delta_label(r.spec.delta),
            })
            .collect();
        let t_fig = maps.first().map(|(_, m)| m.time).unwrap_or(figure_time);
        let path = self.dir.join(format!("density_{reading}_t{t_fig:.1}.png"));
        let title = face_on_title(reading, t_fig, setup);
        density_figure(&panels, &title, SHOW_HALF_WIDTH, lo, hi, &path)?;
        written.push(path);

        let all_maps = self.runs.iter().flat_map(|r| r.maps.iter());
        let (lo, hi) = colour_range(all_maps);
        let n_snap = self.runs.iter().map(|r| r.maps.len()).min().unwrap_or(0);
        for i in 0..n_snap {
            let panels: Vec<DensityPanel<'_>> = self
                .runs
                .iter()
                .map(|r| DensityPanel {
                    map: &r.maps[i],
                    label: delta_label(r.spec.delta),
                })
                .collect();
            let t = self.runs[0].maps[i].time;
            let path = self
                .dir
                .join("sequence")
                .join(format!("density_{reading}_{i:03}.png"));
            let title = face_on_title(reading, t, setup);
            density_figure(&panels, &title, SHOW_HALF_WIDTH, lo, hi, &path)?;
            written.push(path);
        }
        Ok(())
    }

    /// One line per run of `column` against time.
    fn series_of(&self, column: &str) -> Vec<Series> {
        self.runs
            .iter()
            .enumerate()
            .map(|(i, r)| Series {
                label: format!("δ = {}", r.spec.delta),
                points: r.column("time").into_iter().zip(r.column(column)).collect(),
                colour: palette(i),
                dashed: false,
            })
            .collect()
    }

    /// A2(t) with its noise floor, then r50, sigma_z and the largest cell density.
    fn time_series(&self, written: &mut Vec<PathBuf>) -> Result<(), StudyError> {
        let (reading, setup) = (self.reading, &self.setup);
        let s0 = &self.runs[0].spec;
        let floor = mode_noise_floor(0.9 * s0.particles as f64);
        let mut series = self.series_of("a2");
        let t_end = s0.until;
        series.push(Series {
            label: format!("noise floor sqrt(π/4N) = {floor:.1e}"),
            points: vec![(0.0, floor), (t_end, floor)],
            colour: palette(7),
            dashed: true,
        });
        series.push(Series {
            label: "5 x floor".into(),
            points: vec![(0.0, 5.0 * floor), (t_end, 5.0 * floor)],
            colour: palette(6),
            dashed: true,
        });
        let path = self.dir.join(format!("a2_{reading}.png"));
        line_plot(
            &LinePlot {
                title: format!("m = 2 amplitude A2 within r90, {reading} δ ({setup})"),
                x_label: "time t".into(),
                y_label: "log10 A2".into(),
                log_y: true,
                series,
            },
            &path,
        )?;
        written.push(path);

        for (col, name, ylab, log) in [
            ("r50", "r50", "half-mass radius r50", false),
            ("sigma_z", "sigma_z", "log10 σ_z (v_z - a z residual)", true),
            ("max_density", "max_density", "log10 max cell density", true),
        ] {
            let path = self.dir.join(format!("{name}_{reading}.png"));
            line_plot(
                &LinePlot {
                    title: format!("{ylab}, {reading} δ ({setup})"),
                    x_label: "time t".into(),
                    y_label: ylab.into(),
                    log_y: log,
                    series: self.series_of(col),
                },
                &path,
            )?;
            written.push(path);
        }
        Ok(())
    }

    /// A_m(R) / floor(R) at `figure_time`, one panel per delta.
    fn radial_profiles(
        &self,
        figure_time: f64,
        written: &mut Vec<PathBuf>,
    ) -> Result<(), StudyError> {
        let plots: Vec<LinePlot> = self
            .runs
            .iter()
            .filter_map(|r| r.spectrum_at(figure_time).map(|sp| (r, sp)))
            .map(|(r, sp)| {
                let bins: Vec<_> = sp
                    .bins
                    .iter()
                    .filter(|b| b.count >= MIN_BIN_COUNT)
                    .collect();
                let mut series: Vec<Series> = (0..MODES)
                    .map(|m| Series {
                        label: format!("m = {}", m + 1),
                        points: bins
                            .iter()
                            .map(|b| (0.5 * (b.r_in + b.r_out), b.amplitude[m] / b.floor()))
                            .collect(),
                        colour: palette(m),
                        dashed: false,
                    })
                    .collect();
                let r_max = bins.last().map(|b| b.r_out).unwrap_or(1.0);
                series.push(Series {
                    label: "3 x floor".into(),
                    points: vec![(0.0, 3.0), (r_max, 3.0)],
                    colour: palette(7),
                    dashed: true,
                });
                LinePlot {
                    title: format!("{}, t = {:.1}", delta_label(r.spec.delta), sp.time),
                    x_label: "cylindrical radius R".into(),
                    y_label: "log10 (A_m / floor)".into(),
                    log_y: true,
                    series,
                }
            })
            .collect();
        let (reading, setup) = (self.reading, &self.setup);
        let path = self.dir.join(format!("radial_{reading}.png"));
        line_plot_grid(
            &plots,
            2,
            2,
            &format!("A_m(R) / noise floor, {reading} δ ({setup})"),
            &path,
        )?;
        written.push(path);
        Ok(())
    }

    /// Power excess Z_m(t), one panel per delta.
    fn power_excess(&self, written: &mut Vec<PathBuf>) -> Result<(), StudyError> {
        let plots: Vec<LinePlot> = self
            .runs
            .iter()
            .map(|r| {
                let mut series: Vec<Series> = (0..MODES)
                    .map(|m| Series {
                        label: format!("m = {}", m + 1),
                        points: excess_points(r, m),
                        colour: palette(m),
                        dashed: false,
                    })
                    .collect();
                series.push(Series {
                    label: "noise 3σ".into(),
                    points: vec![(0.0, 3.0), (r.spec.until, 3.0)],
                    colour: palette(7),
                    dashed: true,
                });
                LinePlot {
                    title: delta_label(r.spec.delta),
                    x_label: "time t".into(),
                    y_label: "log10 max(Z_m, 0.1)".into(),
                    log_y: true,
                    series,
                }
            })
            .collect();
        let (reading, setup) = (self.reading, &self.setup);
        let path = self.dir.join(format!("modes_{reading}.png"));
        line_plot_grid(
            &plots,
            2,
            2,
            &format!("Power excess Z_m(t), {reading} δ ({setup})"),
            &path,
        )?;
        written.push(path);
        Ok(())
    }
}

/// Compares finished runs from several studies (particle counts, kernels, codes):
/// writes `compare_summary.csv` (one row per run: its code, then [`SUMMARY_HEADER`], at
/// each run's end time) and, for every delta present,
/// `figures/compare_{a2,sigma_z,r50,lz,z24}_d<delta>.png` with one line per run, and
/// `compare_face_on_d<delta>_n<N>_g<grid>.png`, each of this code's runs beside another
/// code's ([`COMPARE_FACE_ON_TIMES`]). A2
/// is shown in units of its own noise floor so that different particle counts compare.
pub fn write_comparison(records: &[RunRecord], out: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let mut written = Vec::new();
    let fig_dir = out.join("figures");
    fs::create_dir_all(&fig_dir).map_err(|e| StudyError::Io {
        path: fig_dir.clone(),
        source: e,
    })?;
    let mut summary = format!("code,{SUMMARY_HEADER}\n");
    for r in records {
        let _ = writeln!(
            summary,
            "{},{}",
            r.spec.code.name(),
            summarise(r, r.spec.until).csv_row()
        );
    }
    let path = out.join("compare_summary.csv");
    write(&path, &summary)?;
    written.push(path);
    let mut deltas: Vec<f64> = records.iter().map(|r| r.spec.delta).collect();
    deltas.sort_by(f64::total_cmp);
    deltas.dedup();
    for d in deltas {
        let runs: Vec<&RunRecord> = records.iter().filter(|r| r.spec.delta == d).collect();
        line_comparisons(&runs, d, &fig_dir, &mut written)?;
        face_on_pairs(&runs, d, &fig_dir, &mut written)?;
    }
    Ok(written)
}

/// The line plots of one delta's runs against time: A2 over its noise floor, sigma_z,
/// r50, L_z, and the power excess Z_4 and Z_2.
fn line_comparisons(
    runs: &[&RunRecord],
    d: f64,
    fig_dir: &Path,
    written: &mut Vec<PathBuf>,
) -> Result<(), StudyError> {
    let label = |r: &RunRecord| {
        if r.spec.code != RunCode::Vplanet {
            return format!(
                "{} N={} (its own gravity and hydrodynamics)",
                r.spec.code.name().to_uppercase(),
                r.spec.particles
            );
        }
        format!(
            "{} N={} {} {}^3 L={}{}",
            r.spec.reading_name(),
            r.spec.particles,
            r.spec.kernel_name().to_uppercase(),
            r.spec.grid,
            r.spec.box_size,
            r.spec.flux_label()
        )
    };
    let colour = |i: usize| palette(i);
    // One line per run: dashed for the absolute reading of δ.
    let run_series = |i: usize, r: &RunRecord, points: Vec<(f64, f64)>| Series {
        label: label(r),
        points,
        colour: colour(i),
        dashed: r.spec.reading == DispersionMode::Absolute,
    };
    let a2: Vec<Series> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let f = mode_noise_floor(0.9 * r.spec.particles as f64);
            let points = column_vs_time(r, "a2");
            run_series(i, r, points.into_iter().map(|(t, a)| (t, a / f)).collect())
        })
        .collect();
    let of_column = |name: &str| -> Vec<Series> {
        let each = runs.iter().enumerate();
        each.map(|(i, r)| run_series(i, r, column_vs_time(r, name)))
            .collect()
    };
    let (sz, r50, lz) = (
        of_column("sigma_z"),
        of_column("r50"),
        of_column("angular_momentum_z"),
    );
    let z4: Vec<Series> = runs
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            [1usize, 3].map(|m| Series {
                label: format!("m = {} {}", m + 1, label(r)),
                points: excess_points(r, m),
                colour: colour(i),
                dashed: m == 1,
            })
        })
        .collect();
    for (name, title, ylab, log, series) in [
        (
            "a2",
            format!("A2 / noise floor, δ = {d} (dashed: absolute δ)"),
            "log10 (A2 / sqrt(π/4N))",
            true,
            a2,
        ),
        (
            "sigma_z",
            format!("residual vertical dispersion σ_z, δ = {d} (dashed: absolute δ)"),
            "log10 σ_z",
            true,
            sz,
        ),
        (
            "r50",
            format!("half-mass radius r50, δ = {d} (dashed: absolute δ)"),
            "r50",
            false,
            r50,
        ),
        (
            "lz",
            format!("angular momentum L_z of every particle, δ = {d}"),
            "L_z",
            false,
            lz,
        ),
        (
            "z24",
            format!("power excess Z_4 (solid) and Z_2 (dashed), δ = {d}"),
            "log10 max(Z_m, 0.1)",
            true,
            z4,
        ),
    ] {
        let path = fig_dir.join(format!("compare_{name}_d{d}.png"));
        super::plot::render_png(1000, 650, &path, |root| {
            super::plot::draw_line_plot(
                root,
                &LinePlot {
                    title,
                    x_label: "time t".into(),
                    y_label: ylab.into(),
                    log_y: log,
                    series,
                },
            )
        })?;
        written.push(path);
    }
    Ok(())
}

/// Times of the face-on comparison: the paper's arms at t = 4.5 and their winding at 6.
pub const COMPARE_FACE_ON_TIMES: [f64; 2] = [4.5, 6.0];

/// For each run of this code beside each run of another code (one delta): their face-on
/// maps at [`COMPARE_FACE_ON_TIMES`] (the later one no later than either run's last map),
/// run by row and time by column, on one colour scale
/// (`compare_face_on_d<delta>_n<N>_g<grid>.png`, named by this code's run).
fn face_on_pairs(
    runs: &[&RunRecord],
    delta: f64,
    fig_dir: &Path,
    written: &mut Vec<PathBuf>,
) -> Result<(), StudyError> {
    let ours = runs.iter().filter(|r| r.spec.code == RunCode::Vplanet);
    for a in ours {
        for b in runs.iter().filter(|r| r.spec.code != RunCode::Vplanet) {
            // A run that ended before t = 6 (an interrupted run of the other code) is
            // compared at its last map instead, both runs at the same time.
            let last = |r: &RunRecord| r.maps.last().map_or(0.0, |m| m.time);
            let t_last = last(a).min(last(b));
            if t_last < COMPARE_FACE_ON_TIMES[0] + 0.5 {
                continue;
            }
            let times = COMPARE_FACE_ON_TIMES.map(|t| t.min(t_last));
            let mut panels = Vec::new();
            for r in [a, b] {
                for t in times {
                    if let Some(m) = r.map_at(t).filter(|m| (m.time - t).abs() < 0.26) {
                        panels.push((m, format!("{} t = {:.1}", run_name(r), m.time)));
                    }
                }
            }
            if panels.len() != 4 {
                continue;
            }
            let (lo, hi) = colour_range(panels.iter().map(|(m, _)| *m));
            let panels: Vec<DensityPanel<'_>> = panels
                .into_iter()
                .map(|(map, label)| DensityPanel { map, label })
                .collect();
            let path = fig_dir.join(format!(
                "compare_face_on_d{delta}_n{}_g{}.png",
                a.spec.particles, a.spec.grid
            ));
            let title = format!("Face-on projected density, δ = {delta} (one colour scale)");
            density_figure(&panels, &title, SHOW_HALF_WIDTH, lo, hi, &path)?;
            written.push(path);
        }
    }
    Ok(())
}

/// A run's short name in panel captions: the code, N and, for this code, its grid.
fn run_name(r: &RunRecord) -> String {
    match r.spec.code {
        RunCode::Vplanet => format!("vplanet N={} {}³", r.spec.particles, r.spec.grid),
        c => format!("{} N={}", c.name().to_uppercase(), r.spec.particles),
    }
}

/// Title of a face-on density figure of the `reading` runs at time `t`.
fn face_on_title(reading: &str, t: f64, setup: &str) -> String {
    format!("Face-on projected density, {reading} δ, t = {t:.2} ({setup})")
}

/// (time, value) of the diagnostics column `name` of `r`.
fn column_vs_time(r: &RunRecord, name: &str) -> Vec<(f64, f64)> {
    r.column("time").into_iter().zip(r.column(name)).collect()
}

/// (time, Z_m) of every stored spectrum of `r`, Z floored at 0.1 for the log axis.
fn excess_points(r: &RunRecord, m: usize) -> Vec<(f64, f64)> {
    r.spectra
        .iter()
        .map(|sp| {
            let z = sp.summary(MIN_BIN_COUNT).power_excess[m];
            (sp.time, z.max(0.1))
        })
        .collect()
}
