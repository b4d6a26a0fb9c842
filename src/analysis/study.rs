//! One run of the delta-sweep study and the files it leaves.
//!
//! A run is one paper preset (`paper-delta-<delta>`) with a reading of delta
//! (`absolute` or `relative`), a particle count, a kernel and an end time. It writes into
//! `<out>/runs/<tag>/`:
//! - `diagnostics.csv`: `vplanet::sim::CSV_HEADER` plus `sigma_z,a2_floor`, every
//!   `diag_every` steps and at every snapshot time;
//! - `spectrum.csv`: the azimuthal spectrum (m = 1..4) in radial bins at every snapshot;
//! - `map_<i>.bin`: the face-on projected density at every snapshot
//!   ([`ProjectedMap::to_bytes`]);
//! - `done`: written last, so an interrupted run is redone and a finished one is reused.

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::sim::config::{DispersionMode, KernelKind, Reconstruction, Surface};
use crate::sim::{CSV_HEADER, Diagnostics, Particles, Preset, SimError, Simulation};

use super::projection::{ProjectedMap, centre_of_mass, project_face_on};
use super::spectrum::vertical_dispersion;
use super::spectrum::{AzimuthalSpectrum, MODES, RadialBin, azimuthal_spectrum, mode_noise_floor};

mod names;
pub use names::{
    RunCode, allowed_names, kernel_name, parse_kernel, parse_reading, parse_reconstruction,
    parse_surface, parse_tag, reading_name, reconstruction_name, surface_name,
};

/// The paper's box side.
pub const PAPER_BOX: f64 = 3.2;

/// The paper's four dispersions.
pub const PAPER_DELTAS: [f64; 4] = [0.1, 0.3, 0.5, 0.8];
/// The deltas `vplanet reproduce --deltas` takes (the δ map's 0, 0.1, ..., 0.8 and
/// beyond; the presets' range of `initial.dispersion` is 0 ..= 10).
pub const DELTA_RANGE: std::ops::RangeInclusive<f64> = 0.0..=2.0;

/// Panel letters of the paper's figure, by delta index.
pub const PANEL_LETTERS: [char; 4] = ['a', 'b', 'c', 'd'];

/// Radial bin edges of the spectrum (cylindrical R about the centre of mass): 16 bins of
/// 0.075 out to R = 1.2 (3 cells per bin at h = 0.025).
pub fn spectrum_edges() -> Vec<f64> {
    (0..=16).map(|i| 0.075 * i as f64).collect()
}

/// Bins with fewer particles than this are left out of the spectrum summary.
pub const MIN_BIN_COUNT: u64 = 200;

/// Pixels per side of the stored maps, and their half width (the whole box, L/2 = 1.6).
pub const MAP_PIXELS: usize = 256;

/// One run of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Initial dispersion delta (the paper's four run their own presets, others
    /// `paper-delta-0.5` with the dispersion set).
    pub delta: f64,
    /// The reading of delta.
    pub reading: DispersionMode,
    /// Particle count.
    pub particles: usize,
    /// The mass-assignment kernel.
    pub kernel: KernelKind,
    /// Grid cells per side (the paper: 128).
    pub grid: usize,
    /// Box side (the paper: 3.2).
    pub box_size: f64,
    /// Isolated (vacuum) gravity boundaries instead of the paper's periodic box.
    pub isolated: bool,
    /// `simulation.levels`: coarse levels around the isolated grid (0 = none).
    pub levels: u32,
    /// `simulation.surface`: vacuum (the default) or literal.
    pub surface: Surface,
    /// `simulation.reconstruction`: constant (the paper's) or linear.
    pub reconstruction: Reconstruction,
    /// End time.
    pub until: f64,
    /// Time between snapshots (maps and spectra).
    pub snapshot_every: f64,
    /// Steps between diagnostics rows.
    pub diag_every: u64,
    /// `simulation.seed`: the random realisation of the initial particles (the presets'
    /// own is 1).
    pub seed: i64,
    /// The code that ran it: this simulation, or another code whose snapshots were
    /// analysed here ([`crate::analysis::analyse_snapshots`]).
    pub code: RunCode,
}

/// The presets' own seed: runs with it keep their names (no `-s` suffix).
pub const DEFAULT_SEED: i64 = 1;

impl RunSpec {
    /// The non-default choices of the run, for figure titles and legends.
    pub fn flux_label(&self) -> String {
        let mut t = String::new();
        if self.isolated {
            t.push_str(", isolated");
        }
        if self.surface == Surface::Literal {
            t.push_str(", literal");
        }
        if self.reconstruction == Reconstruction::Linear {
            t.push_str(", linear");
        }
        if self.code != RunCode::Vplanet {
            t.push_str(&format!(", {}", self.code.name().to_uppercase()));
        }
        t
    }

    /// The name of this run's reading of delta.
    pub fn reading_name(&self) -> &'static str {
        reading_name(self.reading)
    }

    /// The name of this run's kernel.
    pub fn kernel_name(&self) -> &'static str {
        kernel_name(self.kernel)
    }

    /// The name of this run's surface flux (as `simulation.surface` spells it).
    pub fn surface_name(&self) -> &'static str {
        surface_name(self.surface)
    }

    /// The name of this run's reconstruction (as `simulation.reconstruction` spells it).
    pub fn reconstruction_name(&self) -> &'static str {
        reconstruction_name(self.reconstruction)
    }

    /// The preset of this delta: the paper's own (`paper-delta-<delta>`) for its four,
    /// else `paper-delta-0.5` with `initial.dispersion` set ([`Self::preset`]): the
    /// four files differ only in that value.
    pub fn preset_name(&self) -> String {
        if PAPER_DELTAS.contains(&self.delta) {
            format!("paper-delta-{}", self.delta)
        } else {
            "paper-delta-0.5".into()
        }
    }

    /// Directory name of the run (`-L<box>` is appended when the box is not the paper's,
    /// `-iso` for isolated boundaries, `-lit` for the literal surface flux, `-lin` for
    /// the linear reconstruction, `-lv<N>` for coarse levels and `-s<N>` for a seed other
    /// than the presets'; the defaults add nothing, so older runs keep their names).
    pub fn tag(&self) -> String {
        let mut t = format!(
            "{}-d{}-n{}-{}-g{}",
            self.reading_name(),
            self.delta,
            self.particles,
            self.kernel_name(),
            self.grid
        );
        if self.box_size != PAPER_BOX {
            t.push_str(&format!("-L{}", self.box_size));
        }
        if self.isolated {
            t.push_str("-iso");
        }
        if self.surface == Surface::Literal {
            t.push_str("-lit");
        }
        if self.reconstruction == Reconstruction::Linear {
            t.push_str("-lin");
        }
        if self.levels > 0 {
            t.push_str(&format!("-lv{}", self.levels));
        }
        if self.seed != DEFAULT_SEED {
            t.push_str(&format!("-s{}", self.seed));
        }
        if self.code != RunCode::Vplanet {
            t.push('-');
            t.push_str(self.code.name());
        }
        t
    }

    /// The preset with this run's overrides.
    pub fn preset(&self) -> Result<Preset, crate::sim::ConfigError> {
        let boundary = if self.isolated {
            "isolated"
        } else {
            "periodic"
        };
        Preset::load(
            &self.preset_name(),
            &[
                format!("simulation.particles={}", self.particles),
                format!("simulation.kernel={}", self.kernel_name()),
                format!("simulation.grid={}", self.grid),
                format!("simulation.box_size={}", self.box_size),
                format!("simulation.t_end={}", self.until.max(1e-6)),
                format!("simulation.boundary={boundary}"),
                format!("simulation.surface={}", self.surface_name()),
                format!("simulation.reconstruction={}", self.reconstruction_name()),
                format!("simulation.levels={}", self.levels),
                format!("initial.dispersion_mode={}", self.reading_name()),
                format!("initial.dispersion={}", self.delta),
                format!("simulation.seed={}", self.seed),
            ],
        )
    }

    /// Snapshot times 0, every, 2 every, ..., until (the end time always included).
    pub fn snapshot_times(&self) -> Vec<f64> {
        let mut t = Vec::new();
        let mut i = 0u32;
        loop {
            let ti = i as f64 * self.snapshot_every;
            if ti >= self.until - 1e-9 {
                break;
            }
            t.push(ti);
            i += 1;
        }
        t.push(self.until);
        t
    }

    /// The run's directory under `out`.
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join("runs").join(self.tag())
    }
}

/// Header of a run's diagnostics CSV.
pub fn diagnostics_header() -> String {
    format!("{CSV_HEADER},sigma_z,a2_floor")
}

/// Header of a run's spectrum CSV.
pub const SPECTRUM_HEADER: &str = "time,bin,r_in,r_out,count,floor,A1,A2,A3,A4,psi1,psi2,psi3,psi4";

/// One CSV row per radial bin of a spectrum ([`SPECTRUM_HEADER`]), each after `leading`
/// (empty, or the combined tables' run columns with their comma).
pub(super) fn spectrum_rows(s: &AzimuthalSpectrum, leading: &str, out: &mut String) {
    for (i, b) in s.bins.iter().enumerate() {
        let _ = write!(
            out,
            "{leading}{:.6},{},{:.4},{:.4},{},{:.6e}",
            s.time,
            i,
            b.r_in,
            b.r_out,
            b.count,
            b.floor()
        );
        for m in 0..MODES {
            let _ = write!(out, ",{:.6e}", b.amplitude[m]);
        }
        for m in 0..MODES {
            let _ = write!(out, ",{:.6}", b.phase[m]);
        }
        out.push('\n');
    }
}

/// One row: the diagnostics `d` and the dispersion of the particles `p` (of the same
/// time).
pub(super) fn diag_row(d: &Diagnostics, p: &Particles) -> String {
    let com = centre_of_mass(p);
    let mean_vz = p.vz.iter().map(|&v| v as f64).sum::<f64>() / p.len().max(1) as f64;
    let (sigma_z, _) = vertical_dispersion(p, com[2], mean_vz);
    // The a2 of the diagnostics is over the particles within r90.
    let floor = mode_noise_floor(0.9 * p.len() as f64);
    format!("{},{sigma_z:.6e},{floor:.6e}\n", d.csv_row())
}

/// The outputs of one snapshot `i` of a run at time `t`: the face-on map of `p` about its
/// centre of mass (`half_width` on each side) as `dir/map_<i>.bin`, and its spectrum's
/// rows appended to `spec_csv`.
pub(super) fn write_snapshot_outputs(
    p: &Particles,
    half_width: f64,
    t: f64,
    i: usize,
    dir: &Path,
    edges: &[f64],
    spec_csv: &mut String,
) -> Result<(), StudyError> {
    let com = centre_of_mass(p);
    let map = project_face_on(p, [com[0], com[1]], half_width, MAP_PIXELS, t);
    let path = dir.join(format!("map_{i:03}.bin"));
    fs::write(&path, map.to_bytes()).map_err(|e| StudyError::io(&path, e))?;
    spectrum_rows(
        &azimuthal_spectrum(p, [com[0], com[1]], edges, t),
        "",
        spec_csv,
    );
    Ok(())
}

/// What a finished run took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunCost {
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Whether the run was reused from an earlier `done` directory.
    pub reused: bool,
}

/// Runs `spec` (or reuses a finished run in its directory), writing the files listed in
/// the module documentation. `progress(time, steps)` is called at each snapshot.
pub fn run(
    spec: &RunSpec,
    out: &Path,
    mut progress: impl FnMut(f64, u64),
) -> Result<RunCost, StudyError> {
    let dir = spec.dir(out);
    if let Ok(done) = fs::read_to_string(dir.join("done")) {
        let mut it = done.split_whitespace();
        let steps = it.next().and_then(|s| s.parse().ok()).unwrap_or(0);
        let wall_s = it.next().and_then(|s| s.parse().ok()).unwrap_or(0.0);
        return Ok(RunCost {
            steps,
            wall_s,
            reused: true,
        });
    }
    fs::create_dir_all(&dir).map_err(|e| StudyError::io(&dir, e))?;
    let start = Instant::now();
    let preset = spec.preset()?;
    let mut sim = Simulation::new(&preset)?;
    let edges = spectrum_edges();
    let mut diag = diagnostics_header();
    diag.push('\n');
    let mut spec_csv = format!("{SPECTRUM_HEADER}\n");
    for (i, &t) in spec.snapshot_times().iter().enumerate() {
        // The run takes its own steps; the outputs at `t` are predicted from the step
        // that first reaches or passes it (src/sim/output.rs), so the output times never
        // change the trajectory.
        while sim.time() < t {
            sim.step()?;
            if sim.step_count().is_multiple_of(spec.diag_every) && sim.time() < t {
                let d = sim.diagnostics();
                diag.push_str(&diag_row(&d, sim.particles()));
            }
        }
        let d = sim.diagnostics_at(t)?;
        let predicted = sim.predict(t)?;
        let p = &predicted.particles;
        diag.push_str(&diag_row(&d, p));
        let half_width = 0.5 * sim.box_size()[0] as f64;
        write_snapshot_outputs(p, half_width, t, i, &dir, &edges, &mut spec_csv)?;
        progress(t, sim.step_count());
    }
    for (name, text) in [("diagnostics.csv", &diag), ("spectrum.csv", &spec_csv)] {
        let path = dir.join(name);
        fs::write(&path, text).map_err(|e| StudyError::io(&path, e))?;
    }
    let cost = RunCost {
        steps: sim.step_count(),
        wall_s: start.elapsed().as_secs_f64(),
        reused: false,
    };
    let path = dir.join("done");
    let mut f = fs::File::create(&path).map_err(|e| StudyError::io(&path, e))?;
    writeln!(f, "{} {:.1}", cost.steps, cost.wall_s).map_err(|e| StudyError::io(&path, e))?;
    Ok(cost)
}

/// A run read back from its directory.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// The run.
    pub spec: RunSpec,
    /// Column names of `rows`.
    pub columns: Vec<String>,
    /// Diagnostics rows (numbers in the order of `columns`).
    pub rows: Vec<Vec<f64>>,
    /// Spectra by snapshot.
    pub spectra: Vec<AzimuthalSpectrum>,
    /// Maps by snapshot.
    pub maps: Vec<ProjectedMap>,
    /// Steps and wall time from `done`.
    pub cost: RunCost,
}

impl RunRecord {
    /// A diagnostics column by name.
    pub fn column(&self, name: &str) -> Vec<f64> {
        match self.columns.iter().position(|c| c == name) {
            Some(i) => self.rows.iter().map(|r| r[i]).collect(),
            None => Vec::new(),
        }
    }

    /// The value of a column in the row closest in time to `t`.
    pub fn at(&self, name: &str, t: f64) -> f64 {
        let times = self.column("time");
        let col = self.column(name);
        let mut best = 0;
        for (i, &ti) in times.iter().enumerate() {
            if (ti - t).abs() < (times[best] - t).abs() {
                best = i;
            }
        }
        col.get(best).copied().unwrap_or(f64::NAN)
    }

    /// The map whose time is closest to `t`.
    pub fn map_at(&self, t: f64) -> Option<&ProjectedMap> {
        self.maps.iter().min_by(|a, b| {
            (a.time - t)
                .abs()
                .partial_cmp(&(b.time - t).abs())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    }

    /// The spectrum whose time is closest to `t`.
    pub fn spectrum_at(&self, t: f64) -> Option<&AzimuthalSpectrum> {
        self.spectra.iter().min_by(|a, b| {
            (a.time - t)
                .abs()
                .partial_cmp(&(b.time - t).abs())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    }
}

/// Reads a finished run of `spec` from `out`.
pub fn load(spec: &RunSpec, out: &Path) -> Result<RunRecord, StudyError> {
    let dir = spec.dir(out);
    let read = |name: &str| {
        let p = dir.join(name);
        fs::read_to_string(&p).map_err(|e| StudyError::io(&p, e))
    };
    let done = read("done")?;
    let mut it = done.split_whitespace();
    let cost = RunCost {
        steps: it.next().and_then(|s| s.parse().ok()).unwrap_or(0),
        wall_s: it.next().and_then(|s| s.parse().ok()).unwrap_or(0.0),
        reused: true,
    };
    let diag = read("diagnostics.csv")?;
    let mut lines = diag.lines();
    let columns: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let mut spectra: Vec<AzimuthalSpectrum> = Vec::new();
    for l in read("spectrum.csv")?.lines().skip(1) {
        let v: Vec<f64> = l
            .split(',')
            .map(|v| v.parse().unwrap_or(f64::NAN))
            .collect();
        if v.len() < 6 + 2 * MODES {
            continue;
        }
        let mut bin = RadialBin {
            r_in: v[2],
            r_out: v[3],
            count: v[4] as u64,
            ..Default::default()
        };
        for m in 0..MODES {
            bin.amplitude[m] = v[6 + m];
            bin.phase[m] = v[6 + MODES + m];
        }
        match spectra.last_mut() {
            Some(s) if s.time == v[0] => s.bins.push(bin),
            _ => spectra.push(AzimuthalSpectrum {
                time: v[0],
                bins: vec![bin],
            }),
        }
    }
    let mut maps = Vec::new();
    for i in 0.. {
        let p = dir.join(format!("map_{i:03}.bin"));
        let Ok(b) = fs::read(&p) else { break };
        maps.push(ProjectedMap::from_bytes(&b).ok_or_else(|| StudyError::Format(p.clone()))?);
    }
    Ok(RunRecord {
        spec: spec.clone(),
        columns,
        rows,
        spectra,
        maps,
        cost,
    })
}

/// Errors of the study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A preset could not be built.
    #[error(transparent)]
    Config(#[from] crate::sim::ConfigError),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A snapshot or initial-conditions file could not be read (boxed: the snapshot
    /// errors are large and studies return this error everywhere).
    #[error(transparent)]
    Snapshot(Box<crate::snapshot::SnapshotError>),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A map file is not what this code writes.
    #[error("{0}: not a projected-density map of this version")]
    Format(PathBuf),
    /// A figure could not be drawn or encoded.
    #[error("plot: {0}")]
    Plot(String),
}

impl From<crate::snapshot::SnapshotError> for StudyError {
    fn from(e: crate::snapshot::SnapshotError) -> Self {
        Self::Snapshot(Box::new(e))
    }
}

impl StudyError {
    pub(super) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Every finished run under `out/runs`, read back, in name order.
pub fn discover(out: &Path) -> Result<Vec<RunRecord>, StudyError> {
    let dir = out.join("runs");
    let entries = fs::read_dir(&dir).map_err(|e| StudyError::io(&dir, e))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("done").exists())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    names.sort();
    let mut records = Vec::new();
    for name in names {
        let Some(spec) = parse_tag(&name) else {
            continue;
        };
        let mut r = load(&spec, out)?;
        let t = r.column("time");
        r.spec.until = t.last().copied().unwrap_or(0.0);
        if r.maps.len() > 1 {
            r.spec.snapshot_every = r.maps[1].time - r.maps[0].time;
        }
        records.push(r);
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(delta: f64) -> RunSpec {
        RunSpec {
            delta,
            reading: DispersionMode::Relative,
            particles: 4096,
            kernel: KernelKind::Ngp,
            grid: 16,
            box_size: PAPER_BOX,
            isolated: false,
            levels: 0,
            surface: Surface::Vacuum,
            reconstruction: Reconstruction::Constant,
            until: 1.0,
            snapshot_every: 0.5,
            diag_every: 10,
            seed: DEFAULT_SEED,
            code: RunCode::Vplanet,
        }
    }

    /// A δ of the map between the paper's runs the paper preset with only the
    /// dispersion changed; the paper's own four run exactly their presets.
    #[test]
    fn map_deltas_are_the_paper_preset_at_that_dispersion() {
        let between = spec(0.2).preset().unwrap();
        assert_eq!(between.initial.dispersion, 0.2);
        let mut half = spec(0.5).preset().unwrap();
        half.initial.dispersion = 0.2;
        assert_eq!(between.initial, half.initial);
        assert_eq!(between.simulation, half.simulation);
        for d in PAPER_DELTAS {
            let own = spec(d).preset().unwrap();
            assert!(own.source_name.contains(&format!("paper-delta-{d}")));
            assert_eq!(own.initial.dispersion, d);
        }
        assert_eq!(spec(0.0).tag(), "relative-d0-n4096-ngp-g16");
    }
}
