//! What the simulation thread ([`super::sim_thread`]) and the snapshot playback thread
//! (`snapshot_thread`) share: their channel ends, the command loop, the pacing against
//! the displayed time, and publishing into the triple buffer.
//!
//! Pacing: a thread works (steps, or publishes the next playback state) while its time
//! is less than the displayed time plus a lead of `speed × (LEAD_S + 2 × work wall
//! time)`, so a fast thread does not run away from the display and a slow one runs flat
//! out. Paused, it works once per `Step` command.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};

use super::exchange::{SimState, StatePublisher, StateReader, state_exchange};
use crate::protocol::{SimCommand, SimControl, SimEvent};

/// Capacity of the command channel (UI → simulation).
pub const COMMAND_CAPACITY: usize = 64;
/// Capacity of the event channel (simulation → UI); events beyond it are dropped.
pub const EVENT_CAPACITY: usize = 512;
/// Real-time lead of the thread ahead of the display, on top of two work times.
pub const LEAD_S: f64 = 0.1;
/// How long an idle thread waits for a command before looking at the clock again.
const IDLE_WAIT: Duration = Duration::from_millis(5);

/// The displayed time and run, shared from the render thread to the simulation thread
/// (for pacing). Lock-free.
#[derive(Clone, Debug, Default)]
pub struct DisplayTime {
    time_bits: Arc<AtomicU64>,
    generation: Arc<AtomicU64>,
}

impl DisplayTime {
    /// Records that run `generation` is displayed at simulation time `time`.
    pub fn set(&self, generation: u64, time: f64) {
        self.time_bits.store(time.to_bits(), Ordering::Relaxed);
        self.generation.store(generation, Ordering::Relaxed);
    }

    /// The displayed time of run `generation` (0 when another run is displayed).
    pub fn get(&self, generation: u64) -> f64 {
        if self.generation.load(Ordering::Relaxed) == generation {
            f64::from_bits(self.time_bits.load(Ordering::Relaxed))
        } else {
            0.0
        }
    }
}

/// The running simulation (or playback) thread and the render side's ends of its
/// channels.
pub struct SimHandle {
    /// Command sender.
    pub control: SimControl,
    /// Published states.
    pub reader: StateReader,
    /// Events.
    pub events: Receiver<SimEvent>,
    /// Displayed time, for pacing.
    pub display: DisplayTime,
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

impl SimHandle {
    /// Whether the thread is still running.
    pub fn is_running(&self) -> bool {
        self.join.as_ref().is_some_and(|j| !j.is_finished())
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        self.control.send(SimCommand::Shutdown);
        if let Some(j) = self.join.take() {
            // The thread checks `stop` between steps: at most one step to wait for.
            let _ = j.join();
        }
    }
}

/// Speed, pause and single-step state, and the pacing rule of the module docs.
#[derive(Clone, Debug)]
pub struct Pacing {
    /// Paused by the operator.
    pub paused: bool,
    /// One unit of work was asked for while paused.
    pub step_once: bool,
    /// Requested simulation (or snapshot) time per real second.
    pub sim_time_per_s: f64,
    /// Smoothed wall time of one unit of work, seconds.
    pub work_wall_s: f64,
    /// Work as fast as possible, ignoring the displayed time (tests, benchmarks).
    pub free_run: bool,
}

impl Pacing {
    /// Running (not paused) at `sim_time_per_s` (1 when not a positive number).
    pub fn new(sim_time_per_s: f64, free_run: bool) -> Self {
        Self {
            paused: false,
            step_once: false,
            sim_time_per_s: if sim_time_per_s.is_finite() && sim_time_per_s > 0.0 {
                sim_time_per_s
            } else {
                1.0
            },
            work_wall_s: 0.0,
            free_run,
        }
    }

    /// Whether a thread at time `time` should work now, with `displayed` shown.
    pub fn wants_work(&self, time: f64, displayed: f64) -> bool {
        if self.paused {
            return self.step_once;
        }
        if self.free_run {
            return true;
        }
        let lead = self.sim_time_per_s * (LEAD_S + 2.0 * self.work_wall_s);
        time < displayed + lead
    }

    /// Records the wall time of one unit of work (smoothed 0.8 / 0.2).
    pub fn record_work(&mut self, wall_s: f64) {
        self.work_wall_s = if self.work_wall_s > 0.0 {
            0.8 * self.work_wall_s + 0.2 * wall_s
        } else {
            wall_s
        };
    }

    /// Applies `SetSimSecondsPerSecond`: positive finite values only.
    pub fn set_speed(&mut self, sim_time_per_s: f64) {
        if sim_time_per_s.is_finite() && sim_time_per_s > 0.0 {
            self.sim_time_per_s = sim_time_per_s;
        }
    }
}

/// The thread side of the channels, with the run counter and the pacing.
pub struct Ends {
    /// Commands from the UI.
    pub commands: Receiver<SimCommand>,
    /// Events to the UI (dropped when full).
    pub events: Sender<SimEvent>,
    /// The writer of the triple buffer.
    pub publisher: StatePublisher,
    /// The displayed time.
    pub display: DisplayTime,
    /// Set when the handle is dropped.
    pub stop: Arc<AtomicBool>,
    /// The current run: incremented on every restart.
    pub generation: u64,
    /// Speed, pause, step.
    pub pacing: Pacing,
}

impl Ends {
    /// Sends `e` unless the event queue is full: the UI is behind, nothing must wait.
    pub fn emit(&self, e: SimEvent) {
        let _ = self.events.try_send(e);
    }

    /// Reports an error of the current run.
    pub fn error(&self, message: String) {
        self.emit(SimEvent::Error {
            generation: self.generation,
            message,
        });
    }

    /// Whether a thread at `time` should work now (see [`Pacing::wants_work`]).
    pub fn wants_work(&self, time: f64) -> bool {
        self.pacing
            .wants_work(time, self.display.get(self.generation))
    }

    /// Handles the commands both threads treat alike (`Pause`, `Step`, `SetSimSecondsPerSecond`);
    /// gives the others back.
    pub fn common_command(&mut self, cmd: SimCommand) -> Option<SimCommand> {
        match cmd {
            SimCommand::Pause(p) => {
                self.pacing.paused = p;
                self.emit(SimEvent::Paused(p));
            }
            SimCommand::Step => self.pacing.step_once = true,
            SimCommand::SetSimSecondsPerSecond(s) => self.pacing.set_speed(s),
            other => return Some(other),
        }
        None
    }

    /// Fills the writer's slot with `fill` (after setting the run and time fields) and
    /// publishes it; a slot that is busy (a protocol violation) is reported as an
    /// error event. Returns whether it published.
    pub fn publish(
        &mut self,
        time: f64,
        step: u64,
        box_size: [f32; 3],
        fill: impl FnOnce(&mut SimState),
    ) -> bool {
        let generation = self.generation;
        let result = self.publisher.publish_with(|s| {
            s.generation = generation;
            s.time = time;
            s.step = step;
            s.box_size = box_size;
            fill(s);
        });
        match result {
            Ok(()) => true,
            Err(e) => {
                self.error(e.to_string());
                false
            }
        }
    }
}

/// One of the two worker threads, driven by [`run`].
pub trait Job {
    /// The shared ends.
    fn ends(&mut self) -> &mut Ends;
    /// Whether there is work to do now (decides between polling and waiting for
    /// commands).
    fn wants_work(&mut self) -> bool;
    /// Handles one command; false to stop the thread.
    fn handle(&mut self, cmd: SimCommand) -> bool;
    /// Called once the queued commands are handled; true when it did something that
    /// replaces this round's work (a restart).
    fn after_commands(&mut self) -> bool;
    /// One unit of work (a step, the next playback state).
    fn work(&mut self);
}

/// The command loop: drain the commands (waiting for one when there is no work), then
/// work once; until `Shutdown`, a dropped handle or a disconnected channel.
pub fn run(job: &mut impl Job) {
    loop {
        if job.ends().stop.load(Ordering::SeqCst) {
            return;
        }
        let first = if job.wants_work() {
            job.ends().commands.try_recv().ok()
        } else {
            match job.ends().commands.recv_timeout(IDLE_WAIT) {
                Ok(c) => Some(c),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => return,
            }
        };
        let mut next = first;
        while let Some(cmd) = next {
            if !job.handle(cmd) {
                return;
            }
            next = job.ends().commands.try_recv().ok();
        }
        if job.after_commands() {
            continue;
        }
        if job.wants_work() {
            job.work();
        }
    }
}

/// Creates the channels and the triple buffer of a worker thread, and starts it with
/// `spawn` (which receives the thread's ends and returns its join handle).
pub fn start(
    sim_time_per_s: f64,
    free_run: bool,
    spawn: impl FnOnce(Ends) -> std::io::Result<JoinHandle<()>>,
) -> std::io::Result<SimHandle> {
    let (control, commands) = SimControl::channel(COMMAND_CAPACITY);
    let (events_tx, events) = bounded(EVENT_CAPACITY);
    let (publisher, reader) = state_exchange();
    let display = DisplayTime::default();
    let stop = Arc::new(AtomicBool::new(false));
    let ends = Ends {
        commands,
        events: events_tx,
        publisher,
        display: display.clone(),
        stop: stop.clone(),
        generation: 0,
        pacing: Pacing::new(sim_time_per_s, free_run),
    };
    let join = spawn(ends)?;
    Ok(SimHandle {
        control,
        reader,
        events,
        display,
        stop,
        join: Some(join),
    })
}
