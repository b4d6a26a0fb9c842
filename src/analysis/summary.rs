//! The per-run summary of the study (`summary.csv`): A2's growth and noise floor, the
//! azimuthal spectrum's power excess and coherence per m at the figure time, vertical
//! dispersion, Lagrangian radii and the conservation errors of each run.

use std::fmt::Write as _;

use super::spectrum::{MODES, mode_noise_floor};
use super::study::{MIN_BIN_COUNT, RunRecord};
use crate::sim::config::{KernelKind, Reconstruction, Surface};

/// Per-run numbers of the summary table (also used by the tests and the report).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Reading of delta.
    pub reading: String,
    /// delta.
    pub delta: f64,
    /// Particles.
    pub particles: usize,
    /// Kernel.
    pub kernel: KernelKind,
    /// Grid cells per side.
    pub grid: usize,
    /// Box side.
    pub box_size: f64,
    /// Surface rule of the pressure flux (`vacuum` or `literal`).
    pub surface: Surface,
    /// Reconstruction of the pressure flux (`constant` or `linear`).
    pub reconstruction: Reconstruction,
    /// Isolated gravity boundaries.
    pub isolated: bool,
    /// End time.
    pub until: f64,
    /// Steps.
    pub steps: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Noise floor of the global A2 (particles within r90).
    pub a2_floor: f64,
    /// A2 at the figure time.
    pub a2_fig: f64,
    /// Largest A2 and its time.
    pub a2_max: f64,
    /// Time of `a2_max`.
    pub t_a2_max: f64,
    /// First time A2 exceeds 5 times its noise floor (NaN: never).
    pub t_a2_5floor: f64,
    /// Spectrum at the figure time: power excess Z_m, m = 1..4.
    pub z: [f64; MODES],
    /// Radial phase coherence C_m at the figure time.
    pub coherence: [f64; MODES],
    /// Bins with A_m > 3 floor at the figure time.
    pub significant: [usize; MODES],
    /// Bins used at the figure time.
    pub bins_used: usize,
    /// Dominant m at the figure time.
    pub dominant_m: usize,
    /// sigma_z at t = 0 and t = 0.5 (the residual vertical dispersion).
    pub sigma_z0: f64,
    /// See `sigma_z0`.
    pub sigma_z05: f64,
    /// r50 at t = 0 and at the end.
    pub r50_0: f64,
    /// See `r50_0`.
    pub r50_end: f64,
    /// E_end - E_0 (code units).
    pub de: f64,
    /// (E_end - E_0) / |W_0| (W_0: the periodic, zero-mean potential energy at t = 0,
    /// which depends on the box size).
    pub de_rel: f64,
    /// (Lz_end - Lz_0) / Lz_0.
    pub dlz_rel: f64,
    /// Largest max_density of the run and its time.
    pub max_density: f64,
    /// Time of `max_density`.
    pub t_max_density: f64,
}

/// Header of `summary.csv`.
pub const SUMMARY_HEADER: &str = "reading,delta,particles,kernel,grid,box_size,boundary,surface,reconstruction,until,steps,wall_s,a2_floor,a2_fig,a2_max,t_a2_max,t_a2_5floor,Z1,Z2,Z3,Z4,C1,C2,C3,C4,sig1,sig2,sig3,sig4,bins_used,dominant_m,sigma_z0,sigma_z05,r50_0,r50_end,dE,dE_over_W0,dLz_over_Lz0,max_density,t_max_density";

impl RunSummary {
    /// The CSV row of [`SUMMARY_HEADER`].
    pub fn csv_row(&self) -> String {
        let mut s = format!(
            "{},{},{},{},{},{},{},{},{},{},{},{:.1},{:.4e},{:.4e},{:.4e},{:.3},{:.3}",
            self.reading,
            self.delta,
            self.particles,
            <&str>::from(self.kernel),
            self.grid,
            self.box_size,
            if self.isolated {
                "isolated"
            } else {
                "periodic"
            },
            <&str>::from(self.surface),
            <&str>::from(self.reconstruction),
            self.until,
            self.steps,
            self.wall_s,
            self.a2_floor,
            self.a2_fig,
            self.a2_max,
            self.t_a2_max,
            self.t_a2_5floor
        );
        write_mode_columns(&mut s, &self.z, &self.coherence, &self.significant);
        let _ = write!(
            s,
            ",{},{},{:.4},{:.4},{:.4},{:.4},{:.4e},{:.4e},{:.4e},{:.4},{:.3}",
            self.bins_used,
            self.dominant_m,
            self.sigma_z0,
            self.sigma_z05,
            self.r50_0,
            self.r50_end,
            self.de,
            self.de_rel,
            self.dlz_rel,
            self.max_density,
            self.t_max_density
        );
        s
    }
}

/// Summarises one run at `figure_time`.
pub fn summarise(r: &RunRecord, figure_time: f64) -> RunSummary {
    let t = r.column("time");
    let a2 = r.column("a2");
    let floor = mode_noise_floor(0.9 * r.spec.particles as f64);
    let mut s = RunSummary {
        reading: r.spec.reading_name().to_string(),
        delta: r.spec.delta,
        particles: r.spec.particles,
        kernel: r.spec.kernel,
        grid: r.spec.grid,
        box_size: r.spec.box_size,
        surface: r.spec.surface,
        reconstruction: r.spec.reconstruction,
        isolated: r.spec.isolated,
        until: r.spec.until,
        steps: r.cost.steps,
        wall_s: r.cost.wall_s,
        a2_floor: floor,
        a2_fig: r.at("a2", figure_time),
        t_a2_5floor: f64::NAN,
        ..Default::default()
    };
    for (i, (&ti, &ai)) in t.iter().zip(&a2).enumerate() {
        if ai > s.a2_max || i == 0 {
            s.a2_max = ai;
            s.t_a2_max = ti;
        }
        if s.t_a2_5floor.is_nan() && ai > 5.0 * floor {
            s.t_a2_5floor = ti;
        }
    }
    if let Some(sp) = r.spectrum_at(figure_time) {
        let sum = sp.summary(MIN_BIN_COUNT);
        s.z = sum.power_excess;
        s.coherence = sum.coherence;
        s.significant = sum.significant_bins;
        s.bins_used = sum.bins_used;
        s.dominant_m = sum.dominant_m();
    }
    s.sigma_z0 = r.at("sigma_z", 0.0);
    s.sigma_z05 = r.at("sigma_z", 0.5);
    s.r50_0 = r.at("r50", 0.0);
    s.r50_end = r.at("r50", r.spec.until);
    let (e0, w0) = (r.at("total_energy", 0.0), r.at("potential", 0.0));
    s.de = r.at("total_energy", r.spec.until) - e0;
    s.de_rel = s.de / w0.abs();
    let lz0 = r.at("angular_momentum_z", 0.0);
    s.dlz_rel = (r.at("angular_momentum_z", r.spec.until) - lz0) / lz0;
    for (&ti, &d) in t.iter().zip(&r.column("max_density")) {
        if d > s.max_density {
            s.max_density = d;
            s.t_max_density = ti;
        }
    }
    s
}

/// The per-m CSV columns of a spectrum summary: power excess z_m (2 decimals), phase
/// coherence (3 decimals) and significant bins, each for m = 1..=MODES.
pub(super) fn write_mode_columns(
    out: &mut String,
    power_excess: &[f64; MODES],
    coherence: &[f64; MODES],
    significant: &[usize; MODES],
) {
    for v in power_excess {
        let _ = write!(out, ",{v:.2}");
    }
    for v in coherence {
        let _ = write!(out, ",{v:.3}");
    }
    for v in significant {
        let _ = write!(out, ",{v}");
    }
}
