//! Errors of snapshot reading and writing. Every variant names the file; those about
//! the contents name the group, dataset or attribute (`object`).

use std::path::PathBuf;

use crate::sim::{ConfigError, SimError};

/// Everything that can go wrong with a snapshot file.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The file cannot be opened as HDF5 (missing, not HDF5, truncated).
    #[error("{}: cannot open as an HDF5 snapshot (missing, not HDF5, or truncated)", file.display())]
    Open {
        /// The file.
        file: PathBuf,
        /// The HDF5 reader's or writer's error (hdf5-pure).
        source: hdf5_pure::Error,
    },
    /// A required group, dataset or attribute is missing.
    #[error("{}: missing {object}", file.display())]
    Missing {
        /// The file.
        file: PathBuf,
        /// The group, dataset or attribute, e.g. `PartType0/Coordinates`.
        object: String,
    },
    /// A dataset or attribute exists but cannot be read (damaged data, wrong type).
    #[error("{}: cannot read {object}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The dataset or attribute.
        object: String,
        /// The HDF5 reader's or writer's error (hdf5-pure).
        source: hdf5_pure::Error,
    },
    /// A dataset has the wrong shape.
    #[error("{}: {object} has shape {found:?}, expected {expected}", file.display())]
    Shape {
        /// The file.
        file: PathBuf,
        /// The dataset.
        object: String,
        /// Its shape.
        found: Vec<usize>,
        /// The expected shape, in words.
        expected: String,
    },
    /// Contents that are readable but inconsistent.
    #[error("{}: {object}: {reason}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The group, dataset or attribute.
        object: String,
        /// What is wrong.
        reason: String,
    },
    /// Writing a snapshot failed.
    #[error("{}: cannot write {object}", file.display())]
    Write {
        /// The file (the temporary file while writing).
        file: PathBuf,
        /// The group, dataset or attribute.
        object: String,
        /// The HDF5 reader's or writer's error (hdf5-pure).
        source: hdf5_pure::Error,
    },
    /// A file-system operation (sync, rename, directory listing) failed.
    #[error("{}: {what}", file.display())]
    Io {
        /// The file or directory.
        file: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The preset stored in a restart file does not load.
    #[error("{}: the preset stored in {}/Preset", file.display(), super::VPLANET_GROUP)]
    Preset {
        /// The file.
        file: PathBuf,
        /// The preset error.
        source: ConfigError,
    },
    /// The stored state does not fit the stored preset.
    #[error("{}: restoring the simulation", file.display())]
    Restore {
        /// The file.
        file: PathBuf,
        /// The simulation's error.
        source: SimError,
    },
    /// A snapshot asked for at a time the simulation's last step does not span.
    #[error("{}: writing the snapshot", file.display())]
    OutputTime {
        /// The file.
        file: PathBuf,
        /// The simulation's error (names the time and the step's span).
        source: SimError,
    },
    /// A preset setting that the requested output cannot represent.
    #[error("{setting}: {reason}")]
    Unsupported {
        /// The setting and its value, e.g. `simulation.model = "kinetic"`.
        setting: String,
        /// Why, and what is allowed.
        reason: String,
    },
    /// No snapshot files were found.
    #[error("{}: no snapshot files (*.hdf5, *.h5)", path.display())]
    NoSnapshots {
        /// The directory or file pattern given.
        path: PathBuf,
    },
    /// Every snapshot of a sequence was damaged.
    #[error("none of the {count} snapshots could be read (each was reported)")]
    AllDamaged {
        /// Snapshots tried.
        count: usize,
    },
}

impl SnapshotError {
    /// The message with its causes, `a: b: c` (for warnings printed without anyhow).
    pub fn chain(&self) -> String {
        let mut text = self.to_string();
        let mut source = std::error::Error::source(self);
        while let Some(s) = source {
            text.push_str(": ");
            text.push_str(s.to_string().trim_end());
            source = s.source();
        }
        text
    }
}
