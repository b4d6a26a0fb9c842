//! What `GET /api/status` answers and every page's event stream carries: the show's
//! state as the frame loop published it, with the server's counts.

use serde::Serialize;

/// The show's state (JSON).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct WebStatus {
    /// Status number: one more each time the frame loop publishes.
    pub seq: u64,
    /// Simulation time on the dome.
    pub sim_time: f64,
    /// The simulation is paused.
    pub paused: bool,
    /// The console's preset.
    pub preset: String,
    /// Velocity dispersion δ of the run (`initial.dispersion`).
    pub delta: f64,
    /// Temperature T of the run (the entropy S of an adiabatic run).
    pub temperature: f64,
    /// Simulation time per second of show (the speed slider).
    pub speed: f64,
    /// The dome fade now, 0..=1.
    pub fade: f32,
    /// The level a fade in progress goes to (`None`: no fade running).
    pub fading_to: Option<f32>,
    /// The camera view: `orbit`, `face-on` or `edge-on`.
    pub view: String,
    /// The automatic column-density range is frozen.
    pub freeze_range: bool,
    /// Frames per second of the render loop.
    pub fps: f32,
    /// Snapshots are playing (preset, δ and T do not apply).
    pub snapshots: bool,
    /// The show script (`vplanet show --show`), `None` without one.
    pub show: Option<ShowStatus>,
    /// The built-in presets a `preset` action may name.
    pub presets: Vec<String>,
    /// Commands received and what became of them (filled in by the server).
    pub commands: CommandCounts,
    /// Pages with an open event stream now (filled in by the server).
    pub clients: usize,
    /// Number of the newest dome preview (`GET /api/preview.png`; 0: none yet).
    pub preview: u64,
}

/// The show script's state.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ShowStatus {
    /// Show clock, seconds.
    pub time_s: f64,
    /// The clock runs (after Go; stands after Pause).
    pub playing: bool,
    /// The current cue: the last key at or before the show time (`None` before the
    /// first).
    pub cue: Option<u32>,
    /// Its name: the key's caption, else `key N at T s` (empty without a cue).
    pub cue_name: String,
    /// Every key, in order.
    pub cues: Vec<Cue>,
}

/// One key of the show (a cue to jump to).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Cue {
    /// Its index (`show/cue`'s `cue`).
    pub index: u32,
    /// Its show time, seconds.
    pub t_s: f64,
    /// Its caption, else `key N at T s`.
    pub name: String,
}

/// The server's counts of commands (a subset of [`super::WebCounts`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CommandCounts {
    /// Handed to the frame loop.
    pub accepted: u64,
    /// Carried out.
    pub applied: u64,
    /// Refused by the show.
    pub refused: u64,
    /// Refused because the channel was full.
    pub dropped: u64,
    /// Requests refused for a missing or wrong token.
    pub unauthorized: u64,
    /// The last refusal of any kind, in words.
    pub last_error: Option<String>,
}
