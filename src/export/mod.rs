//! `vplanet export`: a simulation rendered to a numbered domemaster PNG sequence.
//!
//! Frame `k` (file `PREFIX_{k+1:05}.png`) shows simulation time `k × time_scale / fps`
//! exactly; with a show (`ExportOptions::plan`, docs/shows.md) the show's planned time,
//! settings and simulation actions. Simulation, rendering and PNG encoding run on separate named threads joined
//! by bounded queues; PNG encoding runs on several threads. Each frame is written to a
//! temporary name and renamed. `--resume` re-simulates from the seed up to the first
//! missing frame and continues, producing byte-identical files.

pub mod bench;
pub mod dome_output;
pub mod error;
pub mod options;
pub mod pipeline;
pub mod png_out;
pub mod source;

pub use error::ExportError;
pub use options::ExportOptions;
pub use pipeline::{
    ExportControl, ExportSummary, first_missing_frame, run_export, run_export_of,
    run_export_with_source,
};
pub use source::{FrameData, FrameRequest, FrameSource, SimSource, SyntheticSource};
