//! Scrubbing an ensemble back in time with bounded memory.
//!
//! A [`History`] keeps keyframes: every run's [`Checkpoint`] (the state between two
//! steps from which [`Simulation::restore`] continues bit-identically), taken when the
//! common time has moved on by the keyframe interval. Going back to a time `t`
//! ([`Ensemble::scrub_to`]) restores every run from the latest keyframe at or before
//! `t` and steps them on to `t`: each run then takes the very steps it took the first
//! time, so the states shown at `t`, and everything played on from there, are the
//! same bits as before (`tests/gpu/explore.rs`).
//!
//! The memory bound: the keyframes' particle arrays never exceed the budget
//! ([`History::new`]). When a new keyframe would pass it, every other keyframe is
//! dropped (the first one, at the start, always stays) and the interval doubles, so the
//! whole run stays reachable, at most one interval of replay from any time.

use std::collections::VecDeque;

use super::{Ensemble, EnsembleError};
use crate::sim::{Checkpoint, Particles, Simulation};

/// Bytes of one checkpoint's particle arrays.
fn checkpoint_bytes(p: &Particles) -> usize {
    let floats = p.x.len() * 6 + p.thermal.len();
    floats * 4 + p.id.len() * 4
}

/// One keyframe: every run's checkpoint, in run order.
struct Keyframe {
    /// The latest of the runs' own times (every run is restorable to show any time
    /// from here on).
    latest_time: f64,
    runs: Vec<Checkpoint>,
    bytes: usize,
}

/// Keyframes of an ensemble's past, within a memory budget.
pub struct History {
    interval: f64,
    budget_bytes: usize,
    keyframes: VecDeque<Keyframe>,
}

impl History {
    /// An empty history taking a keyframe each `interval` of simulation time (> 0),
    /// its keyframes' particle arrays within `budget_bytes` (at least two keyframes'
    /// worth are always kept: the start and the latest).
    pub fn new(interval: f64, budget_bytes: usize) -> Self {
        Self {
            interval: if interval > 0.0 && interval.is_finite() {
                interval
            } else {
                1.0
            },
            budget_bytes,
            keyframes: VecDeque::new(),
        }
    }

    /// The interval between keyframes now (it doubles when the budget is reached).
    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// Bytes the keyframes hold.
    pub fn bytes(&self) -> usize {
        self.keyframes.iter().map(|k| k.bytes).sum()
    }

    /// Number of keyframes.
    pub fn len(&self) -> usize {
        self.keyframes.len()
    }

    /// True before the first keyframe.
    pub fn is_empty(&self) -> bool {
        self.keyframes.is_empty()
    }

    /// The earliest time a scrub can reach (the first keyframe's).
    pub fn earliest(&self) -> Option<f64> {
        self.keyframes.front().map(|k| k.latest_time)
    }

    /// Forgets everything (a run was restarted: its old states are no longer its).
    pub fn clear(&mut self) {
        self.keyframes.clear();
    }

    /// Takes a keyframe of `ensemble` when there is none yet or its common time has
    /// moved on by the interval since the last one. Returns whether it took one.
    pub fn record(&mut self, ensemble: &Ensemble) -> bool {
        let due = self
            .keyframes
            .back()
            .is_none_or(|k| ensemble.time() >= k.latest_time + self.interval);
        if !due {
            return false;
        }
        let runs: Vec<Checkpoint> = ensemble.runs.iter().map(|r| r.sim.checkpoint()).collect();
        let bytes = runs.iter().map(|c| checkpoint_bytes(&c.particles)).sum();
        let latest_time = runs
            .iter()
            .map(|c| c.time)
            .fold(f64::NEG_INFINITY, f64::max);
        self.keyframes.push_back(Keyframe {
            latest_time,
            runs,
            bytes,
        });
        while self.bytes() > self.budget_bytes && self.keyframes.len() > 2 {
            self.thin();
        }
        true
    }

    /// Drops every other keyframe after the first (the latest stays) and doubles the
    /// interval.
    fn thin(&mut self) {
        let last = self.keyframes.len() - 1;
        let kept: VecDeque<Keyframe> = std::mem::take(&mut self.keyframes)
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % 2 == 0 || *i == last)
            .map(|(_, k)| k)
            .collect();
        self.keyframes = kept;
        self.interval *= 2.0;
    }

    /// Replaces run `index` of `ensemble` with a new run of `spec` and steps it alone
    /// through every keyframe's time, putting its own checkpoint in each keyframe: the
    /// state it had last at or before the keyframe's time (from which a scrub steps it
    /// on, as it does every run). Afterwards the new run stands past the last
    /// keyframe's time and every keyframe is a keyframe of the runs as they now are;
    /// scrub to show a time. `on_step` sees the new run at t = 0 and after each step,
    /// and returns false to stop (the history is then left half-rewritten: drop it).
    /// Returns whether it completed.
    pub fn restart_run(
        &mut self,
        ensemble: &mut Ensemble,
        index: usize,
        spec: super::RunSpec,
        on_step: &mut dyn FnMut(&Simulation) -> bool,
    ) -> Result<bool, EnsembleError> {
        ensemble.restart(index, spec)?;
        let run = &mut ensemble.runs[index];
        if !on_step(&run.sim) {
            return Ok(false);
        }
        let mut before = run.sim.checkpoint();
        for key in &mut self.keyframes {
            while run.sim.time() <= key.latest_time {
                before = run.sim.checkpoint();
                run.sim.step().map_err(|source| EnsembleError::Run {
                    label: run.spec.label.clone(),
                    source,
                })?;
                if !on_step(&run.sim) {
                    return Ok(false);
                }
            }
            if let Some(slot) = key.runs.get_mut(index) {
                *slot = before.clone();
            }
            key.bytes = key
                .runs
                .iter()
                .map(|c| checkpoint_bytes(&c.particles))
                .sum();
        }
        Ok(true)
    }

    /// The latest keyframe from which every run can show `time`.
    fn before(&self, time: f64) -> Option<&Keyframe> {
        self.keyframes.iter().rev().find(|k| k.latest_time <= time)
    }
}

impl Ensemble {
    /// Goes back (or forward) to show `time`: every run restored from `history`'s
    /// latest keyframe at or before `time`, then stepped past it (the steps it took
    /// the first time). Fails when `time` is before the history's first keyframe.
    pub fn scrub_to(&mut self, history: &History, time: f64) -> Result<(), EnsembleError> {
        self.scrub_to_seeing(history, time, &mut |_, _| {})
    }

    /// [`Self::scrub_to`], showing `after_step` each run after each step of the replay.
    pub fn scrub_to_seeing(
        &mut self,
        history: &History,
        time: f64,
        after_step: &mut dyn FnMut(usize, &Simulation),
    ) -> Result<(), EnsembleError> {
        let Some(key) = history.before(time) else {
            return Err(EnsembleError::NotInHistory {
                time,
                earliest: history.earliest(),
            });
        };
        if key.runs.len() != self.runs.len() {
            return Err(EnsembleError::NotInHistory {
                time,
                earliest: history.earliest(),
            });
        }
        for (run, checkpoint) in self.runs.iter_mut().zip(&key.runs) {
            run.sim =
                Simulation::restore(&run.spec.preset, checkpoint.clone()).map_err(|source| {
                    EnsembleError::Run {
                        label: run.spec.label.clone(),
                        source,
                    }
                })?;
        }
        self.advance_past_seeing(time, after_step)
    }
}
