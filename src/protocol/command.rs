//! Commands to the simulation (or snapshot playback) thread and its events: the
//! channel protocol between the operator console and that thread.

use std::collections::VecDeque;

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};

use crate::sim::ensemble::RunSpec;
use crate::sim::{Diagnostics, Particles, Preset};

/// A copy of the running simulation state, for "record from now" exports (the
/// reply to [`SimCommand::Snapshot`]).
#[derive(Debug)]
pub struct LiveCopy {
    /// The preset of the run (with live changes).
    pub preset: Preset,
    /// The particles (velocities are the leapfrog half-step velocities).
    pub particles: Particles,
    /// Simulation time of the copy.
    pub time: f64,
}

/// What the UI asks of the simulation.
#[derive(Debug)]
pub enum SimCommand {
    /// Build new initial conditions from this preset (off the render thread) and run
    /// them: covers "load preset", "set parameters" and "restart".
    Restart(Box<Preset>),
    /// Several runs side by side (the δ explorer, `sim::ensemble`), each exactly its
    /// preset's single run, stepped to one common time and published as one state with
    /// one cloud per run: replaces the current run as a restart does.
    Explore(Box<Vec<RunSpec>>),
    /// Change the pressure law live, no restart: the isothermal temperature T, or for
    /// an adiabatic run its entropy S (the value is read by the running model).
    SetTemperature(f64),
    /// Pause (true) or resume (false).
    Pause(bool),
    /// One step, when paused.
    Step,
    /// Requested speed, simulation (or snapshot) time per real second (sets the
    /// pacing lead).
    SetSimSecondsPerSecond(f64),
    /// Reply with a copy of the current state.
    Snapshot(Sender<LiveCopy>),
    /// Stop the thread.
    Shutdown,
}

/// What the simulation reports to the UI.
#[derive(Clone, Debug)]
pub enum SimEvent {
    /// New initial conditions are being generated for run `generation`.
    Generating {
        /// The new run.
        generation: u64,
        /// What it runs (the explorer: its first run's preset).
        preset: Box<Preset>,
        /// The explorer's runs by label ("δ = 0.3"); empty for one run.
        runs: Vec<String>,
    },
    /// Run `generation` has its initial state published.
    Started {
        /// The run.
        generation: u64,
        /// Particles.
        particles: usize,
        /// Grid cells per axis.
        grid: [usize; 3],
        /// Wall time of generating the initial conditions and first forces, ms.
        generate_ms: f64,
    },
    /// Diagnostics of a state of run `generation`.
    Diagnostics {
        /// The run.
        generation: u64,
        /// The values.
        diagnostics: Diagnostics,
    },
    /// The value of a live [`SimCommand::SetTemperature`] now in use: T for an
    /// isothermal run, the entropy S for an adiabatic one.
    TemperatureSet(f64),
    /// Pause state changed.
    Paused(bool),
    /// Snapshot playback (`vplanet show --snapshots`): run `generation` plays this
    /// sequence. Sent when the sequence is opened, on every restart (back to the first
    /// snapshot) and when a snapshot is reported damaged during playback.
    Playback {
        /// The run (incremented by every restart).
        generation: u64,
        /// What is played.
        info: Box<PlaybackInfo>,
    },
    /// Something the operator should know that stops nothing (a damaged snapshot
    /// skipped).
    Warning(String),
    /// Something failed; the thread keeps running (a new preset can be loaded).
    Error {
        /// The run it concerns.
        generation: u64,
        /// The message.
        message: String,
    },
}

/// What a snapshot sequence played by the show holds (plain data for the console; filled
/// by the playback thread, `app::snapshot_thread`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlaybackInfo {
    /// The usable snapshots (part 0 of multi-file ones), by time.
    pub files: Vec<String>,
    /// Their `Header/Time`s, ascending.
    pub times: Vec<f64>,
    /// Display box (`BoxSize`, or the fitted cube of a non-periodic sequence).
    pub box_size: [f32; 3],
    /// Whether positions wrap in the box.
    pub periodic: bool,
    /// Particles loaded at the first snapshot (after the `--max-particles`
    /// subsample): gas (type 0), dark matter (1), stars (4), other types.
    pub counts: [usize; 4],
    /// Whether `--max-particles` thinned the sequence.
    pub subsampled: bool,
    /// The `--max-particles` budget.
    pub budget: u64,
    /// Units, as a line of text (from the files, the flags, or none).
    pub units: String,
    /// Snapshots reported damaged and skipped (messages).
    pub skipped: Vec<String>,
}

impl PlaybackInfo {
    /// Time of the first snapshot.
    pub fn start_time(&self) -> f64 {
        self.times.first().copied().unwrap_or(0.0)
    }

    /// Time of the last snapshot.
    pub fn end_time(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// Number of snapshots shown at or before time `t` (1-based index of the interval's
    /// start snapshot; 0 before any).
    pub fn snapshot_index(&self, t: f64) -> usize {
        self.times.iter().take_while(|&&s| s <= t).count()
    }
}

/// The UI's sending end of the command channel. Never blocks: a command that does not
/// fit is kept and retried on the next [`Self::flush`] (once per frame).
#[derive(Debug)]
pub struct SimControl {
    tx: Sender<SimCommand>,
    pending: VecDeque<SimCommand>,
}

impl SimControl {
    /// A control and the receiving end (for tests and for the thread).
    pub fn channel(capacity: usize) -> (Self, Receiver<SimCommand>) {
        let (tx, rx) = bounded(capacity);
        (
            Self {
                tx,
                pending: VecDeque::new(),
            },
            rx,
        )
    }

    /// Sends `command` now if the channel has room, else queues it.
    pub fn send(&mut self, command: SimCommand) {
        self.pending.push_back(command);
        self.flush();
    }

    /// Sends queued commands while the channel has room.
    pub fn flush(&mut self) {
        while let Some(c) = self.pending.pop_front() {
            match self.tx.try_send(c) {
                Ok(()) => {}
                Err(TrySendError::Full(c)) => {
                    self.pending.push_front(c);
                    break;
                }
                Err(TrySendError::Disconnected(_)) => {
                    self.pending.clear();
                    break;
                }
            }
        }
    }

    /// Another control on the same channel (with its own queue of waiting commands).
    pub fn clone_sender(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            pending: VecDeque::new(),
        }
    }

    /// Commands waiting for room in the channel.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }
}
