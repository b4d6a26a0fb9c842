//! The simulation thread: owns the [`Simulation`], runs it in its own rayon pool,
//! obeys commands from a bounded channel and publishes every finished state through the
//! triple buffer ([`super::exchange`]). It never waits for the render thread; the
//! render thread never waits for it.
//!
//! Pacing: the thread steps while its time is less than the displayed time plus a lead
//! (`speed × (0.1 s + 2 × step wall time)`), so a fast simulation does not run away from
//! the display and a slow one runs flat out.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};

use super::AppError;
use super::exchange::{StatePublisher, StateReader, StepStats, state_exchange};
use crate::sim::{Diagnostics, Particles, Preset, Simulation};

/// Capacity of the command channel (UI → simulation).
pub const COMMAND_CAPACITY: usize = 64;
/// Capacity of the event channel (simulation → UI); events beyond it are dropped.
pub const EVENT_CAPACITY: usize = 512;
/// Smallest wall time between two diagnostics evaluations (they cost about one pass
/// over the particles).
const DIAGNOSTICS_EVERY: Duration = Duration::from_millis(200);
/// Real-time lead of the simulation ahead of the display, on top of two step times.
const LEAD_S: f64 = 0.1;

/// A copy of the running state, for "record from now" exports.
#[derive(Debug)]
pub struct Snapshot {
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
    /// Change the temperature (isothermal T or adiabatic entropy) live, no restart.
    SetTemperature(f64),
    /// Pause (true) or resume (false).
    Pause(bool),
    /// One step, when paused.
    Step,
    /// Requested simulation time per real second (sets the pacing lead).
    SetSpeed(f64),
    /// Reply with a copy of the current state.
    Snapshot(Sender<Snapshot>),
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
        /// What it runs.
        preset: Box<Preset>,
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
    /// The temperature now in use (after a live change).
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
/// by the playback thread, [`super::snapshot_thread`]).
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

/// Nice value of the simulation workers (Linux): the render thread and the software
/// rasteriser's threads win the cores when both want them, so frame pacing does not
/// depend on how busy the simulation is.
pub const SIM_NICE: i32 = 10;

/// Lowers the calling thread's scheduling priority to [`SIM_NICE`] (Linux; elsewhere a
/// no-op). Failure is harmless (the thread keeps its priority).
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority/gettid have no memory-safety preconditions; on Linux
    // PRIO_PROCESS with a thread id changes only that thread.
    unsafe {
        let tid = libc::gettid();
        let _ = libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, SIM_NICE);
    }
}

/// Options of the simulation thread.
#[derive(Clone, Debug, Default)]
pub struct SimThreadOptions {
    /// Rayon worker threads (0 = one per core).
    pub threads: usize,
    /// Debug: sleep this long after every step (to show that frame pacing does not
    /// depend on the simulation's step time).
    pub debug_step_sleep: Duration,
    /// Run as fast as possible, ignoring the displayed time (tests, benchmarks).
    pub free_run: bool,
    /// Initial requested speed (simulation time per real second).
    pub speed: f64,
}

/// The running simulation thread and the render side's ends of its channels.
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
    /// Starts the thread (named `vplanet-sim`, workers `sim-worker-N`) and asks it to
    /// build `preset`.
    pub fn spawn(preset: Preset, options: SimThreadOptions) -> Result<Self, AppError> {
        let (mut control, commands) = SimControl::channel(COMMAND_CAPACITY);
        let (events_tx, events) = bounded(EVENT_CAPACITY);
        let (publisher, reader) = state_exchange();
        let display = DisplayTime::default();
        let stop = Arc::new(AtomicBool::new(false));
        // Joined when the vplanet-sim thread ends, so no worker outlives the show.
        let pool =
            crate::threads::JoinedPool::new("sim-worker", options.threads, |_| lower_priority())
                .map_err(|_| AppError::Thread("simulation worker pool"))?;
        let mut worker = Worker {
            commands,
            events: events_tx,
            publisher,
            display: display.clone(),
            stop: stop.clone(),
            options,
            sim: None,
            generation: 0,
            paused: false,
            step_once: false,
            speed: 1.0,
            step_wall_s: 0.0,
            steps_per_s: 0.0,
            last_diagnostics: None,
            density: Vec::new(),
        };
        worker.speed = if worker.options.speed > 0.0 {
            worker.options.speed
        } else {
            1.0
        };
        let join = std::thread::Builder::new()
            .name("vplanet-sim".into())
            .spawn(move || pool.install(|| worker.run()))
            .map_err(|_| AppError::Thread("simulation"))?;
        control.send(SimCommand::Restart(Box::new(preset)));
        Ok(Self {
            control,
            reader,
            events,
            display,
            stop,
            join: Some(join),
        })
    }

    /// A handle on a thread started elsewhere (the snapshot playback thread), with the
    /// same channels and shutdown protocol as the simulation thread.
    #[cfg_attr(not(feature = "snapshots"), allow(dead_code))]
    pub(crate) fn from_parts(
        control: SimControl,
        reader: StateReader,
        events: Receiver<SimEvent>,
        display: DisplayTime,
        stop: Arc<AtomicBool>,
        join: JoinHandle<()>,
    ) -> Self {
        Self {
            control,
            reader,
            events,
            display,
            stop,
            join: Some(join),
        }
    }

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

struct Worker {
    commands: Receiver<SimCommand>,
    events: Sender<SimEvent>,
    publisher: StatePublisher,
    display: DisplayTime,
    stop: Arc<AtomicBool>,
    options: SimThreadOptions,
    sim: Option<Simulation>,
    generation: u64,
    paused: bool,
    step_once: bool,
    speed: f64,
    step_wall_s: f64,
    steps_per_s: f64,
    last_diagnostics: Option<Instant>,
    density: Vec<f32>,
}

impl Worker {
    fn emit(&self, e: SimEvent) {
        // A full event queue drops the event: the UI is behind, nothing must wait.
        let _ = self.events.try_send(e);
    }

    fn wants_step(&self) -> bool {
        let Some(sim) = &self.sim else { return false };
        if self.paused {
            return self.step_once;
        }
        if self.options.free_run {
            return true;
        }
        let lead = self.speed * (LEAD_S + 2.0 * self.step_wall_s);
        sim.time() < self.display.get(self.generation) + lead
    }

    fn run(&mut self) {
        loop {
            if self.stop.load(Ordering::SeqCst) {
                return;
            }
            let first = if self.wants_step() {
                self.commands.try_recv().ok()
            } else {
                match self.commands.recv_timeout(Duration::from_millis(5)) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            };
            let mut restart: Option<Box<Preset>> = None;
            let mut next = first;
            while let Some(cmd) = next {
                if !self.handle(cmd, &mut restart) {
                    return;
                }
                next = self.commands.try_recv().ok();
            }
            if let Some(preset) = restart {
                self.restart(*preset);
                continue;
            }
            if self.wants_step() {
                self.step();
            }
        }
    }

    /// Handles one command; false to stop.
    fn handle(&mut self, cmd: SimCommand, restart: &mut Option<Box<Preset>>) -> bool {
        match cmd {
            SimCommand::Restart(p) => *restart = Some(p),
            SimCommand::SetTemperature(t) => {
                if let Some(p) = restart.as_mut() {
                    p.simulation.temperature = t;
                    p.simulation.entropy = t;
                } else if let Some(sim) = &mut self.sim {
                    match sim.set_temperature(t) {
                        Ok(()) => self.emit(SimEvent::TemperatureSet(t)),
                        Err(e) => self.emit(SimEvent::Error {
                            generation: self.generation,
                            message: e.to_string(),
                        }),
                    }
                }
            }
            SimCommand::Pause(p) => {
                self.paused = p;
                self.emit(SimEvent::Paused(p));
            }
            SimCommand::Step => self.step_once = true,
            SimCommand::SetSpeed(s) => {
                if s.is_finite() && s > 0.0 {
                    self.speed = s;
                }
            }
            SimCommand::Snapshot(reply) => {
                if let Some(sim) = &self.sim {
                    let _ = reply.try_send(Snapshot {
                        preset: sim.preset().clone(),
                        particles: sim.particles().clone(),
                        time: sim.time(),
                    });
                }
            }
            SimCommand::Shutdown => return false,
        }
        true
    }

    fn restart(&mut self, preset: Preset) {
        self.generation += 1;
        self.emit(SimEvent::Generating {
            generation: self.generation,
            preset: Box::new(preset.clone()),
        });
        // Free the old run's memory before building the new one.
        self.sim = None;
        self.step_wall_s = 0.0;
        self.steps_per_s = 0.0;
        let t0 = Instant::now();
        match Simulation::new(&preset) {
            Ok(sim) => {
                let generate_ms = t0.elapsed().as_secs_f64() * 1e3;
                let particles = sim.particles().len();
                let grid = sim.shape().cells;
                self.sim = Some(sim);
                self.publish(StepStats::default());
                self.diagnostics(true);
                self.emit(SimEvent::Started {
                    generation: self.generation,
                    particles,
                    grid,
                    generate_ms,
                });
            }
            Err(e) => self.emit(SimEvent::Error {
                generation: self.generation,
                message: e.to_string(),
            }),
        }
    }

    fn step(&mut self) {
        self.step_once = false;
        let Some(sim) = &mut self.sim else { return };
        let t0 = Instant::now();
        let result = sim.step();
        if !self.options.debug_step_sleep.is_zero() {
            std::thread::sleep(self.options.debug_step_sleep);
        }
        let wall = t0.elapsed().as_secs_f64();
        match result {
            Ok(info) => {
                self.step_wall_s = if self.step_wall_s > 0.0 {
                    0.8 * self.step_wall_s + 0.2 * wall
                } else {
                    wall
                };
                self.steps_per_s = 1.0 / self.step_wall_s.max(1e-9);
                let stats = StepStats {
                    steps_per_s: self.steps_per_s,
                    time_step: info.time_step,
                    phase_ms: StepStats::phases_from(&sim.phase_times()),
                    publish_ms: 0.0,
                };
                self.publish(stats);
                self.diagnostics(false);
            }
            Err(e) => {
                // A blown-up run stops; the operator loads another.
                self.sim = None;
                self.emit(SimEvent::Error {
                    generation: self.generation,
                    message: e.to_string(),
                });
            }
        }
    }

    fn diagnostics(&mut self, force: bool) {
        let due = self
            .last_diagnostics
            .is_none_or(|t| t.elapsed() >= DIAGNOSTICS_EVERY);
        if !(force || due) {
            return;
        }
        let Some(sim) = &mut self.sim else { return };
        let d = sim.diagnostics();
        self.last_diagnostics = Some(Instant::now());
        self.emit(SimEvent::Diagnostics {
            generation: self.generation,
            diagnostics: d,
        });
    }

    /// Copies the state in particle id order into the writer's slot and publishes it.
    fn publish(&mut self, mut stats: StepStats) {
        let Some(sim) = &self.sim else { return };
        let t0 = Instant::now();
        sim.particle_cell_density(&mut self.density);
        let density = &self.density;
        let generation = self.generation;
        let result = self.publisher.publish_with(|s| {
            let p = sim.particles();
            let n = p.len();
            s.generation = generation;
            s.time = sim.time();
            s.step = sim.step_count();
            s.box_size = sim.box_size();
            for v in [&mut s.x, &mut s.y, &mut s.z, &mut s.density, &mut s.speed] {
                v.clear();
                v.resize(n, 0.0);
            }
            for i in 0..n {
                let id = p.id[i] as usize;
                if id >= n {
                    continue;
                }
                s.x[id] = p.x[i];
                s.y[id] = p.y[i];
                s.z[id] = p.z[i];
                s.density[id] = density.get(i).copied().unwrap_or(0.0);
                let (vx, vy, vz) = (p.vx[i], p.vy[i], p.vz[i]);
                s.speed[id] = (vx * vx + vy * vy + vz * vz).sqrt();
            }
            stats.publish_ms = t0.elapsed().as_secs_f64() * 1e3;
            s.stats = stats;
        });
        if let Err(e) = result {
            self.emit(SimEvent::Error {
                generation,
                message: e.to_string(),
            });
        }
    }
}
