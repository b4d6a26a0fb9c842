//! An export's frames computed up front from a show: per frame the dome settings, the
//! simulation time to reach, and the simulation actions (restart, temperature) of the
//! keys passed since the previous frame, each with the simulation time it happens at.
//! The same show, rate and frame count always give the same plan, so an export and a
//! resumed export reach every frame through the same sequence of simulation calls.

use std::path::Path;
use std::sync::Arc;

use super::parse::ExploreKey;
use super::{Show, ShowError, ShowFrame};
use crate::sim::Preset;
use crate::sim::config::DEFAULT_PRESET;
use crate::sim::ensemble::RunSpec;

/// Something the show does to the simulation at a key.
#[derive(Clone, Debug, PartialEq)]
pub enum SimAction {
    /// Start again from this preset's initial conditions at simulation time 0.
    Restart(Arc<Preset>),
    /// Start the δ explorer at simulation time 0: these runs side by side, each
    /// exactly its preset's single run (`sim::ensemble`).
    Explore(Arc<Vec<RunSpec>>),
    /// Set the isothermal temperature (adiabatic: the entropy) from here on.
    Temperature(f64),
}

/// A simulation action at a key's time.
#[derive(Clone, Debug, PartialEq)]
pub struct ScheduledAction {
    /// The key's show time, seconds.
    pub show_time_s: f64,
    /// Reach or pass this simulation time first, on the run's own steps: a
    /// temperature change happens after the step that reaches its key's simulation
    /// time; `None` for a restart.
    pub advance_past: Option<f64>,
    /// What happens.
    pub action: SimAction,
}

/// One frame of a show export.
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// Frame index, 0-based.
    pub index: u64,
    /// The show's values at the frame's show time `index / fps`.
    pub frame: ShowFrame,
    /// Actions of the keys in (previous frame's time, this frame's time], in key order,
    /// applied before the simulation is advanced to `frame.sim_time`.
    pub events: Vec<ScheduledAction>,
}

/// The presets a show uses, loaded (and validated) before any work.
#[derive(Clone, Debug, PartialEq)]
pub struct ShowPresets {
    /// The preset the show starts with.
    pub initial: Arc<Preset>,
    /// Per key (same index as [`super::ShowFile::keys`]): the preset of its `preset`.
    pub keys: Vec<Option<Arc<Preset>>>,
    /// Per key: the runs of its `explore` (δ values of the preset current there, or
    /// presets), loaded and checked.
    pub explores: Vec<Option<Arc<Vec<RunSpec>>>>,
}

impl SimAction {
    /// Whether the action starts the simulation again at time 0 (a restart, or the
    /// explorer).
    pub fn is_restart(&self) -> bool {
        matches!(self, SimAction::Restart(_) | SimAction::Explore(_))
    }
}

impl Show {
    /// Loads every preset of the show: the starting one (`preset_override`, e.g.
    /// `--preset`, over the file's `preset`, over the default) and each key's, all with
    /// the file's `set` followed by `extra_sets` (`--set`, `--particles`: later wins).
    /// A relative preset path is looked up next to the show file first.
    pub fn load_presets(
        &self,
        preset_override: Option<&str>,
        extra_sets: &[String],
    ) -> Result<ShowPresets, ShowError> {
        let file = &self.file;
        let mut sets = file.sets.clone();
        sets.extend_from_slice(extra_sets);
        let load = |name: &str, line: usize| -> Result<Arc<Preset>, ShowError> {
            let local = file
                .dir
                .as_deref()
                .map(|d| d.join(name))
                .filter(|p| Path::new(name).is_relative() && p.is_file());
            let path = local.map_or_else(|| name.to_string(), |p| p.display().to_string());
            Preset::load(&path, &sets)
                .map(Arc::new)
                .map_err(|source| ShowError::Preset {
                    file: file.source_name.clone(),
                    line,
                    name: name.to_string(),
                    source: Box::new(source),
                })
        };
        let initial = match (preset_override, &file.preset) {
            (None, Some(p)) => load(p, file.preset_line)?,
            (given, _) => {
                let name = given.unwrap_or(DEFAULT_PRESET);
                Preset::load(name, &sets).map(Arc::new).map_err(|source| {
                    ShowError::StartPreset {
                        name: name.to_string(),
                        source: Box::new(source),
                    }
                })?
            }
        };
        let keys: Vec<Option<Arc<Preset>>> = file
            .keys
            .iter()
            .map(|k| {
                k.preset
                    .as_deref()
                    .map(|p| load(p, k.preset_line))
                    .transpose()
            })
            .collect::<Result<_, _>>()?;
        let mut current = initial.clone();
        let mut explores = Vec::with_capacity(keys.len());
        for (k, preset) in file.keys.iter().zip(&keys) {
            if let Some(p) = preset {
                current = p.clone();
            }
            let refuse = |source: crate::sim::ensemble::EnsembleError| ShowError::Field {
                file: file.source_name.clone(),
                line: k.explore_line,
                field: "explore".into(),
                value: source.to_string(),
                reason: "the run cannot be built",
                allowed: "δ 0 ..= 10 of a preset that loads".into(),
            };
            let runs = match &k.explore {
                Some(ExploreKey::Deltas(d)) => Some(
                    d.iter()
                        .map(|&v| RunSpec::with_dispersion(&current, v).map_err(refuse))
                        .collect::<Result<Vec<_>, _>>()?,
                ),
                Some(ExploreKey::Presets(names)) => Some(
                    names
                        .iter()
                        .map(|n| {
                            load(n, k.explore_line).map(|p| RunSpec::labelled(n, (*p).clone()))
                        })
                        .collect::<Result<Vec<_>, _>>()?,
                ),
                Some(ExploreKey::Off) | None => None,
            };
            explores.push(runs.map(Arc::new));
        }
        Ok(ShowPresets {
            initial,
            keys,
            explores,
        })
    }

    /// The simulation actions of every key, by time. A key's `preset` starts one run
    /// of it; `explore` the explorer (or, `false`, one run of the current preset); and
    /// `restart = true` starts again whichever of the two is running.
    pub fn events(&self, presets: &ShowPresets) -> Vec<ScheduledAction> {
        let mut current = presets.initial.clone();
        let mut exploring: Option<Arc<Vec<RunSpec>>> = None;
        let mut out = Vec::new();
        for ((key, preset), runs) in self
            .file
            .keys
            .iter()
            .zip(&presets.keys)
            .zip(&presets.explores)
        {
            if let Some(p) = preset {
                current = p.clone();
                exploring = None;
            }
            match (&key.explore, runs) {
                (Some(ExploreKey::Off), _) => exploring = None,
                (Some(_), Some(runs)) => exploring = Some(runs.clone()),
                _ => {}
            }
            if key.restarts() {
                out.push(ScheduledAction {
                    show_time_s: key.t_s,
                    advance_past: None,
                    action: match &exploring {
                        Some(runs) => SimAction::Explore(runs.clone()),
                        None => SimAction::Restart(current.clone()),
                    },
                });
            }
            if let Some(t) = key.temperature {
                out.push(ScheduledAction {
                    show_time_s: key.t_s,
                    advance_past: Some(self.sim_time(key.t_s)),
                    action: SimAction::Temperature(t),
                });
            }
        }
        out
    }

    /// The show time of frame `index` at `fps`: `index / fps`.
    pub fn frame_time_s(index: u64, fps: f64) -> f64 {
        index as f64 / fps
    }

    /// The plan of frames `0..frames` at `fps`. Actions of keys after the last frame
    /// are dropped.
    pub fn plan(&self, presets: &ShowPresets, fps: f64, frames: u64) -> Vec<FramePlan> {
        let events = self.events(presets);
        let mut next = 0;
        (0..frames)
            .map(|index| {
                let t = Self::frame_time_s(index, fps);
                let begin = next;
                while next < events.len() && events[next].show_time_s <= t {
                    next += 1;
                }
                FramePlan {
                    index,
                    frame: self.sample(t),
                    events: events[begin..next].to_vec(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Base, parse::parse};
    use super::*;

    /// Restarts and temperature changes land on the first frame at or after their key,
    /// with the simulation time they happen at; frame simulation times restart at 0.
    #[test]
    fn actions_land_on_their_frames() {
        let text = "set = [\"simulation.grid=16\", \"simulation.particles=4096\"]\n\
            preset = \"cold-collapse\"\n\
            [[key]]\nt = 0\ntime_scale = 0.5\n\
            [[key]]\nt = 1.1\ntemperature = 0.2\n\
            [[key]]\nt = 2\npreset = \"sound-wave\"\n\
            [[key]]\nt = 3\nrestart = true\ntemperature = 0.3\n";
        let show = Show::new(parse(text, "t.toml").unwrap(), Base::default());
        let presets = show.load_presets(None, &[]).unwrap();
        assert_eq!(presets.initial.simulation.particles, 4096);
        let plan = show.plan(&presets, 2.0, 8);
        assert!(plan[0].events.is_empty());
        assert_eq!(plan[3].events.len(), 1, "t = 1.1 falls in (1.0, 1.5]");
        assert_eq!(plan[3].events[0].advance_past, Some(0.55));
        assert!(matches!(
            &plan[4].events[0].action,
            SimAction::Restart(p) if p.source_name.contains("sound-wave")
        ));
        assert_eq!(plan[4].frame.sim_time, 0.0);
        assert_eq!(plan[5].frame.sim_time, 0.25);
        let at3 = &plan[6].events;
        assert_eq!(at3.len(), 2);
        assert!(
            matches!(&at3[0].action, SimAction::Restart(p) if p.source_name.contains("sound-wave")),
            "restart = true keeps the current preset"
        );
        assert_eq!(
            at3[1].advance_past,
            Some(0.0),
            "temperature after the restart"
        );
        assert_eq!(plan[7].frame.run, 2, "two restarts (t = 2 and 3)");
    }

    /// `--preset` wins over the file's `preset`; `--set` after the file's `set`, so
    /// the command line wins there too; key presets get the same overrides.
    #[test]
    fn command_line_overrides_the_file() {
        let text = "preset = \"cold-collapse\"\nset = [\"simulation.grid=16\", \"simulation.particles=4096\"]\n\
                    [[key]]\nt = 0\n[[key]]\nt = 1\npreset = \"cold-collapse\"\n";
        let show = Show::new(parse(text, "t.toml").unwrap(), Base::default());
        let own = show.load_presets(None, &[]).unwrap();
        assert!(own.initial.source_name.contains("cold-collapse"));
        assert_eq!(own.initial.grid_cells(), [16; 3]);
        let cli = ["simulation.grid=32".to_string()];
        let over = show.load_presets(Some("two-arms"), &cli).unwrap();
        assert!(over.initial.source_name.contains("two-arms"));
        assert_eq!(over.initial.grid_cells(), [32; 3]);
        let key = over.keys[1].as_ref().unwrap();
        assert!(
            key.source_name.contains("cold-collapse"),
            "a key's preset stays"
        );
        assert_eq!(key.grid_cells(), [32; 3]);
        assert_eq!(key.simulation.particles, 4096);
    }

    /// `explore` starts the explorer with the current preset at each δ (each run the
    /// preset's single run at that δ); `restart = true` starts the explorer again;
    /// a `preset` or `explore = false` goes back to one run. Each resets the
    /// simulation time.
    #[test]
    fn explore_keys_start_the_explorer_and_restart_it() {
        let text = "preset = \"two-arms\"\nset = [\"simulation.grid=16\", \"simulation.particles=4096\"]\n\
            [[key]]\nt = 0\n\
            [[key]]\nt = 1\nexplore = [0.1, 0.8]\n\
            [[key]]\nt = 2\nrestart = true\n\
            [[key]]\nt = 3\nexplore = false\n\
            [[key]]\nt = 4\nexplore = [\"cold-collapse\", \"two-arms\"]\ntemperature = 0.2\n\
            [[key]]\nt = 5\npreset = \"cold-collapse\"\n";
        let show = Show::new(parse(text, "t.toml").unwrap(), Base::default());
        let presets = show.load_presets(None, &[]).unwrap();
        let events = show.events(&presets);
        let kinds: Vec<(f64, String)> = events
            .iter()
            .map(|e| {
                let what = match &e.action {
                    SimAction::Restart(p) => format!("run {}", p.source_name),
                    SimAction::Explore(runs) => format!(
                        "explore {}",
                        runs.iter()
                            .map(|r| r.label.replace('\n', " "))
                            .collect::<Vec<_>>()
                            .join(" | ")
                    ),
                    SimAction::Temperature(t) => format!("T {t}"),
                };
                (e.show_time_s, what)
            })
            .collect();
        let at = |t: f64| -> Vec<&str> {
            kinds
                .iter()
                .filter(|(s, _)| *s == t)
                .map(|(_, w)| w.as_str())
                .collect()
        };
        assert_eq!(at(1.0), ["explore δ = 0.1 | δ = 0.8"], "{kinds:?}");
        assert_eq!(at(2.0), ["explore δ = 0.1 | δ = 0.8"], "restart = true");
        assert!(at(3.0)[0].starts_with("run ") && at(3.0)[0].contains("two-arms"));
        assert_eq!(
            at(4.0),
            ["explore δ = 0 cold-collapse | δ = 0.5 two-arms", "T 0.2"]
        );
        assert!(at(5.0)[0].contains("cold-collapse"), "{kinds:?}");
        // Each δ run is the preset's single run at that δ, with the show's overrides.
        let SimAction::Explore(runs) = &events[0].action else {
            panic!("{kinds:?}")
        };
        let single = Preset::load(
            "two-arms",
            &[
                "simulation.grid=16".into(),
                "simulation.particles=4096".into(),
                "initial.dispersion=0.8".into(),
            ],
        )
        .unwrap();
        assert_eq!(runs[1].preset.initial, single.initial);
        assert_eq!(runs[1].preset.simulation, single.simulation);
        for t in [1.0, 2.0, 3.0, 4.0, 5.0] {
            assert_eq!(show.sim_time(t), 0.0, "t = {t} starts again");
        }
        // A bad preset of `explore` names its line.
        let bad = "[[key]]\nt = 0\nexplore = [\"two-arms\", \"no-such\"]\n";
        let show = Show::new(parse(bad, "b.toml").unwrap(), Base::default());
        let e = show.load_presets(None, &[]).unwrap_err().to_string();
        assert!(e.starts_with("b.toml:3: preset no-such"), "{e}");
    }

    #[test]
    fn a_bad_key_preset_names_its_line() {
        let text = "[[key]]\nt = 0\n[[key]]\nt = 1\npreset = \"no-such-preset\"\n";
        let show = Show::new(parse(text, "t.toml").unwrap(), Base::default());
        let e = show.load_presets(None, &[]).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:5: preset no-such-preset"), "{e}");
    }
}
