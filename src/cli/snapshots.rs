//! Snapshot options of `vplanet run` (`--snapshot-every`, `--snapshots`, `--restart`)
//! and `vplanet export --snapshots`. Without the `snapshots` feature the flags exist but
//! are refused with a message saying so.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use vplanet::sim::{Preset, Simulation};

/// `--snapshot-every` / `--snapshots` of `vplanet run`.
pub struct SnapshotPlan {
    dir: PathBuf,
    every: f64,
    next: u64,
    written: u64,
}

impl SnapshotPlan {
    /// Validates the flags (before any work); `None` when no snapshots are asked for.
    pub fn from_args(every: Option<f64>, dir: Option<&Path>) -> Result<Option<Self>> {
        match (every, dir) {
            (None, None) => Ok(None),
            (Some(e), None) => bail!("--snapshot-every {e}: needs --snapshots DIR as well"),
            (None, Some(d)) => bail!(
                "--snapshots {}: needs --snapshot-every SIM_TIME as well",
                d.display()
            ),
            (Some(e), Some(d)) => {
                if !(e.is_finite() && e > 0.0 && e <= 1e6) {
                    bail!("--snapshot-every {e}: allowed 0 < SIM_TIME <= 1e6");
                }
                check_feature("--snapshots")?;
                Ok(Some(Self {
                    dir: d.to_path_buf(),
                    every: e,
                    next: 0,
                    written: 0,
                }))
            }
        }
    }

    /// Creates the directory and picks the first snapshot to write: `snap_000` at time 0
    /// for a new run (refused if the directory already holds one), else the first
    /// multiple of `--snapshot-every` after the restart file's snapshot time (`time`).
    pub fn prepare(&mut self, time: f64, fresh: bool) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| {
            anyhow::anyhow!("--snapshots {}: cannot create ({e})", self.dir.display())
        })?;
        if fresh {
            let first = self.dir.join(file_name(0));
            if first.exists() {
                bail!(
                    "--snapshots {}: already holds {}; choose another directory, or continue \
                     that run with --restart FILE",
                    self.dir.display(),
                    file_name(0)
                );
            }
            self.next = 0;
        } else {
            let mut k = (time / self.every).floor().max(0.0) as u64;
            while k as f64 * self.every <= time {
                k += 1;
            }
            while k > 0 && (k - 1) as f64 * self.every > time {
                k -= 1;
            }
            self.next = k;
        }
        Ok(())
    }

    /// Time of the next snapshot.
    pub fn next_time(&self) -> f64 {
        self.next as f64 * self.every
    }

    /// Writes every snapshot whose time the run has reached or passed, up to `last`
    /// (`--until`; the run's last step may pass it), each predicted at its own time
    /// from the current step (one step may pass several).
    pub fn write_due(&mut self, sim: &Simulation, last: f64) -> Result<()> {
        // `k × every` may round just above `--until` (6 × 0.1 = 0.6000000000000001):
        // a relative 1e-9 keeps that snapshot.
        let last = last + 1e-9 * last.abs().max(1.0);
        while sim.time() >= self.next_time() && self.next_time() <= last {
            let path = self.dir.join(file_name(self.next));
            write(&path, sim, self.next_time())?;
            self.next += 1;
            self.written += 1;
        }
        Ok(())
    }

    /// Snapshots written, and the directory.
    pub fn summary(&self) -> String {
        format!("{} snapshot(s) in {}", self.written, self.dir.display())
    }
}

/// Largest `--max-particles` (`vplanet show` and `vplanet export` with `--snapshots`).
pub const MAX_MAX_PARTICLES: i64 = 100_000_000;

/// Checks the playback flags shared by `vplanet show` and `vplanet export` with
/// `--snapshots`: `--max-particles` (1 ..= [`MAX_MAX_PARTICLES`]) and the three unit
/// flags (all or none, each finite and > 0). Returns the budget and the fallback units
/// `[length cm, mass g, velocity cm/s]`.
pub fn check_playback_flags(
    max_particles: i64,
    [length_cm, mass_g, velocity_cm_per_s]: [Option<f64>; 3],
) -> Result<(u64, Option<[f64; 3]>)> {
    if !(1..=MAX_MAX_PARTICLES).contains(&max_particles) {
        bail!("--max-particles {max_particles}: allowed 1 ..= {MAX_MAX_PARTICLES}");
    }
    let unit = |flag: &str, v: Option<f64>| -> Result<Option<f64>> {
        match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                bail!("{flag} {x}: allowed a finite number > 0")
            }
            other => Ok(other),
        }
    };
    let units = match (
        unit("--unit-length-cm", length_cm)?,
        unit("--unit-mass-g", mass_g)?,
        unit("--unit-velocity-cm-per-s", velocity_cm_per_s)?,
    ) {
        (None, None, None) => None,
        (Some(l), Some(m), Some(v)) => Some([l, m, v]),
        _ => bail!(
            "--unit-length-cm, --unit-mass-g, --unit-velocity-cm-per-s: give all three or none"
        ),
    };
    Ok((max_particles as u64, units))
}

/// The `--snapshots` flags of `vplanet export`.
#[cfg_attr(not(feature = "snapshots"), allow(dead_code))]
pub struct SnapshotExportArgs {
    pub inputs: Vec<PathBuf>,
    pub max_particles: i64,
    pub unit_length_cm: Option<f64>,
    pub unit_mass_g: Option<f64>,
    pub unit_velocity_cm_per_s: Option<f64>,
    /// `--preset`, `--set` or `--particles` were given (they do not apply).
    pub sim_flags_given: bool,
}

#[cfg(feature = "snapshots")]
mod imp {
    use super::*;
    use anyhow::Context;
    use vplanet::export::{ExportControl, ExportOptions, ExportSummary, run_export_with_source};
    use vplanet::render::{ColorQuantity, ColorRange};
    use vplanet::snapshot::{Playback, PlaybackOptions, SnapshotSource, Units};

    /// `vplanet export --snapshots`: validates the flags, opens the sequence (damaged
    /// snapshots are reported on stderr and skipped), then runs the export pipeline
    /// with the sequence as its frame source.
    pub fn export(mut opts: ExportOptions, a: &SnapshotExportArgs) -> Result<ExportSummary> {
        if a.sim_flags_given {
            bail!(
                "--snapshots: --preset, --set and --particles do not apply when playing \
                 snapshots"
            );
        }
        let (budget, fallback) = check_playback_flags(
            a.max_particles,
            [a.unit_length_cm, a.unit_mass_g, a.unit_velocity_cm_per_s],
        )?;
        let fallback = fallback.map(|[l, m, v]| Units {
            length_cm: l,
            mass_g: m,
            velocity_cm_per_s: v,
        });
        // Colour by particle type: the frames carry each particle's type by name, and
        // the renderer puts each type at its own colormap coordinate on 0..1.
        if opts.settings.color_quantity != ColorQuantity::Fixed {
            opts.settings.color_range = ColorRange::Manual { min: 0.0, max: 1.0 };
        }
        opts.validate_values()?;
        let playback = Playback::open(
            &a.inputs,
            &PlaybackOptions {
                budget,
                fallback_units: fallback,
                ..PlaybackOptions::default()
            },
            Some(Box::new(|e| {
                eprintln!("warning: skipping snapshot: {}", e.chain())
            })),
        )
        .context("--snapshots")?;
        for note in playback.notes() {
            eprintln!("note: {note}");
        }
        let times = playback.times();
        let span = playback.end_time() - playback.start_time();
        eprintln!(
            "{} snapshot(s), time {} .. {} ({} per second of show: {:.1} s of show); box {:?}{}",
            times.len(),
            playback.start_time(),
            playback.end_time(),
            opts.time_scale,
            span / opts.time_scale,
            playback.box_size(),
            if playback.subsample().keeps_all() {
                String::new()
            } else {
                format!("; subsample of about {} particles", a.max_particles)
            }
        );
        match playback.units() {
            (Some(u), from_file) => eprintln!(
                "units ({}): length {:.4e} cm, mass {:.4e} g, velocity {:.4e} cm/s, time {:.4e} s",
                if from_file {
                    "from the files"
                } else {
                    "from the flags"
                },
                u.length_cm,
                u.mass_g,
                u.velocity_cm_per_s,
                u.time_s()
            ),
            (None, _) => eprintln!(
                "units: none in the files and none given (--unit-length-cm, ...): code units"
            ),
        }
        Ok(run_export_with_source(
            &opts,
            true,
            &ExportControl::new(),
            move || Ok(SnapshotSource::new(playback)),
        )?)
    }
    use vplanet::snapshot::{RestartState, WriteOptions, read_restart, snapshot_file_name};

    /// `vplanet bench-snapshots`: median wall times of writing and reading one snapshot.
    pub fn bench(a: &BenchSnapshotsArgs) -> Result<()> {
        use std::time::Instant;
        use vplanet::snapshot::{ReadOptions, Subsample, read_snapshot, write_snapshot};
        if !(1..=1000).contains(&a.repeats) {
            bail!("--repeats {}: allowed 1 ..= 1000", a.repeats);
        }
        let preset = a.sim.preset()?;
        let pool = a.sim.pool()?;
        let sim = pool.install(|| Simulation::new(&preset))?;
        let n = sim.particles().len() as u64;
        let dir = a.dir.clone().unwrap_or_else(|| {
            std::env::temp_dir().join(format!("vplanet-bench-snapshots-{}", std::process::id()))
        });
        std::fs::create_dir_all(&dir)
            .map_err(|e| anyhow::anyhow!("--dir {}: cannot create ({e})", dir.display()))?;
        println!(
            "{}: {n} particles, {} repeats, files in {}",
            preset.source_name,
            a.repeats,
            dir.display()
        );
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let time = |f: &mut dyn FnMut() -> Result<()>| -> Result<f64> {
            let mut v = Vec::with_capacity(a.repeats);
            for _ in 0..a.repeats {
                let t = Instant::now();
                f()?;
                v.push(t.elapsed().as_secs_f64());
            }
            Ok(median(v))
        };
        let mut rows = Vec::new();
        for compress in [false, true] {
            let path = dir.join(format!(
                "bench_{}.hdf5",
                if compress { "gzip" } else { "plain" }
            ));
            let opts = WriteOptions {
                compress,
                ..WriteOptions::default()
            };
            let w = time(&mut || Ok(write_snapshot(&path, &sim, &opts)?))?;
            let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let label = if compress {
                "gzip+shuffle"
            } else {
                "contiguous"
            };
            rows.push((format!("write ({label}, {:.1} MB)", size as f64 / 1e6), w));
            let all = ReadOptions::default();
            let r = time(&mut || {
                let s = read_snapshot(&path, &all)?;
                std::hint::black_box(&s);
                Ok(())
            })?;
            rows.push((format!("read_snapshot, all ({label})"), r));
            let sub = ReadOptions {
                subsample: Subsample::for_budget(n / 100, n),
                velocities: false,
                extras: false,
                ..ReadOptions::default()
            };
            let r = time(&mut || {
                let s = read_snapshot(&path, &sub)?;
                std::hint::black_box(&s);
                Ok(())
            })?;
            rows.push((
                format!("read_snapshot, 1% subsample, positions ({label})"),
                r,
            ));
            let r = time(&mut || {
                let s = read_restart(&path)?;
                std::hint::black_box(&s);
                Ok(())
            })?;
            rows.push((format!("read_restart ({label})"), r));
            let _ = std::fs::remove_file(&path);
        }
        println!("median wall time (s):");
        for (name, t) in rows {
            println!("  {name:<52} {t:8.3}");
        }
        if a.dir.is_none() {
            let _ = std::fs::remove_dir(&dir);
        }
        Ok(())
    }

    pub fn check_feature(_flag: &str) -> Result<()> {
        Ok(())
    }

    pub fn file_name(index: u64) -> String {
        snapshot_file_name(index)
    }

    pub fn write(path: &Path, sim: &Simulation, time: f64) -> Result<()> {
        vplanet::snapshot::write_snapshot_at(path, sim, time, &WriteOptions::default())
            .with_context(|| format!("--snapshots: writing {}", path.display()))
    }

    /// A restart file read back.
    pub struct Restart(RestartState);

    impl Restart {
        pub fn read(path: &Path) -> Result<Self> {
            Ok(Self(read_restart(path).with_context(|| {
                format!("--restart {}", path.display())
            })?))
        }

        pub fn preset(&self) -> &Preset {
            &self.0.preset
        }

        /// The snapshot's time (`Header/Time`).
        pub fn output_time(&self) -> f64 {
            self.0.header.time
        }

        pub fn into_simulation(self) -> Result<Simulation> {
            let file = self.0.file.clone();
            self.0
                .into_simulation()
                .with_context(|| format!("--restart {}", file.display()))
        }
    }
}

#[cfg(not(feature = "snapshots"))]
mod imp {
    use super::*;
    use vplanet::export::{ExportOptions, ExportSummary};

    pub fn bench(_a: &BenchSnapshotsArgs) -> Result<()> {
        check_feature("bench-snapshots")
    }

    pub fn export(_opts: ExportOptions, _a: &SnapshotExportArgs) -> Result<ExportSummary> {
        check_feature("--snapshots")?;
        bail!("--snapshots: snapshots are not available in this build")
    }

    pub fn check_feature(flag: &str) -> Result<()> {
        bail!("{flag}: this vplanet was built without the `snapshots` feature (HDF5)")
    }

    pub fn file_name(index: u64) -> String {
        format!("snap_{index:03}.hdf5")
    }

    pub fn write(_path: &Path, _sim: &Simulation, _time: f64) -> Result<()> {
        check_feature("--snapshots")
    }

    /// Never built without the feature.
    pub enum Restart {}

    impl Restart {
        pub fn read(_path: &Path) -> Result<Self> {
            check_feature("--restart")?;
            bail!("--restart: snapshots are not available in this build")
        }

        pub fn preset(&self) -> &Preset {
            match *self {}
        }

        pub fn output_time(&self) -> f64 {
            match *self {}
        }

        pub fn into_simulation(self) -> Result<Simulation> {
            match self {}
        }
    }
}

/// Arguments of `vplanet bench-snapshots`.
#[derive(Debug, clap::Args)]
pub struct BenchSnapshotsArgs {
    #[command(flatten)]
    pub sim: super::SimArgs,
    /// Timed repetitions of each operation (the median is printed).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Directory for the files written (default: a temporary directory, removed).
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

pub use imp::{Restart, bench, export};
use imp::{check_feature, file_name, write};
