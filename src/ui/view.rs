//! [`View`]: what the console's panels read. The console owns it; the panels get it
//! shared and return intents, the window layer's feeds and [`super::Console::apply`]
//! change it.

use crate::protocol::{PlaybackInfo, ShowSettings};
use crate::sim::Preset;

use super::{Fade, SimStatus, WindowState};

/// The console's state as the panels see it.
pub struct View {
    /// Persistent settings (dome look, console choices).
    pub settings: ShowSettings,
    /// Parameters of the next run (edited by the simulation panel).
    pub draft: Preset,
    /// What the simulation reported.
    pub status: SimStatus,
    /// What the window reported this frame.
    pub window: WindowState,
    /// Paused by the operator.
    pub paused: bool,
    /// Playing a snapshot sequence (`vplanet show --snapshots`) instead of simulating:
    /// the simulation's parameters do not apply (their controls are disabled), Restart
    /// goes back to the first snapshot, Step to the next snapshot.
    pub snapshot_mode: bool,
    /// Single-window mode: panels over the dome view.
    pub single_window: bool,
    /// The sequence being played, once the playback thread has opened it.
    pub playback: Option<PlaybackInfo>,
    /// A fade in progress (buttons or OSC).
    pub fade: Option<Fade>,
    /// Messages for the operator (bad settings file, errors), newest last.
    pub messages: Vec<String>,
}

impl View {
    /// The state of a console that starts with `settings` and `draft`.
    pub fn new(settings: ShowSettings, draft: Preset) -> Self {
        Self {
            settings,
            draft,
            status: SimStatus::default(),
            window: WindowState::default(),
            paused: false,
            snapshot_mode: false,
            single_window: false,
            playback: None,
            fade: None,
            messages: Vec::new(),
        }
    }
}
