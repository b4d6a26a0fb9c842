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

#[cfg(feature = "snapshots")]
mod imp {
    use super::*;
    use anyhow::Context;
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

pub use imp::Restart;
use imp::{check_feature, file_name, write};
