//! Errors of the exporter.

use std::path::PathBuf;

use crate::render::RenderError;
use crate::sim::{ConfigError, SimError};

/// Everything that stops an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A flag outside its allowed range (refused before any work).
    #[error("{flag} {value}: {reason} (allowed: {allowed})")]
    InvalidOption {
        /// The command-line flag, e.g. `--size`.
        flag: &'static str,
        /// The value given.
        value: String,
        /// What is wrong.
        reason: &'static str,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The `--warp` mesh is malformed or unreadable (file:line and what is wrong). The
    /// mesh error's text, cause included, is this error's whole message (not also its
    /// source, so a printed chain names the cause once).
    #[error("--warp: {0}")]
    Warp(crate::render::warp::MeshError),
    /// The output directory cannot be created or written.
    #[error("--out {}: cannot write there", path.display())]
    OutputNotWritable {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The disk does not have room for the estimated output.
    #[error(
        "--out {}: not enough disk space: about {needed_mib} MiB needed for {frames} frames, \
         {available_mib} MiB free",
        path.display()
    )]
    NotEnoughDisk {
        /// The directory.
        path: PathBuf,
        /// Frames still to write.
        frames: u64,
        /// Estimated need, MiB.
        needed_mib: u64,
        /// Free space, MiB.
        available_mib: u64,
    },
    /// Frames exist and `--resume` was not given.
    #[error(
        "--out {}: already holds {first}; pass --resume to continue that export, or choose \
         another --out or --prefix",
        path.display()
    )]
    FramesExist {
        /// The directory.
        path: PathBuf,
        /// The first existing frame file name.
        first: String,
    },
    /// The preset could not be loaded.
    #[error("--preset")]
    Preset(#[from] ConfigError),
    /// The simulation failed.
    #[error("simulation")]
    Sim(#[from] SimError),
    /// The explorer's runs could not be built or advanced.
    #[error("explorer")]
    Ensemble(#[source] Box<crate::sim::ensemble::EnsembleError>),
    /// The renderer failed (including: no GPU adapter).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// PNG encoding failed.
    #[error("PNG encoding of frame {frame}")]
    Png {
        /// Frame number (as in the file name).
        frame: u64,
        /// The encoder's error.
        source: png::EncodingError,
    },
    /// Writing a frame file failed.
    #[error("writing {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// OpenEXR encoding failed.
    #[error("OpenEXR encoding of frame {frame}: {message}")]
    Exr {
        /// Frame number (as in the file name).
        frame: u64,
        /// The encoder's error, in words.
        message: String,
    },
    /// `--video` without an `ffmpeg` to run (refused before any work).
    #[error(
        "--video {}: needs ffmpeg, and {program} {why}; install it (Debian/Ubuntu: \
         sudo apt-get install ffmpeg; macOS: brew install ffmpeg) or point VPLANET_FFMPEG \
         at it",
        path.display()
    )]
    FfmpegMissing {
        /// The video file asked for.
        path: PathBuf,
        /// The program looked for.
        program: String,
        /// What went wrong, in words.
        why: String,
    },
    /// `ffmpeg` lacks the encoder of the codec asked for (refused before any work).
    #[error("--codec {codec}: this ffmpeg ({program}) has no {encoder} encoder; {hint}")]
    EncoderMissing {
        /// The codec asked for.
        codec: String,
        /// The ffmpeg encoder it needs.
        encoder: &'static str,
        /// The program.
        program: String,
        /// What to do.
        hint: &'static str,
    },
    /// `ffmpeg` failed while encoding (its last lines of error output included).
    #[error("--video {}: ffmpeg {what}: {stderr}", path.display())]
    Video {
        /// The video file.
        path: PathBuf,
        /// What failed.
        what: String,
        /// The end of ffmpeg's error output.
        stderr: String,
    },
    /// A frame source other than the simulation failed (e.g. snapshot playback); the
    /// message is the source's own, with its cause chain.
    #[error("frame source: {0}")]
    Source(String),
    /// A pipeline thread could not be started or panicked.
    #[error("export thread {0} failed")]
    Thread(String),
}

impl From<crate::render::warp::MeshError> for ExportError {
    fn from(e: crate::render::warp::MeshError) -> Self {
        Self::Warp(e)
    }
}

impl From<crate::sim::ensemble::EnsembleError> for ExportError {
    fn from(e: crate::sim::ensemble::EnsembleError) -> Self {
        Self::Ensemble(Box::new(e))
    }
}
