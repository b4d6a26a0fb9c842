//! The window's link to the simulation (or snapshot playback) thread ([`SimLink`]):
//! its handle (commands, events, the published states) and the render side's
//! keyframes and display clock ([`DisplayPlayback`]).

use std::time::Instant;

use super::super::playback::DisplayPlayback;
use super::super::sim_thread::SimHandle;
use crate::protocol::SimCommand;
use crate::ui::Console;

/// The thread that feeds the show and the keyframes the dome is drawn from.
pub(super) struct SimLink {
    /// Commands, events and the newest published state.
    handle: SimHandle,
    /// Keyframes, display clock and interpolation.
    pub(super) playback: DisplayPlayback,
}

impl SimLink {
    /// The link to `handle`, the display clock at `sim_seconds_per_second`.
    pub(super) fn new(handle: SimHandle, sim_seconds_per_second: f64) -> Self {
        Self {
            handle,
            playback: DisplayPlayback::new(sim_seconds_per_second),
        }
    }

    /// Sends a command to the thread.
    pub(super) fn send(&mut self, command: SimCommand) {
        self.handle.control.send(command);
    }

    /// Whether the thread still runs.
    pub(super) fn is_running(&self) -> bool {
        self.handle.is_running()
    }

    /// Hands the console the thread's events and newest state (neither waits), and
    /// advances the display clock by `wall_s` at the console's speed and pause.
    /// Returns the displayed time.
    pub(super) fn take(&mut self, console: &mut Console, wall_s: f64, now: Instant) -> f64 {
        let sim = &mut self.handle;
        while let Ok(e) = sim.events.try_recv() {
            console.on_sim_event(e);
        }
        if sim.reader.fetch() {
            let budget = console.settings().console.particle_budget;
            match sim.reader.current() {
                Ok(Some(state)) => {
                    self.playback.receive(&state, budget, now);
                    console.on_state(state.time, state.step, state.stats);
                }
                Ok(None) => {}
                Err(e) => console.notify(e.to_string()),
            }
        }
        self.playback.clock.sim_seconds_per_second =
            console.settings().console.sim_seconds_per_second;
        self.playback.clock.paused = console.paused();
        let t = self.playback.advance(wall_s);
        if let Some(k) = self.playback.newest() {
            self.handle.display.set(k.generation, t);
        }
        t
    }

    /// The rendered-particle budget changed to `budget`: the keyframes start again from
    /// the current state, subsampled anew.
    pub(super) fn resample(&mut self, budget: usize) {
        self.playback.clear();
        if let Ok(Some(state)) = self.handle.reader.current() {
            self.playback.receive(&state, budget, Instant::now());
        }
    }
}
