//! Another code's run of a preset, analysed as this study analyses its own.
//!
//! The other code (SWIFT, GADGET-4) starts from initial conditions written by
//! `vplanet ics`; its snapshots are read here at the study's snapshot times, their
//! positions moved back by the offset the initial conditions recorded, and each loaded
//! into a [`Simulation`] of the same preset ([`Simulation::from_particles`]). So every
//! column of the diagnostics (energies with this code's potential on its own grids, r50,
//! r90, a2, L_z, sigma_z), the spectra and the maps mean exactly what they mean for the
//! runs of [`super::study::run`], and the two compare in one figure. The files are those
//! of a study run (module docs of [`super::study`]) under the tag of
//! [`RunSpec::tag`] with the code's suffix (`-swift`).

use std::fmt::Write as _;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::sim::config::Boundary;
use crate::sim::{Particles, Simulation};
use crate::snapshot::{self, ReadOptions, Subsample, TYPE_GAS};

use super::study::{
    RunCode, RunCost, RunSpec, SPECTRUM_HEADER, StudyError, diag_row, diagnostics_header,
    spectrum_edges, write_snapshot_outputs,
};

/// What [`analyse_snapshots`] read and wrote.
#[derive(Clone, Debug)]
pub struct ExternalRun {
    /// The run as the study names it (from the preset in the initial conditions).
    pub spec: RunSpec,
    /// The snapshot used for each of the study's times (`spec.snapshot_times()`).
    pub used: Vec<(f64, PathBuf)>,
    /// Particles in the initial conditions and in the last snapshot used.
    pub particles: (usize, usize),
    /// Wall time of the analysis.
    pub cost: RunCost,
}

/// Snapshots further than this from a study time (in simulation time) are not used
/// for it: a tenth of the snapshot interval.
const TIME_MATCH: f64 = 0.1;

/// Analyses the snapshots `inputs` (directories or files) of a run that started from
/// the initial conditions `ics` (written by `vplanet ics`), at every `snapshot_every`
/// up to the last snapshot's time, into `out/runs/<tag>/`. `progress(t)` is called after
/// each snapshot. Fails before writing anything when the initial conditions are not
/// vplanet's, or a study time has no snapshot within a tenth of the interval.
pub fn analyse_snapshots(
    ics: &Path,
    inputs: &[PathBuf],
    code: RunCode,
    out: &Path,
    snapshot_every: f64,
    mut progress: impl FnMut(f64),
) -> Result<ExternalRun, StudyError> {
    let start = Instant::now();
    let prov = snapshot::read_ic_provenance(ics)?;
    let preset = prov.preset;
    let s = &preset.simulation;
    let files = snapshot::find_snapshots(inputs)?;
    let mut timed = Vec::new();
    for f in files {
        timed.push((snapshot::read_header(&f)?.time, f));
    }
    timed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let until = timed.last().map_or(0.0, |t| t.0);
    let spec = RunSpec {
        delta: preset.initial.dispersion,
        reading: preset.initial.dispersion_mode,
        particles: s.particles as usize,
        kernel: s.kernel,
        grid: preset.grid_cells()[0],
        box_size: s.box_size,
        isolated: s.boundary == Boundary::Isolated,
        levels: s.levels.max(0) as u32,
        surface: s.surface,
        reconstruction: s.reconstruction,
        until,
        snapshot_every,
        diag_every: 1,
        seed: s.seed,
        code,
    };
    // Every study time must have its snapshot: checked before any work.
    let mut used = Vec::new();
    for t in spec.snapshot_times() {
        let best = timed
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .filter(|b| (b.0 - t).abs() <= TIME_MATCH * snapshot_every);
        match best {
            Some((tb, f)) => used.push((*tb, f.clone())),
            None => {
                return Err(StudyError::from(snapshot::SnapshotError::Invalid {
                    file: inputs.first().cloned().unwrap_or_default(),
                    object: "Header/Time".into(),
                    reason: format!(
                        "no snapshot within {} of t = {t} (every {snapshot_every} up to \
                         {until} is needed)",
                        short(TIME_MATCH * snapshot_every)
                    ),
                }));
            }
        }
    }
    let dir = spec.dir(out);
    fs::create_dir_all(&dir).map_err(|e| StudyError::io(&dir, e))?;
    let edges = spectrum_edges();
    let mut diag = diagnostics_header();
    diag.push('\n');
    let mut spec_csv = format!("{SPECTRUM_HEADER}\n");
    let mut last_count = 0;
    for (i, (t, file)) in used.iter().enumerate() {
        let particles = load_particles(file, prov.offset)?;
        last_count = particles.len();
        let mut sim = Simulation::from_particles(&preset, particles, *t)?;
        let d = sim.diagnostics();
        let p = sim.particles();
        diag.push_str(&diag_row(&d, p));
        let half_width = 0.5 * sim.box_size()[0] as f64;
        write_snapshot_outputs(p, half_width, *t, i, &dir, &edges, &mut spec_csv)?;
        progress(*t);
    }
    for (name, text) in [("diagnostics.csv", &diag), ("spectrum.csv", &spec_csv)] {
        let path = dir.join(name);
        fs::write(&path, text).map_err(|e| StudyError::io(&path, e))?;
    }
    let mut sources = String::new();
    for (t, f) in &used {
        let _ = writeln!(sources, "{t} {}", f.display());
    }
    let path = dir.join("sources.txt");
    fs::write(&path, sources).map_err(|e| StudyError::io(&path, e))?;
    let cost = RunCost {
        steps: 0,
        wall_s: start.elapsed().as_secs_f64(),
        reused: false,
    };
    let path = dir.join("done");
    let mut f = fs::File::create(&path).map_err(|e| StudyError::io(&path, e))?;
    writeln!(f, "{} {:.1}", cost.steps, cost.wall_s).map_err(|e| StudyError::io(&path, e))?;
    Ok(ExternalRun {
        spec,
        used,
        particles: (s.particles as usize, last_count),
        cost,
    })
}

/// The gas of one snapshot as this simulation's particles, in ID order, positions less
/// `offset`.
fn load_particles(file: &Path, offset: [f64; 3]) -> Result<Particles, StudyError> {
    let snap = snapshot::read_snapshot(
        file,
        &ReadOptions {
            types: vec![TYPE_GAS],
            subsample: Subsample::ALL,
            velocities: true,
            extras: true,
        },
    )?;
    let gas = snap.part(TYPE_GAS).cloned().unwrap_or_default();
    let n = gas.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| gas.ids[i]);
    let mut pos: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut vel: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    for &i in &order {
        for k in 0..3 {
            pos[k].push((gas.coordinates[3 * i + k] - offset[k]) as f32);
            vel[k].push(gas.velocities[3 * i + k] as f32);
        }
    }
    // All particles of these runs have one mass (the preset's cloud mass over N).
    let mass = gas.masses.first().copied().unwrap_or(0.0) as f32;
    let mut p = Particles::from_arrays(pos, vel, mass);
    p.id = order.iter().map(|&i| gas.ids[i] as u32).collect();
    Ok(p)
}

/// `x` with at most 6 decimals and no trailing zeros (0.010000000000000002 -> 0.01).
fn short(x: f64) -> String {
    let t = format!("{x:.6}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}
