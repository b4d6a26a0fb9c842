//! Headless analysis of a run, for the reproduction of the paper's delta sweep.
//!
//! - [`projection`]: face-on (x-y) projected surface density maps of the particles.
//! - [`spectrum`]: the azimuthal Fourier spectrum (m = 1..4) of the face-on projected
//!   density in radial bins, its noise floor, a power-excess statistic per m and the
//!   radial phase coherence; the residual vertical velocity dispersion.
//! - [`study`]: one run of the study (simulation, diagnostics rows, maps, spectra) and the
//!   files it writes; reading them back.
//! - [`external`]: another code's snapshots (of initial conditions from `vplanet ics`)
//!   analysed into the same files as a study run.
//! - [`summary`]: the per-run summary table.
//! - [`plot`]: PNG figures (2x2 log density panels with one colour bar, line plots),
//!   rendered on the CPU with `plotters` and a bundled font.
//!
//! No GPU, window or UI dependency: everything here runs in CI.

pub mod external;
pub mod figures;
pub mod plot;
pub mod projection;
pub mod spectrum;
pub mod study;
pub mod summary;

pub use external::{ExternalRun, analyse_snapshots};
pub use projection::{ProjectedMap, centre_of_mass, project_face_on};
pub use spectrum::{
    AzimuthalSpectrum, MODES, RadialBin, SpectrumSummary, azimuthal_spectrum, mode_noise_floor,
    vertical_dispersion,
};
