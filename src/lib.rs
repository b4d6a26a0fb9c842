//! Virtual Planetarium: a self-gravitating gas simulation shown on a planetarium dome.
//!
//! - [`sim`]: the headless particle-mesh simulation (no GPU, window or UI dependency).

pub mod analysis;
pub mod export;
pub mod render;
pub mod sim;
