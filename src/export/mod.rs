//! `vplanet export`: a simulation rendered to a numbered domemaster frame sequence (PNG,
//! or linear-light OpenEXR), a video through ffmpeg, or both.
//!
//! Frame `k` (file `PREFIX_{k+1:05}.png`) shows simulation time `k × time_scale / fps`
//! exactly; with a show (`ExportOptions::plan`, docs/shows.md) the show's planned time,
//! settings and simulation actions. Simulation, rendering and encoding run on separate
//! named threads joined by bounded queues; frame files are encoded on several threads,
//! the video on one (ffmpeg's own threads behind it). Each file is written to a
//! temporary name and renamed. `--resume` and `--frames A..B` re-simulate from the
//! seed up to the first frame to write and continue, producing byte-identical files.

pub mod bench;
pub mod check;
pub mod dome_output;
pub mod error;
pub mod exr_out;
pub mod options;
pub mod pipeline;
pub mod png_out;
mod render_stage;
pub mod source;
pub mod video;

pub use error::ExportError;
pub use options::{ExportOptions, FrameFormat};
pub use pipeline::{
    ExportControl, ExportSummary, first_missing_frame, run_export, run_export_of,
    run_export_with_source,
};
pub use source::{
    EnsembleSource, FrameData, FrameRequest, FrameSource, SimSource, SyntheticSource,
    fill_from_ensemble,
};
