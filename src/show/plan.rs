//! An export's frames computed up front from a show: per frame the dome settings, the
//! simulation time to reach, and the simulation actions (restart, temperature) of the
//! keys passed since the previous frame, each with the simulation time it happens at.
//! The same show, rate and frame count always give the same plan, so an export and a
//! resumed export reach every frame through the same sequence of simulation calls.

use std::path::Path;
use std::sync::Arc;

use super::{Show, ShowError, ShowFrame};
use crate::sim::Preset;
use crate::sim::config::DEFAULT_PRESET;

/// Something the show does to the simulation at a key.
#[derive(Clone, Debug, PartialEq)]
pub enum SimAction {
    /// Start again from this preset's initial conditions at simulation time 0.
    Restart(Arc<Preset>),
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
        let keys = file
            .keys
            .iter()
            .map(|k| {
                k.preset
                    .as_deref()
                    .map(|p| load(p, k.preset_line))
                    .transpose()
            })
            .collect::<Result<_, _>>()?;
        Ok(ShowPresets { initial, keys })
    }

    /// The simulation actions of every key, by time.
    pub fn events(&self, presets: &ShowPresets) -> Vec<ScheduledAction> {
        let mut current = presets.initial.clone();
        let mut out = Vec::new();
        for (key, preset) in self.file.keys.iter().zip(&presets.keys) {
            if let Some(p) = preset {
                current = p.clone();
            }
            if key.restart || preset.is_some() {
                out.push(ScheduledAction {
                    show_time_s: key.t_s,
                    advance_past: None,
                    action: SimAction::Restart(current.clone()),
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

    #[test]
    fn a_bad_key_preset_names_its_line() {
        let text = "[[key]]\nt = 0\n[[key]]\nt = 1\npreset = \"no-such-preset\"\n";
        let show = Show::new(parse(text, "t.toml").unwrap(), Base::default());
        let e = show.load_presets(None, &[]).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:5: preset no-such-preset"), "{e}");
    }
}
