//! Virtual Planetarium: a self-gravitating gas simulation shown on a planetarium dome.
//!
//! - [`sim`]: the headless particle-mesh simulation (no GPU, window or UI dependency).
//! - [`render`]: the dome renderer (wgpu); [`export`]: PNG sequences.
//! - [`app`]: the live show (simulation thread, windows, frame loop); [`ui`]: its
//!   operator console (egui).

pub mod app;
pub mod export;
pub mod render;
pub mod sim;
pub mod ui;
