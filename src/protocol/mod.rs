//! The live show's vocabulary, shared by the window layer ([`crate::app`]) and the
//! operator console ([`crate::ui`]) so that neither imports the other's internals:
//!
//! - [`command`]: what the console asks of the simulation (or snapshot playback)
//!   thread ([`SimCommand`], sent through [`SimControl`]) and what that thread reports
//!   ([`SimEvent`], [`PlaybackInfo`]).
//! - [`stats`]: the timings carried with every published state ([`StepStats`]).
//! - [`settings`]: the persistent settings file ([`ShowSettings`]).
//!
//! Depends on `sim`, `render` (the plain-data dome settings) and crossbeam only; never
//! on winit, egui or the window layer.

pub mod command;
pub mod settings;
pub mod stats;

pub use command::{LiveCopy, PlaybackInfo, SimCommand, SimControl, SimEvent};
pub use settings::{ConsoleSettings, SettingsError, ShowSettings};
pub use stats::StepStats;
