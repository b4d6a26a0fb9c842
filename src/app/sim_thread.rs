//! The simulation thread: owns the [`Simulation`], runs it in its own rayon pool,
//! obeys commands from a bounded channel and publishes every finished state through the
//! triple buffer ([`super::exchange`]). It never waits for the render thread; the
//! render thread never waits for it. The command loop and the pacing are shared with
//! the snapshot playback thread ([`super::worker`]).

use std::time::{Duration, Instant};

use super::AppError;
use super::worker::{self, Ends, Job};
use crate::protocol::{LiveCopy, SimCommand, SimEvent, StepStats};
use crate::sim::{Preset, SimError, Simulation};

pub use super::worker::{COMMAND_CAPACITY, DisplayTime, EVENT_CAPACITY, SimHandle};

/// Smallest wall time between two diagnostics evaluations (they cost about one pass
/// over the particles).
const DIAGNOSTICS_EVERY: Duration = Duration::from_millis(200);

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
    /// Soak testing (`vplanet show --soak-restart-every SECONDS`, hidden): restart the
    /// current preset whenever this long has passed since the last run was built, as
    /// an operator pressing Restart would (the same `Generating`/`Started` events and
    /// the same teardown of the old run). Each such restart is reported on stderr as
    /// `vplanet show: soak restart N`. `None`: never (the default).
    pub soak_restart_every: Option<Duration>,
}

/// Test hooks of the simulation thread ([`SimHandle::spawn_with_hooks`]).
#[derive(Clone, Debug, Default)]
pub struct SimTestHooks {
    /// Before every step the thread waits for one token on this channel (a step that
    /// takes as long as the test wants; a disconnected channel stops the waiting).
    /// While it waits the thread handles no command: drop the sender before the handle.
    pub step_gate: Option<crossbeam_channel::Receiver<()>>,
    /// Panic inside the step that would complete step `N` (as a bug in the step would),
    /// to show that the panic is reported and the thread lives on.
    pub panic_at_step: Option<u64>,
}

impl SimHandle {
    /// Starts the simulation thread (named `vplanet-sim`, workers `sim-worker-N`) and
    /// asks it to build `preset`.
    pub fn spawn(preset: Preset, options: SimThreadOptions) -> Result<Self, AppError> {
        Self::spawn_with_hooks(preset, options, SimTestHooks::default())
    }

    /// [`SimHandle::spawn`] with test hooks.
    pub fn spawn_with_hooks(
        preset: Preset,
        options: SimThreadOptions,
        hooks: SimTestHooks,
    ) -> Result<Self, AppError> {
        // Joined when the vplanet-sim thread ends, so no worker outlives the show.
        let pool =
            crate::threads::JoinedPool::new("sim-worker", options.threads, |_| lower_priority())
                .map_err(|_| AppError::Thread("simulation worker pool"))?;
        let mut handle = worker::start(options.speed, options.free_run, move |ends| {
            let mut w = Worker {
                ends,
                debug_step_sleep: options.debug_step_sleep,
                step_gate: hooks.step_gate,
                panic_at_step: hooks.panic_at_step,
                sim: None,
                restart: None,
                soak: options.soak_restart_every.map(|every| Soak {
                    every,
                    preset: None,
                    built_at: Instant::now(),
                    restarts: 0,
                }),
                steps_per_s: 0.0,
                last_diagnostics: None,
                density: Vec::new(),
            };
            std::thread::Builder::new()
                .name("vplanet-sim".into())
                .spawn(move || pool.install(|| worker::run(&mut w)))
        })
        .map_err(|_| AppError::Thread("simulation"))?;
        handle.control.send(SimCommand::Restart(Box::new(preset)));
        Ok(handle)
    }
}

/// A panic caught on the simulation thread, as the error the console shows.
fn panicked(during: &str, payload: &(dyn std::any::Any + Send)) -> SimError {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    SimError::Panicked {
        during: during.to_string(),
        message: what,
    }
}

struct Worker {
    ends: Ends,
    debug_step_sleep: Duration,
    step_gate: Option<crossbeam_channel::Receiver<()>>,
    panic_at_step: Option<u64>,
    sim: Option<Simulation>,
    /// A restart asked for by the commands of this round (the last one wins).
    restart: Option<Box<Preset>>,
    /// The soak's restart clock (`SimThreadOptions::soak_restart_every`).
    soak: Option<Soak>,
    steps_per_s: f64,
    last_diagnostics: Option<Instant>,
    density: Vec<f32>,
}

/// The soak's periodic restart: the preset of the last restart and when it was built.
struct Soak {
    every: Duration,
    preset: Option<Preset>,
    built_at: Instant,
    restarts: u64,
}

impl Soak {
    /// The preset to restart now, if the period has passed since the last build and no
    /// other restart is queued.
    fn due(&mut self, queued: bool) -> Option<Box<Preset>> {
        if queued || self.built_at.elapsed() < self.every {
            return None;
        }
        let preset = self.preset.clone()?;
        self.restarts += 1;
        eprintln!("vplanet show: soak restart {}", self.restarts);
        Some(Box::new(preset))
    }
}

impl Job for Worker {
    fn ends(&mut self) -> &mut Ends {
        &mut self.ends
    }

    fn wants_work(&mut self) -> bool {
        self.sim
            .as_ref()
            .is_some_and(|sim| self.ends.wants_work(sim.time()))
    }

    fn handle(&mut self, cmd: SimCommand) -> bool {
        let Some(cmd) = self.ends.common_command(cmd) else {
            return true;
        };
        match cmd {
            SimCommand::Restart(p) => self.restart = Some(p),
            SimCommand::SetTemperature(t) => {
                if let Some(p) = self.restart.as_mut() {
                    p.simulation.temperature = t;
                    p.simulation.entropy = t;
                } else if let Some(sim) = &mut self.sim {
                    match sim.set_temperature(t) {
                        Ok(()) => self.ends.emit(SimEvent::TemperatureSet(t)),
                        Err(e) => self.ends.error(e.to_string()),
                    }
                }
            }
            SimCommand::Snapshot(reply) => {
                if let Some(sim) = &self.sim {
                    let _ = reply.try_send(LiveCopy {
                        preset: sim.preset().clone(),
                        particles: sim.particles().clone(),
                        time: sim.time(),
                    });
                }
            }
            SimCommand::Shutdown => return false,
            // Handled by `common_command`.
            SimCommand::Pause(_) | SimCommand::Step | SimCommand::SetSimSecondsPerSecond(_) => {}
        }
        true
    }

    fn after_commands(&mut self) -> bool {
        if let Some(soak) = &mut self.soak
            && let Some(p) = soak.due(self.restart.is_some())
        {
            self.restart = Some(p);
        }
        match self.restart.take() {
            Some(preset) => {
                self.restart(*preset);
                true
            }
            None => false,
        }
    }

    fn work(&mut self) {
        self.step();
    }
}

impl Worker {
    fn restart(&mut self, preset: Preset) {
        self.ends.generation += 1;
        self.ends.emit(SimEvent::Generating {
            generation: self.ends.generation,
            preset: Box::new(preset.clone()),
        });
        // Free the old run's memory before building the new one.
        self.sim = None;
        self.ends.pacing.work_wall_s = 0.0;
        self.steps_per_s = 0.0;
        let t0 = Instant::now();
        let built = std::panic::catch_unwind(|| Simulation::new(&preset))
            .unwrap_or_else(|payload| Err(panicked("building the run", &*payload)));
        if let Some(soak) = &mut self.soak {
            soak.built_at = Instant::now();
            soak.preset = Some(preset);
        }
        match built {
            Ok(sim) => {
                let generate_ms = t0.elapsed().as_secs_f64() * 1e3;
                let particles = sim.particles().len();
                let grid = sim.shape().cells;
                self.sim = Some(sim);
                self.publish(StepStats::default());
                self.diagnostics(true);
                self.ends.emit(SimEvent::Started {
                    generation: self.ends.generation,
                    particles,
                    grid,
                    generate_ms,
                });
            }
            Err(e) => self.ends.error(e.to_string()),
        }
    }

    fn step(&mut self) {
        self.ends.pacing.step_once = false;
        if let Some(gate) = &self.step_gate
            && gate.recv().is_err()
        {
            self.step_gate = None;
        }
        let Some(sim) = &mut self.sim else { return };
        let t0 = Instant::now();
        let panic_now = self.panic_at_step == Some(sim.step_count() + 1);
        // A panic inside the step (a bug, or an assertion such as the deposit's write
        // window) must not take the show down: it is caught here, reported like a
        // blown-up run (the console shows it, the dome keeps the last published state)
        // and the thread goes on obeying commands, so the operator can restart.
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            if panic_now {
                panic!("SimTestHooks::panic_at_step: injected panic");
            }
            sim.step()
        }))
        .unwrap_or_else(|payload| {
            Err(panicked(
                &format!("step {} (t = {})", sim.step_count() + 1, sim.time()),
                &*payload,
            ))
        });
        if !self.debug_step_sleep.is_zero() {
            std::thread::sleep(self.debug_step_sleep);
        }
        let wall = t0.elapsed().as_secs_f64();
        match result {
            Ok(info) => {
                self.ends.pacing.record_work(wall);
                self.steps_per_s = 1.0 / self.ends.pacing.work_wall_s.max(1e-9);
                let stats = StepStats {
                    steps_per_s: self.steps_per_s,
                    time_step: info.time_step,
                    phases: sim.phase_times(),
                    publish_ms: 0.0,
                };
                self.publish(stats);
                self.diagnostics(false);
            }
            Err(e) => {
                // A blown-up run stops (after a panic its state is not trusted either);
                // the published state stays on the dome; the operator loads another.
                self.sim = None;
                self.ends.error(e.to_string());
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
        self.ends.emit(SimEvent::Diagnostics {
            generation: self.ends.generation,
            diagnostics: d,
        });
    }

    /// Copies the state in particle id order into the writer's slot and publishes it.
    fn publish(&mut self, mut stats: StepStats) {
        let Some(sim) = &self.sim else { return };
        let t0 = Instant::now();
        sim.particle_cell_density(&mut self.density);
        let density = &self.density;
        self.ends
            .publish(sim.time(), sim.step_count(), sim.box_size(), |s| {
                let p = sim.particles();
                let n = p.len();
                let d = &mut s.drift;
                for v in [
                    &mut s.x,
                    &mut s.y,
                    &mut s.z,
                    &mut s.density,
                    &mut s.speed,
                    &mut d.vx,
                    &mut d.vy,
                    &mut d.vz,
                ] {
                    v.clear();
                    v.resize(n, 0.0);
                }
                d.time_step = sim.last_time_step();
                d.isolated = sim.is_isolated();
                for i in 0..n {
                    let id = p.id[i] as usize;
                    if id >= n {
                        continue;
                    }
                    s.x[id] = p.x[i];
                    s.y[id] = p.y[i];
                    s.z[id] = p.z[i];
                    s.density[id] = density.get(i).copied().unwrap_or(0.0);
                    s.speed[id] = p.speed(i);
                    s.drift.vx[id] = p.vx[i];
                    s.drift.vy[id] = p.vy[i];
                    s.drift.vz[id] = p.vz[i];
                }
                stats.publish_ms = t0.elapsed().as_secs_f64() * 1e3;
                s.stats = stats;
            });
    }
}
