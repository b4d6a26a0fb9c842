//! The explorer's live control of an ensemble: play and pause, scrub back and forth
//! across everything computed so far, resume live, and change one run's δ, while the
//! runs keep showing one common time.
//!
//! A [`Player`] owns the [`Ensemble`] and its [`History`]. Each frame
//! ([`Player::advance_frame`]) moves the shown time on by the frame's simulation time
//! (when playing) and brings every run past it. The *frontier* is the latest time ever
//! shown; keyframes are taken only there, so playing again over scrubbed ground
//! replays the same steps (the same bits) and takes no memory.
//!
//! Changing one run's δ ([`Player::set_delta`]) restarts that run at t = 0 and steps it
//! alone through every keyframe's time up to the frontier's last keyframe, replacing
//! its checkpoint in each one ([`History::restart_run`]): afterwards the whole history
//! is again a history of the runs as they now are, so a scrub anywhere shows the new
//! run beside the others' unchanged bits, each exactly its single run. The catch-up
//! costs that one run's steps from 0 to the frontier (at 1M particles about a minute
//! to t = 4 on two cores); it reports its progress and can be abandoned (quit).
//!
//! The m = 2 amplitude A2 of each run (the diagnostics' A2: within r90, about the z
//! axis) is sampled at the first step past every multiple of
//! [`Player::sample_interval`], into one series per run: the console's shared A2(t)
//! plot.

use super::{Ensemble, EnsembleError, History, RunSpec, check_delta, delta_label};
use crate::sim::Simulation;
use crate::sim::diagnostics::fill_position_diagnostics;

/// Default keyframe interval, simulation time units.
pub const DEFAULT_KEYFRAME_INTERVAL: f64 = 0.05;
/// Default A2 sample interval, simulation time units.
pub const DEFAULT_SAMPLE_INTERVAL: f64 = 0.05;
/// Default memory budget of the keyframes' particle arrays: 2 GB (`vplanet explore
/// --history-mb`). Four runs of 1M particles to t = 8 at 0.05 would take 161
/// keyframes of 112 MB, 18 GB; the budget holds 17, so by t = 8 the interval has
/// doubled to 0.8 (10 keyframes, 1.1 GB).
pub const DEFAULT_HISTORY_BUDGET_BYTES: usize = 2_000_000_000;

/// One A2 sample of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct A2Sample {
    /// The run's own time (a step's end).
    pub time: f64,
    /// m = 2 amplitude within r90.
    pub a2: f64,
    /// Half-mass radius.
    pub r50: f64,
}

/// The sample a series shows at `time`: its last one at or before it (a series runs on
/// to the frontier, so after a scrub back the later samples are ahead of the time).
pub fn sample_at(series: &[A2Sample], time: f64) -> Option<&A2Sample> {
    series.iter().rev().find(|s| s.time <= time + 1e-9)
}

/// What the player is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlayState {
    /// The shown time moves on each frame.
    Playing,
    /// The shown time stays.
    Paused,
}

/// A command from the console, a key or OSC.
#[derive(Clone, Debug, PartialEq)]
pub enum PlayerCommand {
    /// Move on from the shown time.
    Play,
    /// Hold the shown time.
    Pause,
    /// Jump to the frontier and play.
    Live,
    /// Show this time (clamped to what has been computed); pauses.
    ScrubTo(f64),
    /// Restart run `run` at dispersion `delta`.
    SetDelta {
        /// Run index.
        run: usize,
        /// New δ (0 ..= 10).
        delta: f64,
    },
}

/// An ensemble under live control.
pub struct Player {
    ensemble: Ensemble,
    history: History,
    shown_time: f64,
    frontier_time: f64,
    state: PlayState,
    sample_interval: f64,
    samples: Vec<Vec<A2Sample>>,
    radii2: Vec<f32>,
}

impl Player {
    /// Takes `ensemble` (at t = 0) and starts its history with the t = 0 keyframe.
    pub fn new(ensemble: Ensemble, history: History, sample_interval: f64) -> Self {
        let runs = ensemble.len();
        let mut player = Self {
            ensemble,
            history,
            shown_time: 0.0,
            frontier_time: 0.0,
            state: PlayState::Playing,
            sample_interval: if sample_interval > 0.0 && sample_interval.is_finite() {
                sample_interval
            } else {
                DEFAULT_SAMPLE_INTERVAL
            },
            samples: vec![Vec::new(); runs],
            radii2: Vec::new(),
        };
        player.shown_time = player.ensemble.time();
        player.frontier_time = player.shown_time;
        player.history.record(&player.ensemble);
        for k in 0..runs {
            player.sample(k);
        }
        player
    }

    /// The runs.
    pub fn ensemble(&self) -> &Ensemble {
        &self.ensemble
    }

    /// The keyframes.
    pub fn history(&self) -> &History {
        &self.history
    }

    /// The time the runs show.
    pub fn shown_time(&self) -> f64 {
        self.shown_time
    }

    /// The latest time ever shown (live stepping resumes here).
    pub fn frontier_time(&self) -> f64 {
        self.frontier_time
    }

    /// The earliest time a scrub reaches.
    pub fn earliest_time(&self) -> f64 {
        self.history.earliest().unwrap_or(0.0)
    }

    /// Playing or paused.
    pub fn state(&self) -> PlayState {
        self.state
    }

    /// Whether the shown time is the frontier (live) rather than a replay.
    pub fn is_live(&self) -> bool {
        self.shown_time >= self.frontier_time
    }

    /// The A2 sample interval.
    pub fn sample_interval(&self) -> f64 {
        self.sample_interval
    }

    /// Run `k`'s A2 series so far, in time order.
    pub fn samples(&self, k: usize) -> &[A2Sample] {
        self.samples.get(k).map_or(&[], Vec::as_slice)
    }

    /// One frame: when playing, the shown time moves on by `frame_time` and every run
    /// is brought past it (keyframes and A2 samples taken at the frontier). Returns the
    /// shown time.
    pub fn advance_frame(&mut self, frame_time: f64) -> Result<f64, EnsembleError> {
        if self.state == PlayState::Playing && frame_time > 0.0 && frame_time.is_finite() {
            self.show(self.shown_time + frame_time)?;
        }
        Ok(self.shown_time)
    }

    /// Carries out one command. `on_step` sees each step a command takes: a restarted
    /// run's catch-up (false abandons it; the player is then left for dropping, as when
    /// quitting) and a scrub's replay (for its progress).
    pub fn apply(
        &mut self,
        command: &PlayerCommand,
        on_step: &mut dyn FnMut(&Simulation) -> bool,
    ) -> Result<(), EnsembleError> {
        match *command {
            PlayerCommand::Play => self.state = PlayState::Playing,
            PlayerCommand::Pause => self.state = PlayState::Paused,
            PlayerCommand::Live => {
                self.scrub(self.frontier_time, on_step)?;
                self.state = PlayState::Playing;
            }
            PlayerCommand::ScrubTo(time) => {
                self.scrub(time, on_step)?;
                self.state = PlayState::Paused;
            }
            PlayerCommand::SetDelta { run, delta } => self.set_delta(run, delta, on_step)?,
        }
        Ok(())
    }

    /// Shows `time` (clamped to the computed span; NaN is refused as out of range);
    /// `on_step` sees each run after each step of the replay (its answer is not asked:
    /// a replay is at most one keyframe interval).
    fn scrub(
        &mut self,
        time: f64,
        on_step: &mut dyn FnMut(&Simulation) -> bool,
    ) -> Result<(), EnsembleError> {
        if !time.is_finite() {
            return Err(EnsembleError::NotInHistory {
                time,
                earliest: self.history.earliest(),
            });
        }
        let time = time.clamp(self.earliest_time(), self.frontier_time);
        self.ensemble
            .scrub_to_seeing(&self.history, time, &mut |_, sim| {
                on_step(sim);
            })?;
        self.shown_time = time;
        Ok(())
    }

    /// Restarts run `run` at `delta`, catches it up through the history (module docs)
    /// and shows the same time as before.
    pub fn set_delta(
        &mut self,
        run: usize,
        delta: f64,
        on_step: &mut dyn FnMut(&Simulation) -> bool,
    ) -> Result<(), EnsembleError> {
        check_delta(delta)?;
        let spec = self.ensemble.run(run)?.spec().with_delta(delta)?;
        self.samples[run].clear();
        let interval = self.sample_interval;
        let samples = &mut self.samples[run];
        let radii2 = &mut self.radii2;
        let mut next_sample = 0.0;
        let completed =
            self.history
                .restart_run(&mut self.ensemble, run, spec, &mut |sim: &Simulation| {
                    if sim.time() >= next_sample {
                        samples.push(sample_of(sim, radii2));
                        next_sample = next_multiple(sim.time(), interval);
                    }
                    on_step(sim)
                })?;
        if !completed {
            return Ok(());
        }
        // Every run from the keyframe before the shown time, on to it.
        self.ensemble.scrub_to(&self.history, self.shown_time)?;
        self.sample(run);
        Ok(())
    }

    /// Brings every run past `time` and shows it; at the frontier, keyframes and samples.
    fn show(&mut self, time: f64) -> Result<(), EnsembleError> {
        let (samples, radii2, interval) =
            (&mut self.samples, &mut self.radii2, self.sample_interval);
        self.ensemble.advance_past_seeing(time, &mut |k, sim| {
            sample_into(&mut samples[k], sim, radii2, interval);
        })?;
        self.shown_time = time;
        if time > self.frontier_time {
            self.frontier_time = time;
        }
        self.history.record(&self.ensemble);
        Ok(())
    }

    /// Samples run `k` when its time has reached the next multiple of the interval
    /// after its last sample.
    fn sample(&mut self, k: usize) {
        let sim = self.ensemble.runs[k].simulation();
        sample_into(
            &mut self.samples[k],
            sim,
            &mut self.radii2,
            self.sample_interval,
        );
    }
}

/// Appends a sample of `sim` to `series` when its time has reached the next multiple
/// of `interval` after the last sample (every step of a run is seen, so a sample is
/// taken at the first step past each multiple, however fast the frames move). A replay
/// over sampled ground adds nothing.
fn sample_into(series: &mut Vec<A2Sample>, sim: &Simulation, radii2: &mut Vec<f32>, interval: f64) {
    let due = series
        .last()
        .is_none_or(|s| sim.time() >= next_multiple(s.time, interval));
    if due {
        series.push(sample_of(sim, radii2));
    }
}

/// The first multiple of `interval` after `time`.
fn next_multiple(time: f64, interval: f64) -> f64 {
    ((time / interval).floor() + 1.0) * interval
}

fn sample_of(sim: &Simulation, radii2: &mut Vec<f32>) -> A2Sample {
    let mut d = crate::sim::Diagnostics::default();
    fill_position_diagnostics(sim.particles(), &mut d, radii2);
    A2Sample {
        time: sim.time(),
        a2: d.a2,
        r50: d.r50,
    }
}

impl RunSpec {
    /// The same run at dispersion `delta`: its preset with `initial.dispersion`
    /// replaced (checked as a preset file's value is), its label's δ replaced.
    pub fn with_delta(&self, delta: f64) -> Result<Self, EnsembleError> {
        check_delta(delta)?;
        let mut preset = self.preset.clone();
        preset.initial.dispersion = delta;
        let label = match self.label.split_once('\n') {
            Some((_, name)) => format!("{}\n{name}", delta_label(delta)),
            None => delta_label(delta),
        };
        preset.validate().map_err(|source| EnsembleError::Preset {
            label: label.clone(),
            source,
        })?;
        Ok(Self { label, preset })
    }
}
