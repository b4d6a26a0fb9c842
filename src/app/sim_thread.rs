//! The simulation thread: owns the [`Simulation`], runs it in its own rayon pool,
//! obeys commands from a bounded channel and publishes every finished state through the
//! triple buffer ([`super::exchange`]). It never waits for the render thread; the
//! render thread never waits for it. The command loop and the pacing are shared with
//! the snapshot playback thread ([`super::worker`]).

use std::time::{Duration, Instant};

use super::AppError;
use super::worker::{self, Ends, Job};
use crate::protocol::{LiveCopy, SimCommand, SimEvent, StepStats};
use crate::render::explorer::CloudSlice;
use crate::sim::ensemble::{Ensemble, RunSpec};
use crate::sim::{Particles, Preset, SimError, Simulation};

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
                ensemble: None,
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
                scratch: Particles::default(),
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
    /// The explorer's runs, when it runs instead of `sim` (at most one of the two).
    ensemble: Option<Ensemble>,
    /// A restart asked for by the commands of this round (the last one wins).
    restart: Option<Restart>,
    /// The soak's restart clock (`SimThreadOptions::soak_restart_every`).
    soak: Option<Soak>,
    steps_per_s: f64,
    last_diagnostics: Option<Instant>,
    density: Vec<f32>,
    /// One explorer run's predicted particles on the way into the published state.
    scratch: Particles,
}

/// What a restart builds: one run, or the explorer's runs.
enum Restart {
    Run(Box<Preset>),
    Explore(Vec<RunSpec>),
}

impl Restart {
    /// A temperature change asked for before the restart is carried out goes into
    /// what it builds.
    fn set_temperature(&mut self, t: f64) {
        let set = |p: &mut Preset| {
            p.simulation.temperature = t;
            p.simulation.entropy = t;
        };
        match self {
            Restart::Run(p) => set(p),
            Restart::Explore(runs) => runs.iter_mut().for_each(|r| set(&mut r.preset)),
        }
    }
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
    fn due(&mut self, queued: bool) -> Option<Restart> {
        if queued || self.built_at.elapsed() < self.every {
            return None;
        }
        let preset = self.preset.clone()?;
        self.restarts += 1;
        eprintln!("vplanet show: soak restart {}", self.restarts);
        Some(Restart::Run(Box::new(preset)))
    }
}

impl Job for Worker {
    fn ends(&mut self) -> &mut Ends {
        &mut self.ends
    }

    fn wants_work(&mut self) -> bool {
        let time = match (&self.sim, &self.ensemble) {
            (Some(sim), _) => sim.time(),
            (None, Some(e)) => e.time(),
            (None, None) => return false,
        };
        self.ends.wants_work(time)
    }

    fn handle(&mut self, cmd: SimCommand) -> bool {
        let Some(cmd) = self.ends.common_command(cmd) else {
            return true;
        };
        match cmd {
            SimCommand::Restart(p) => self.restart = Some(Restart::Run(p)),
            SimCommand::Explore(runs) => self.restart = Some(Restart::Explore(*runs)),
            SimCommand::SetTemperature(t) => {
                if let Some(r) = self.restart.as_mut() {
                    r.set_temperature(t);
                } else {
                    self.set_temperature(t);
                }
            }
            SimCommand::Snapshot(reply) => {
                if let Some(sim) = &self.sim {
                    let _ = reply.try_send(LiveCopy {
                        preset: sim.preset().clone(),
                        particles: sim.particles().clone(),
                        time: sim.time(),
                    });
                } else if self.ensemble.is_some() {
                    // (The reply sender is dropped: the requester hears "no state".)
                    self.ends.error(
                        "recording from now takes one run; the explorer's runs are \
                         exported with `vplanet export --explore`"
                            .into(),
                    );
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
            Some(Restart::Run(preset)) => {
                self.restart(*preset);
                true
            }
            Some(Restart::Explore(runs)) => {
                self.explore(runs);
                true
            }
            None => false,
        }
    }

    fn work(&mut self) {
        if self.ensemble.is_some() {
            self.step_round();
        } else {
            self.step();
        }
    }
}

impl Worker {
    fn restart(&mut self, preset: Preset) {
        self.ends.generation += 1;
        self.ends.emit(SimEvent::Generating {
            generation: self.ends.generation,
            preset: Box::new(preset.clone()),
            runs: Vec::new(),
        });
        // Free the old run's memory before building the new one.
        self.sim = None;
        self.ensemble = None;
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
                self.started(particles, grid, generate_ms);
            }
            Err(e) => self.ends.error(e.to_string()),
        }
    }

    /// Reports the current run built and its first state published.
    fn started(&self, particles: usize, grid: [usize; 3], generate_ms: f64) {
        self.ends.emit(SimEvent::Started {
            generation: self.ends.generation,
            particles,
            grid,
            generate_ms,
        });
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

    /// A live temperature change: the one run's, or every explorer run's.
    fn set_temperature(&mut self, t: f64) {
        let result = match (&mut self.sim, &mut self.ensemble) {
            (Some(sim), _) => sim.set_temperature(t).map_err(|e| e.to_string()),
            (None, Some(e)) => e.set_temperature(t).map_err(|e| e.to_string()),
            (None, None) => return,
        };
        match result {
            Ok(()) => self.ends.emit(SimEvent::TemperatureSet(t)),
            Err(e) => self.ends.error(e),
        }
    }

    /// Builds the explorer's runs (each exactly its preset's single run) in place of
    /// the current run, as a restart does.
    fn explore(&mut self, runs: Vec<RunSpec>) {
        self.ends.generation += 1;
        let Some(first) = runs.first().map(|r| r.preset.clone()) else {
            self.ends
                .error("the explorer needs at least two runs".into());
            return;
        };
        self.ends.emit(SimEvent::Generating {
            generation: self.ends.generation,
            preset: Box::new(first),
            runs: runs.iter().map(|r| r.label.clone()).collect(),
        });
        self.sim = None;
        self.ensemble = None;
        self.ends.pacing.work_wall_s = 0.0;
        self.steps_per_s = 0.0;
        let t0 = Instant::now();
        let built =
            std::panic::catch_unwind(|| Ensemble::from_runs(runs)).unwrap_or_else(|payload| {
                Err(crate::sim::ensemble::EnsembleError::Run {
                    label: "explorer".into(),
                    source: panicked("building the runs", &*payload),
                })
            });
        match built {
            Ok(ensemble) => {
                let generate_ms = t0.elapsed().as_secs_f64() * 1e3;
                let particles = ensemble
                    .runs()
                    .iter()
                    .map(|r| r.simulation().particles().len())
                    .sum();
                let grid = ensemble.runs()[0].simulation().shape().cells;
                self.ensemble = Some(ensemble);
                self.publish_ensemble(StepStats::default());
                self.started(particles, grid, generate_ms);
            }
            Err(e) => self.ends.error(e.to_string()),
        }
    }

    /// One round of the explorer's runs ([`Ensemble::step_round`]), then one state.
    fn step_round(&mut self) {
        self.ends.pacing.step_once = false;
        let Some(ensemble) = &mut self.ensemble else {
            return;
        };
        let t0 = Instant::now();
        let result =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| ensemble.step_round()))
                .unwrap_or_else(|payload| {
                    Err(crate::sim::ensemble::EnsembleError::Run {
                        label: "explorer".into(),
                        source: panicked(&format!("a round at t = {}", ensemble.time()), &*payload),
                    })
                });
        let wall = t0.elapsed().as_secs_f64();
        match result {
            Ok(()) => {
                self.ends.pacing.record_work(wall);
                self.steps_per_s = 1.0 / self.ends.pacing.work_wall_s.max(1e-9);
                let first = ensemble.runs()[0].simulation();
                let stats = StepStats {
                    steps_per_s: self.steps_per_s,
                    time_step: first.last_time_step(),
                    phases: first.phase_times(),
                    publish_ms: 0.0,
                };
                self.publish_ensemble(stats);
            }
            Err(e) => {
                self.ensemble = None;
                self.ends.error(e.to_string());
            }
        }
    }

    /// Publishes every explorer run at the common time, each predicted inside its last
    /// step (as its single run's outputs are) and in particle id order, one after the
    /// other, one [`CloudSlice`] per run. No drift: the render side interpolates
    /// between these states.
    fn publish_ensemble(&mut self, mut stats: StepStats) {
        let Some(ensemble) = &self.ensemble else {
            return;
        };
        let t0 = Instant::now();
        let time = ensemble.time();
        let box_size = ensemble.runs()[0].simulation().box_size();
        let (scratch, density) = (&mut self.scratch, &mut self.density);
        let mut failed = None;
        self.ends.publish(time, 0, box_size, |s| {
            let total: usize = ensemble
                .runs()
                .iter()
                .map(|r| r.simulation().particles().len())
                .sum();
            for v in [&mut s.x, &mut s.y, &mut s.z, &mut s.density, &mut s.speed] {
                v.clear();
                v.resize(total, 0.0);
            }
            let d = &mut s.drift;
            for v in [&mut d.vx, &mut d.vy, &mut d.vz] {
                v.clear();
            }
            d.time_step = 0.0;
            d.isolated = ensemble.runs()[0].simulation().is_isolated();
            s.particle_type.clear();
            s.clouds.clear();
            let mut start = 0;
            for run in ensemble.runs() {
                let sim = run.simulation();
                if let Err(e) = sim.predicted_particles(time, scratch) {
                    failed = Some(format!("{}: {e}", run.label()));
                    break;
                }
                sim.particle_cell_density(density);
                let n = scratch.len();
                for i in 0..n {
                    let id = scratch.id[i] as usize;
                    if id >= n {
                        continue;
                    }
                    let at = start + id;
                    s.x[at] = scratch.x[i];
                    s.y[at] = scratch.y[i];
                    s.z[at] = scratch.z[i];
                    s.density[at] = density.get(i).copied().unwrap_or(0.0);
                    s.speed[at] = sim.particles().speed(i);
                }
                s.clouds.push(CloudSlice {
                    label: run.label().to_string(),
                    range: start..start + n,
                });
                start += n;
            }
            s.step = ensemble
                .runs()
                .iter()
                .map(|r| r.simulation().step_count())
                .sum();
            stats.publish_ms = t0.elapsed().as_secs_f64() * 1e3;
            s.stats = stats;
        });
        if let Some(e) = failed {
            self.ends.error(e);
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
                s.clouds.clear();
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
