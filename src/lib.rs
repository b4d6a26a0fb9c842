//! Virtual Planetarium: a self-gravitating gas simulation shown on a planetarium dome.
//!
//! - [`sim`]: the headless particle-mesh simulation (no GPU, window or UI dependency).
//! - `snapshot` (feature `snapshots`, on by default): GADGET-4/SWIFT HDF5 snapshots:
//!   restart files, and playback of snapshot sequences from other codes.

pub mod export;
pub mod render;
pub mod sim;
#[cfg(feature = "snapshots")]
pub mod snapshot;
