//! Virtual Planetarium: a self-gravitating gas simulation shown on a planetarium dome.
//!
//! The simulation is a headless library:
//!
//! ```
//! use vplanet::sim::{Preset, Simulation};
//!
//! let sets = ["simulation.grid=16".to_string(), "simulation.particles=4096".to_string()];
//! let preset = Preset::load("cold-collapse", &sets)?;
//! let mut sim = Simulation::new(&preset)?;
//! let r50_start = sim.diagnostics().r50;
//! sim.advance_past(0.5)?; // its own steps, until t >= 0.5 (never shortened)
//! assert!(sim.time() >= 0.5 && sim.time() - sim.last_time_step() < 0.5);
//! // The state at t = 0.5 exactly, predicted along the last step's drift:
//! assert!(sim.diagnostics_at(0.5)?.r50 < r50_start, "a cold sphere contracts");
//! let at = sim.predict(0.5)?;
//! assert_eq!(at.time, 0.5);
//! # Ok::<(), vplanet::sim::SimError>(())
//! ```
//!
//! - [`sim`]: the headless particle-mesh simulation (no GPU, window or UI dependency).
//! - [`render`]: the dome renderer (wgpu); [`export`]: PNG sequences.
//! - [`app`]: the live show (simulation thread, windows, frame loop); [`ui`]: its
//!   operator console (egui); [`protocol`]: the commands, events and settings the two
//!   share (neither imports the other's internals; `ui` never imports `app`).
//! - `snapshot` (feature `snapshots`, on by default): GADGET-4/SWIFT HDF5 snapshots:
//!   restart files, and playback of snapshot sequences from other codes.

#![warn(clippy::too_many_lines)]

pub mod analysis;
pub mod app;
pub mod export;
pub mod osc;
pub mod protocol;
pub mod render;
pub mod show;
pub mod sim;
#[cfg(feature = "snapshots")]
pub mod snapshot;
pub mod threads;
pub mod ui;
pub mod web;
pub mod words;
