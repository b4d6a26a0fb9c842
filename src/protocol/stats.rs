//! Timings carried with each published state.

use crate::sim::PhaseTimes;

/// Timings of the simulation (or the playback thread), carried with each published
/// state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Steps per second of wall time (smoothed).
    pub steps_per_s: f64,
    /// The last time step, simulation time units.
    pub time_step: f64,
    /// Wall time of the phases of the last step (named; [`PhaseTimes::named`] gives
    /// them in display order with their names).
    pub phases: PhaseTimes,
    /// Wall time spent copying the state for publication, milliseconds.
    pub publish_ms: f64,
}
