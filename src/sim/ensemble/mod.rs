//! Several runs of one family side by side: the δ explorer's model.
//!
//! An [`Ensemble`] holds 2 to [`MAX_RUNS`] simulations, each built from its own
//! [`Preset`] exactly as a single run of that preset is (`Simulation::new`), and
//! advances them to a common simulation time. A run only ever takes its own Courant
//! steps ([`Simulation::advance_past`]: it steps while its time is before the
//! requested one), so the steps a run takes, and therefore its bits, do not depend on
//! the other runs, on the order the runs are stepped in, or on which output times were
//! asked for on the way: an explorer run at time `t` is bit for bit the single run of
//! its preset at `t` (`tests/gpu/explore.rs`). The state shown at `t` is predicted from
//! each run's last step ([`Simulation::predict`]), as a single run's outputs are.
//!
//! How the runs share the machine: one rayon pool (the caller's), the runs stepped one
//! step at a time, the run furthest behind first ([`Ensemble::advance_past`]). Every
//! step is already data-parallel over all cores, so running the steps in turn keeps
//! every core busy without the runs competing for caches, and N runs cost about N
//! single runs (docs/explorer.md has the measured cost).
//!
//! Restarting one run ([`Ensemble::restart`], e.g. a new δ) replaces that run's
//! simulation with a new one at t = 0; the others are not touched. The next
//! [`Ensemble::advance_past`] brings the new run up to the common time first.
//!
//! Scrubbing back in time ([`History`], [`Ensemble::scrub_to`]): keyframes of every
//! run's checkpoint within a memory budget; a scrub restores the latest keyframe before
//! the time and replays the same steps, so it shows the same bits.

mod history;
mod player;

pub use history::History;
pub use player::{
    A2Sample, DEFAULT_HISTORY_BUDGET_BYTES, DEFAULT_KEYFRAME_INTERVAL, DEFAULT_SAMPLE_INTERVAL,
    PlayState, Player, PlayerCommand, sample_at,
};

use super::config::Preset;
use super::{ConfigError, OutputState, SimError, Simulation};

/// Fewest runs an ensemble holds.
pub const MIN_RUNS: usize = 2;
/// Most runs an ensemble holds (six clouds still fit the dome's ring).
pub const MAX_RUNS: usize = 6;
/// The δ values of the paper's comparison (the default family).
pub const DEFAULT_DELTAS: [f64; 4] = [0.1, 0.3, 0.5, 0.8];
/// The preset key a δ of [`Members::Deltas`] overrides.
pub const DISPERSION_KEY: &str = "initial.dispersion";
/// Allowed δ (the preset's own range of `initial.dispersion`).
pub const DISPERSION_RANGE: std::ops::RangeInclusive<f64> = 0.0..=10.0;

/// Why an ensemble could not be built or advanced.
#[derive(Debug, thiserror::Error)]
pub enum EnsembleError {
    /// Fewer than [`MIN_RUNS`] or more than [`MAX_RUNS`] runs asked for.
    #[error("{count} runs asked for: an explorer holds {MIN_RUNS} ..= {MAX_RUNS}")]
    RunCount {
        /// How many were asked for.
        count: usize,
    },
    /// A δ outside [`DISPERSION_RANGE`] (or not a number).
    #[error("delta = {value} is outside the allowed range 0 ..= 10")]
    Delta {
        /// The value asked for.
        value: f64,
    },
    /// A run index past the last run.
    #[error("run {index} does not exist: the ensemble has runs 0 ..= {}", count - 1)]
    NoSuchRun {
        /// The index asked for.
        index: usize,
        /// Runs in the ensemble.
        count: usize,
    },
    /// A scrub to a time the history does not reach.
    #[error("t = {time} is not in the history (earliest: {earliest:?})")]
    NotInHistory {
        /// The time asked for.
        time: f64,
        /// The earliest time the history reaches (`None`: it is empty).
        earliest: Option<f64>,
    },
    /// A run's preset could not be loaded.
    #[error("run '{label}': {source}")]
    Preset {
        /// The run's label.
        label: String,
        /// Why.
        #[source]
        source: ConfigError,
    },
    /// A run's simulation failed to build or to step.
    #[error("run '{label}': {source}")]
    Run {
        /// The run's label.
        label: String,
        /// Why.
        #[source]
        source: SimError,
    },
}

/// Which runs an ensemble holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Members {
    /// One preset at several δ (`initial.dispersion` overridden).
    Deltas(Vec<f64>),
    /// Several presets (built-in names or files).
    Presets(Vec<String>),
}

impl Default for Members {
    fn default() -> Self {
        Self::Deltas(DEFAULT_DELTAS.to_vec())
    }
}

/// What an ensemble is made of: a base preset with overrides, and its members.
#[derive(Clone, Debug, PartialEq)]
pub struct EnsembleSpec {
    /// The preset the δ values apply to (ignored by [`Members::Presets`]).
    pub base_preset: String,
    /// `section.key=value` overrides applied to every run (`--set`, `--particles`).
    pub overrides: Vec<String>,
    /// The runs.
    pub members: Members,
}

impl Default for EnsembleSpec {
    fn default() -> Self {
        Self {
            base_preset: super::config::DEFAULT_PRESET.to_string(),
            overrides: Vec::new(),
            members: Members::default(),
        }
    }
}

/// One run's preset and the label the dome and the console name it by.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// "δ = 0.3" (a δ member) or the preset's name and δ.
    pub label: String,
    /// The run's preset, with every override applied and validated.
    pub preset: Preset,
}

impl RunSpec {
    /// The run of `base` (with `overrides`) at dispersion `delta`: the preset a single
    /// run gets from `--preset base --set initial.dispersion=delta` plus the overrides.
    pub fn at_delta(base: &str, overrides: &[String], delta: f64) -> Result<Self, EnsembleError> {
        check_delta(delta)?;
        let label = delta_label(delta);
        let mut sets = overrides.to_vec();
        sets.push(format!("{DISPERSION_KEY}={delta}"));
        let preset = Preset::load(base, &sets).map_err(|source| EnsembleError::Preset {
            label: label.clone(),
            source,
        })?;
        Ok(Self { label, preset })
    }

    /// The run of preset `name` (with `overrides`), labelled by its name and δ.
    pub fn of_preset(name: &str, overrides: &[String]) -> Result<Self, EnsembleError> {
        let preset = Preset::load(name, overrides).map_err(|source| EnsembleError::Preset {
            label: name.to_string(),
            source,
        })?;
        Ok(Self::labelled(name, preset))
    }

    /// The run of `preset`, loaded from `name`, labelled by its δ and the name's stem
    /// ("δ = 0.5\ntwo-arms").
    pub fn labelled(name: &str, preset: Preset) -> Self {
        let short = std::path::Path::new(name)
            .file_stem()
            .map_or(name.to_string(), |s| s.to_string_lossy().into_owned());
        let label = format!("{}\n{short}", delta_label(preset.initial.dispersion));
        Self { label, preset }
    }

    /// The run of an already loaded `preset` (the console's draft) at dispersion
    /// `delta`: the same preset [`RunSpec::at_delta`] loads for it.
    pub fn with_dispersion(preset: &Preset, delta: f64) -> Result<Self, EnsembleError> {
        check_delta(delta)?;
        let mut preset = preset.clone();
        preset.initial.dispersion = delta;
        Ok(Self {
            label: delta_label(delta),
            preset,
        })
    }

    /// The δ of the run's preset.
    pub fn delta(&self) -> f64 {
        self.preset.initial.dispersion
    }
}

/// "δ = 0.3": how a run of dispersion `delta` is named on the dome.
pub fn delta_label(delta: f64) -> String {
    format!("δ = {delta}")
}

/// Checks one δ against [`DISPERSION_RANGE`].
pub fn check_delta(delta: f64) -> Result<(), EnsembleError> {
    if delta.is_finite() && DISPERSION_RANGE.contains(&delta) {
        Ok(())
    } else {
        Err(EnsembleError::Delta { value: delta })
    }
}

impl EnsembleSpec {
    /// Checks the number of runs and every δ, without loading anything.
    pub fn check(&self) -> Result<(), EnsembleError> {
        let count = match &self.members {
            Members::Deltas(d) => d.len(),
            Members::Presets(p) => p.len(),
        };
        if !(MIN_RUNS..=MAX_RUNS).contains(&count) {
            return Err(EnsembleError::RunCount { count });
        }
        if let Members::Deltas(d) = &self.members {
            d.iter().try_for_each(|&v| check_delta(v))?;
        }
        Ok(())
    }

    /// Every run's preset, loaded and validated (nothing is simulated).
    pub fn runs(&self) -> Result<Vec<RunSpec>, EnsembleError> {
        self.check()?;
        match &self.members {
            Members::Deltas(d) => d
                .iter()
                .map(|&v| RunSpec::at_delta(&self.base_preset, &self.overrides, v))
                .collect(),
            Members::Presets(p) => p
                .iter()
                .map(|name| RunSpec::of_preset(name, &self.overrides))
                .collect(),
        }
    }
}

/// One run of an ensemble.
pub struct Run {
    spec: RunSpec,
    sim: Simulation,
}

impl Run {
    /// The run's preset and label.
    pub fn spec(&self) -> &RunSpec {
        &self.spec
    }

    /// The run's label ("δ = 0.3").
    pub fn label(&self) -> &str {
        &self.spec.label
    }

    /// The run's simulation.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The run's simulation, mutable (diagnostics synchronise the last half kick on
    /// the fly and need it; stepping it directly breaks the common time).
    pub fn simulation_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }
}

/// Several runs advanced to a common simulation time.
pub struct Ensemble {
    runs: Vec<Run>,
}

impl Ensemble {
    /// Builds every run of `spec` (initial conditions and first forces, one run after
    /// the other).
    pub fn new(spec: &EnsembleSpec) -> Result<Self, EnsembleError> {
        Self::from_runs(spec.runs()?)
    }

    /// Builds the runs of `specs` (2 ..= 6 of them).
    pub fn from_runs(specs: Vec<RunSpec>) -> Result<Self, EnsembleError> {
        if !(MIN_RUNS..=MAX_RUNS).contains(&specs.len()) {
            return Err(EnsembleError::RunCount { count: specs.len() });
        }
        let runs = specs
            .into_iter()
            .map(build_run)
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { runs })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    /// Never true (an ensemble holds at least [`MIN_RUNS`]).
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// The runs, in order.
    pub fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// Run `index`.
    pub fn run(&self, index: usize) -> Result<&Run, EnsembleError> {
        self.runs.get(index).ok_or(EnsembleError::NoSuchRun {
            index,
            count: self.runs.len(),
        })
    }

    /// Run `index`, mutable.
    pub fn run_mut(&mut self, index: usize) -> Result<&mut Run, EnsembleError> {
        let count = self.runs.len();
        self.runs
            .get_mut(index)
            .ok_or(EnsembleError::NoSuchRun { index, count })
    }

    /// The common time: every run has reached it (the earliest run's time).
    pub fn time(&self) -> f64 {
        self.runs
            .iter()
            .map(|r| r.sim.time())
            .fold(f64::INFINITY, f64::min)
    }

    /// Steps the runs until every one has reached or passed `time`: one step at a time,
    /// always the run furthest behind (the lowest index among equals), so the runs
    /// progress together. Each run takes exactly its own steps, as alone.
    pub fn advance_past(&mut self, time: f64) -> Result<(), EnsembleError> {
        self.advance_past_seeing(time, &mut |_, _| {})
    }

    /// [`Self::advance_past`], showing `after_step` each run (its index and its
    /// simulation) after each of its steps.
    pub fn advance_past_seeing(
        &mut self,
        time: f64,
        after_step: &mut dyn FnMut(usize, &Simulation),
    ) -> Result<(), EnsembleError> {
        while let Some((k, run)) = self
            .runs
            .iter_mut()
            .enumerate()
            .filter(|(_, r)| r.sim.time() < time)
            .min_by(|(_, a), (_, b)| a.sim.time().total_cmp(&b.sim.time()))
        {
            run.sim.step().map_err(|source| EnsembleError::Run {
                label: run.spec.label.clone(),
                source,
            })?;
            after_step(k, &run.sim);
        }
        Ok(())
    }

    /// Sets every run's isothermal temperature (adiabatic: entropy) from here on, as
    /// a single run's live change does.
    pub fn set_temperature(&mut self, temperature: f64) -> Result<(), EnsembleError> {
        self.runs.iter_mut().try_for_each(|r| {
            r.sim
                .set_temperature(temperature)
                .map_err(|source| EnsembleError::Run {
                    label: r.spec.label.clone(),
                    source,
                })
        })
    }

    /// One round of the runs: every run behind the one furthest ahead steps until it
    /// has reached that run's time; when all stand at one time (at the start), every
    /// run takes one step. Each run takes exactly its own steps, as alone (the live
    /// show's explorer publishes one state a round, `app::sim_thread`).
    pub fn step_round(&mut self) -> Result<(), EnsembleError> {
        let lead = self
            .runs
            .iter()
            .map(|r| r.sim.time())
            .fold(f64::NEG_INFINITY, f64::max);
        let target = if lead > self.time() {
            lead
        } else {
            lead.next_up()
        };
        self.advance_past(target)
    }

    /// Replaces run `index` with a new run of `spec` at t = 0 (its initial conditions
    /// built here); the other runs are not touched.
    pub fn restart(&mut self, index: usize, spec: RunSpec) -> Result<(), EnsembleError> {
        let count = self.runs.len();
        if index >= count {
            return Err(EnsembleError::NoSuchRun { index, count });
        }
        self.runs[index] = build_run(spec)?;
        Ok(())
    }

    /// Every run's state at `time` (each inside its run's last step: call
    /// [`Self::advance_past`]`(time)` first), predicted without changing any run.
    pub fn predict(&self, time: f64) -> Result<Vec<OutputState>, EnsembleError> {
        self.runs
            .iter()
            .map(|r| {
                r.sim.predict(time).map_err(|source| EnsembleError::Run {
                    label: r.spec.label.clone(),
                    source,
                })
            })
            .collect()
    }
}

fn build_run(spec: RunSpec) -> Result<Run, EnsembleError> {
    let sim = Simulation::new(&spec.preset).map_err(|source| EnsembleError::Run {
        label: spec.label.clone(),
        source,
    })?;
    Ok(Run { spec, sim })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_deltas_are_checked_before_anything_loads() {
        let spec = |members| EnsembleSpec {
            members,
            ..EnsembleSpec::default()
        };
        assert!(matches!(
            spec(Members::Deltas(vec![0.3])).check(),
            Err(EnsembleError::RunCount { count: 1 })
        ));
        assert!(matches!(
            spec(Members::Deltas(vec![0.1; 7])).check(),
            Err(EnsembleError::RunCount { count: 7 })
        ));
        assert!(matches!(
            spec(Members::Deltas(vec![0.1, 11.0])).check(),
            Err(EnsembleError::Delta { value: 11.0 })
        ));
        assert!(matches!(
            spec(Members::Deltas(vec![0.1, f64::NAN])).check(),
            Err(EnsembleError::Delta { .. })
        ));
        spec(Members::default()).check().unwrap();
        let e = spec(Members::Presets(vec!["two-arms".into(), "no-such".into()]))
            .runs()
            .err()
            .unwrap();
        assert!(e.to_string().contains("no-such"), "{e}");
    }

    #[test]
    fn a_delta_run_is_the_preset_with_the_dispersion_overridden() {
        let sets = vec!["simulation.particles=1000".to_string()];
        let r = RunSpec::at_delta("two-arms", &sets, 0.3).unwrap();
        let alone = Preset::load(
            "two-arms",
            &[
                "simulation.particles=1000".into(),
                "initial.dispersion=0.3".into(),
            ],
        )
        .unwrap();
        assert_eq!(r.preset, alone);
        assert_eq!(r.label, "δ = 0.3");
        assert_eq!(r.delta(), 0.3);
    }
}
