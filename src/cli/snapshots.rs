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
    /// multiple of `--snapshot-every` after the restart time.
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

    /// Time of the next snapshot (the run lands on it exactly).
    pub fn next_time(&self) -> f64 {
        self.next as f64 * self.every
    }

    /// Writes the due snapshot, if the run has reached its time.
    pub fn write_if_due(&mut self, sim: &Simulation) -> Result<()> {
        if sim.time() >= self.next_time() {
            let path = self.dir.join(file_name(self.next));
            write(&path, sim)?;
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
        if !(1..=100_000_000).contains(&a.max_particles) {
            bail!(
                "--max-particles {}: allowed 1 ..= 100000000",
                a.max_particles
            );
        }
        let unit = |flag: &str, v: Option<f64>| -> Result<Option<f64>> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => {
                    bail!("{flag} {x}: allowed a finite number > 0")
                }
                other => Ok(other),
            }
        };
        let fallback = match (
            unit("--unit-length-cm", a.unit_length_cm)?,
            unit("--unit-mass-g", a.unit_mass_g)?,
            unit("--unit-velocity-cm-per-s", a.unit_velocity_cm_per_s)?,
        ) {
            (None, None, None) => None,
            (Some(l), Some(m), Some(v)) => Some(Units {
                length_cm: l,
                mass_g: m,
                velocity_cm_per_s: v,
            }),
            _ => bail!(
                "--unit-length-cm, --unit-mass-g, --unit-velocity-cm-per-s: give all three \
                 or none"
            ),
        };
        // Colour by particle type: the source gives each type's colormap coordinate.
        if opts.settings.color_quantity != ColorQuantity::Fixed {
            opts.settings.color_quantity = ColorQuantity::Speed;
            opts.settings.color_range = ColorRange::Manual { min: 0.0, max: 1.0 };
        }
        opts.validate_values()?;
        let playback = Playback::open(
            &a.inputs,
            &PlaybackOptions {
                budget: a.max_particles as u64,
                fallback_units: fallback,
                ..PlaybackOptions::default()
            },
            Some(Box::new(|e| {
                eprintln!("warning: skipping snapshot: {}", e.chain())
            })),
        )
        .context("--snapshots")?;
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

    pub fn check_feature(_flag: &str) -> Result<()> {
        Ok(())
    }

    pub fn file_name(index: u64) -> String {
        snapshot_file_name(index)
    }

    pub fn write(path: &Path, sim: &Simulation) -> Result<()> {
        vplanet::snapshot::write_snapshot(path, sim, &WriteOptions::default())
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

    pub fn write(_path: &Path, _sim: &Simulation) -> Result<()> {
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

        pub fn into_simulation(self) -> Result<Simulation> {
            match self {}
        }
    }
}

pub use imp::{Restart, export};
use imp::{check_feature, file_name, write};
