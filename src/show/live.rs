//! The live show player (`vplanet show --show`; docs/shows.md "Live"): a show
//! clock (show seconds, playing or standing by), the fields the show writes into the
//! operator's settings every frame, the simulation actions fired as the clock passes
//! their keys, jumps to a key, blackout, and the operator's take-over of any field.
//!
//! Plain data: the console (`src/ui/show.rs`) owns a [`LiveShow`], calls
//! [`LiveShow::tick`] once per frame with the settings it holds, and carries out the
//! returned [`ScheduledAction`]s through its own simulation intents.

use std::collections::BTreeSet;
use std::path::PathBuf;

use super::fields::Target;
use super::{Base, ScheduledAction, Show, ShowFrame, ShowPresets, SimAction};
use crate::render::DomeSettings;
use crate::render::settings::{ChoiceValue, DomeChoice, DomeNumber};

/// How fast Blackout fades to black (and back): brightness per second of wall time,
/// so a full blackout takes 0.25 s (fast, but not a cut that flashes the audience).
pub const BLACKOUT_PER_S: f32 = 4.0;

/// A jump to a key the show does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cue {index}: no such key (allowed: 0..={last})")]
pub struct NoSuchCue {
    /// The cue asked for.
    pub index: usize,
    /// The show's last key.
    pub last: usize,
}

/// The show clock: show seconds, advancing with wall time while playing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShowClock {
    /// Show time, seconds.
    pub time_s: f64,
    /// Playing (Go) or standing by (Pause).
    pub playing: bool,
}

impl ShowClock {
    /// Advances by `wall_s` seconds while playing (non-finite or negative steps are
    /// ignored).
    pub fn advance(&mut self, wall_s: f64) {
        if self.playing && wall_s.is_finite() && wall_s > 0.0 {
            self.time_s += wall_s;
        }
    }
}

/// A value the show writes into the operator's settings, which the operator may take
/// over by hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LiveField {
    /// A numeric dome field.
    Dome(DomeNumber),
    /// A discrete dome field.
    Discrete(DomeChoice),
    /// The time scale (the console's simulation speed).
    TimeScale,
}

impl LiveField {
    /// The field's name (as in show files).
    pub fn name(self) -> &'static str {
        match self {
            LiveField::Dome(f) => f.name(),
            LiveField::Discrete(f) => f.name(),
            LiveField::TimeScale => "time_scale",
        }
    }
}

/// A key the clock passed (or jumped to) this frame, for the cue list and the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassedKey {
    /// The key's index.
    pub index: usize,
    /// Its time, show seconds.
    pub key_time_s: f64,
    /// The show time of the frame that applied it (>= `key_time_s`).
    pub show_time_s: f64,
    /// The show time of the frame before (< `key_time_s` unless it was a jump).
    pub previous_show_time_s: f64,
    /// Reached by a jump (Cue) rather than by playing.
    pub jump: bool,
}

/// What one frame of the show decided.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveTick {
    /// The show's values at the frame's show time.
    pub frame: ShowFrame,
    /// Simulation actions to carry out now, in key order.
    pub events: Vec<ScheduledAction>,
    /// Keys passed this frame.
    pub passed: Vec<PassedKey>,
    /// The simulation speed the show asks for (`None`: not keyed, or held by hand).
    pub time_scale: Option<f64>,
}

/// What the show wrote last frame (to see what the operator changed since).
#[derive(Clone, Debug, Default, PartialEq)]
struct Written {
    numbers: Vec<(DomeNumber, f32)>,
    discrete: Vec<ChoiceValue>,
    time_scale: Option<f64>,
}

/// A show being played live.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveShow {
    /// The show (its file is what authoring edits and saving writes).
    pub show: Show,
    /// Its presets, loaded and checked before the window opened.
    pub presets: ShowPresets,
    /// The clock.
    pub clock: ShowClock,
    /// Where Save writes (`None` for a built-in show until a path is chosen).
    pub path: Option<PathBuf>,
    /// Edited since loaded or saved.
    pub dirty: bool,
    /// Blackout is on (the picture fades to black at [`BLACKOUT_PER_S`]).
    pub blackout: bool,
    blackout_level: f32,
    events: Vec<ScheduledAction>,
    next_event: usize,
    next_key: usize,
    previous_time_s: f64,
    driven: Vec<LiveField>,
    held: BTreeSet<LiveField>,
    written: Option<Written>,
    jumped: Option<PassedKey>,
    pub(super) recording: Option<super::author::Recording>,
    /// The external clock the show clock follows, if any (`vplanet show --chase`).
    pub chase: Option<super::chase::Chase>,
    /// The chase's state at the last tick (to see it change).
    chase_state: Option<super::chase::ChaseState>,
}

impl LiveShow {
    /// A show standing by at show time 0 (the first frame applies the keys at 0).
    pub fn new(show: Show, presets: ShowPresets, path: Option<PathBuf>) -> Self {
        let mut s = Self {
            show,
            presets,
            clock: ShowClock::default(),
            path,
            dirty: false,
            blackout: false,
            blackout_level: 1.0,
            events: Vec::new(),
            next_event: 0,
            next_key: 0,
            previous_time_s: f64::NEG_INFINITY,
            driven: Vec::new(),
            held: BTreeSet::new(),
            written: None,
            jumped: None,
            recording: None,
            chase: None,
            chase_state: None,
        };
        s.rebuild();
        s
    }

    /// The base values (the operator's settings when the show starts).
    pub fn set_base(&mut self, base: Base) {
        self.show = Show::new(self.show.file.clone(), base);
        self.rebuild();
    }

    /// Recomputes tracks, events and driven fields after the file changed; the events
    /// already passed stay passed.
    pub(super) fn rebuild(&mut self) {
        self.show = Show::new(self.show.file.clone(), self.show.base.clone());
        self.events = self.show.events(&self.presets);
        let t = self.previous_time_s;
        self.next_event = self.events.partition_point(|e| e.show_time_s <= t);
        self.next_key = self.show.file.keys.partition_point(|k| k.t_s <= t);
        let mut driven = BTreeSet::new();
        for key in &self.show.file.keys {
            for (target, _) in &key.numbers {
                match target {
                    Target::Dome(f) => driven.insert(LiveField::Dome(*f)),
                    Target::TimeScale => driven.insert(LiveField::TimeScale),
                    _ => false,
                };
            }
            for v in &key.discrete {
                driven.insert(LiveField::Discrete(v.field()));
            }
        }
        self.driven = driven.into_iter().collect();
    }

    /// Go: the clock runs.
    pub fn go(&mut self) {
        self.clock.playing = true;
    }

    /// Pause: the clock stands.
    pub fn pause(&mut self) {
        self.clock.playing = false;
    }

    /// The fields the show writes (those its keys set).
    pub fn driven(&self) -> &[LiveField] {
        &self.driven
    }

    /// The fields the operator holds by hand.
    pub fn held(&self) -> &BTreeSet<LiveField> {
        &self.held
    }

    /// Takes `field` over by hand (the show stops writing it until released).
    pub fn hold(&mut self, field: LiveField) {
        self.held.insert(field);
    }

    /// Gives `field` back to the show (written again from the next frame).
    pub fn release(&mut self, field: LiveField) {
        self.held.remove(&field);
    }

    /// Gives every field back to the show.
    pub fn release_all(&mut self) {
        self.held.clear();
    }

    /// The camera recording in progress, if any.
    pub fn recording(&self) -> Option<super::author::Recording> {
        self.recording
    }

    /// The brightness factor of Blackout now: 1 off, 0 fully black.
    pub fn blackout_level(&self) -> f32 {
        self.blackout_level
    }

    /// The index of the current key: the last key at or before the show time.
    pub fn current_key(&self) -> Option<usize> {
        let t = self.clock.time_s;
        self.show
            .file
            .keys
            .partition_point(|k| k.t_s <= t)
            .checked_sub(1)
    }

    /// Jumps to key `index`: the clock is set to its time (playing or not, as it was)
    /// and the simulation restarts with the run that is current at that key (the
    /// preset, or the explorer's runs, of the last restart key at or before it, or the
    /// show's first preset),
    /// with the last temperature of that run up to the key. The simulation does not
    /// fast-forward: it runs from simulation time 0 at the key (docs/shows.md).
    /// Returns the actions to carry out; `Err` for an index past the last key.
    pub fn jump(&mut self, index: usize) -> Result<Vec<ScheduledAction>, NoSuchCue> {
        let keys = &self.show.file.keys;
        let Some(key) = keys.get(index) else {
            return Err(NoSuchCue {
                index,
                last: keys.len().saturating_sub(1),
            });
        };
        let t = key.t_s;
        let upto = self.events.partition_point(|e| e.show_time_s <= t);
        let restart_at = self.events[..upto]
            .iter()
            .rposition(|e| e.action.is_restart());
        let action = match restart_at {
            Some(i) => self.events[i].action.clone(),
            None => SimAction::Restart(self.presets.initial.clone()),
        };
        let mut out = vec![ScheduledAction {
            show_time_s: t,
            advance_past: None,
            action,
        }];
        if let Some(temp) = self.events[restart_at.map_or(0, |i| i + 1)..upto]
            .iter()
            .rev()
            .find(|e| matches!(e.action, SimAction::Temperature(_)))
        {
            out.push(temp.clone());
        }
        self.jumped = Some(PassedKey {
            index,
            key_time_s: t,
            show_time_s: t,
            previous_show_time_s: self.clock.time_s,
            jump: true,
        });
        self.clock.time_s = t;
        self.previous_time_s = t;
        self.next_event = upto;
        self.next_key = index + 1;
        Ok(out)
    }

    /// A sample of the chased clock (`time_s` of the source, arrived `at`): the show
    /// jumps back as its cue list does when the sample is a jump backward (the
    /// actions to carry out are returned); otherwise the next [`Self::tick`] sets the
    /// clock to the source's time. Without a chase: nothing.
    pub fn chase_sample(&mut self, time_s: f64, at: std::time::Instant) -> Vec<ScheduledAction> {
        let Some(chase) = self.chase.as_mut() else {
            return Vec::new();
        };
        match chase.sample(time_s, at) {
            Some(super::chase::SampleEffect::JumpBack) => self.seek(time_s),
            _ => Vec::new(),
        }
    }

    /// Jumps to show time `t` as the cue list jumps to a key: the run current at `t`
    /// restarts (the key at or before `t`, or the first), the clock is set to `t`, and
    /// the actions between that key and `t` come with the next tick.
    fn seek(&mut self, t: f64) -> Vec<ScheduledAction> {
        let index = self
            .show
            .file
            .keys
            .partition_point(|k| k.t_s <= t)
            .saturating_sub(1);
        let actions = self.jump(index).unwrap_or_default();
        self.clock.time_s = t;
        actions
    }

    /// The chase's state now and whether it changed since the last call: a chase that
    /// locks plays the clock (`Some(true)`: Go), one that is lost with
    /// [`super::chase::OnLoss::Hold`] stands it (`Some(false)`: Pause).
    pub fn chase_transition(&mut self, now: std::time::Instant) -> Option<bool> {
        use super::chase::{ChaseState, OnLoss};
        let state = self.chase.as_ref()?.state(now);
        let before = self.chase_state.replace(state);
        if before == Some(state) {
            return None;
        }
        match state {
            ChaseState::Locked => Some(true),
            ChaseState::Lost(OnLoss::Hold) => Some(false),
            ChaseState::Lost(OnLoss::FreeRun) | ChaseState::Waiting => None,
        }
    }

    /// One frame: sees what the operator changed by hand since the last frame (those
    /// fields are held), advances the clock by `wall_s`, collects the actions and keys
    /// passed, and writes the show's values at the new show time into `dome` (the
    /// fields its keys set and the operator does not hold). Blackout's level moves too.
    pub fn tick(&mut self, wall_s: f64, dome: &mut DomeSettings, speed: f64) -> LiveTick {
        self.take_over(dome, speed);
        let before = self.clock.time_s;
        match self.chase.as_ref() {
            // Chasing: the source's time (the clock stands until the first sample).
            Some(chase) => {
                if let Some(t) = chase.time_at(std::time::Instant::now()) {
                    self.clock.time_s = t;
                }
            }
            None => self.clock.advance(wall_s),
        }
        let t = self.clock.time_s;
        let mut events = Vec::new();
        while let Some(e) = self.events.get(self.next_event) {
            if e.show_time_s > t {
                break;
            }
            events.push(e.clone());
            self.next_event += 1;
        }
        let mut passed: Vec<PassedKey> = self.jumped.take().into_iter().collect();
        while let Some(k) = self.show.file.keys.get(self.next_key) {
            if k.t_s > t {
                break;
            }
            passed.push(PassedKey {
                index: self.next_key,
                key_time_s: k.t_s,
                show_time_s: t,
                previous_show_time_s: if self.previous_time_s.is_finite() {
                    self.previous_time_s
                } else {
                    before
                },
                jump: false,
            });
            self.next_key += 1;
        }
        self.previous_time_s = t;

        let frame = self.show.sample(t);
        let mut written = Written::default();
        let mut time_scale = None;
        for &field in &self.driven {
            if self.held.contains(&field) {
                continue;
            }
            match field {
                LiveField::Dome(f) => {
                    let v = f.get(&frame.settings);
                    f.set(dome, v);
                    written.numbers.push((f, v));
                }
                LiveField::Discrete(f) => {
                    let v = f.get(&frame.settings);
                    v.apply(dome);
                    written.discrete.push(v);
                }
                LiveField::TimeScale => {
                    time_scale = Some(frame.time_scale);
                    written.time_scale = Some(frame.time_scale);
                }
            }
        }
        self.written = Some(written);

        let target = if self.blackout { 0.0 } else { 1.0 };
        let step = BLACKOUT_PER_S * wall_s.clamp(0.0, 0.1) as f32;
        self.blackout_level = if self.blackout_level < target {
            (self.blackout_level + step).min(target)
        } else {
            (self.blackout_level - step).max(target)
        };
        LiveTick {
            frame,
            events,
            passed,
            time_scale,
        }
    }

    /// `dome` and `speed` with every field the show writes (and the operator does not
    /// hold) put back to its base value: what the settings file should keep.
    pub fn without_show_values(&self, dome: &DomeSettings, speed: f64) -> (DomeSettings, f64) {
        let base = &self.show.base;
        let mut d = dome.clone();
        let mut speed = speed;
        for &field in &self.driven {
            if self.held.contains(&field) {
                continue;
            }
            match field {
                LiveField::Dome(f) => f.set(&mut d, f.get(&base.settings)),
                LiveField::Discrete(f) => f.get(&base.settings).apply(&mut d),
                LiveField::TimeScale => speed = base.time_scale,
            }
        }
        (d, speed)
    }

    /// Every field whose value differs from what the show wrote last frame was moved
    /// by hand (a slider, a key, a drag, OSC): it is held from now on.
    fn take_over(&mut self, dome: &DomeSettings, speed: f64) {
        let Some(w) = self.written.take() else {
            return;
        };
        for &(f, v) in &w.numbers {
            if f.get(dome) != v {
                self.held.insert(LiveField::Dome(f));
            }
        }
        for &v in &w.discrete {
            if v.field().get(dome) != v {
                self.held.insert(LiveField::Discrete(v.field()));
            }
        }
        if let Some(ts) = w.time_scale
            && speed != ts
        {
            self.held.insert(LiveField::TimeScale);
        }
    }
}

/// A live show of `text` on a small cold collapse (16³, 4096 particles), for the unit
/// tests of this module and of `author.rs`.
#[cfg(test)]
pub(super) fn test_live(text: &str) -> LiveShow {
    let show = Show::new(
        super::parse::parse(text, "t.toml").unwrap(),
        Base::default(),
    );
    let presets = show
        .load_presets(
            Some("cold-collapse"),
            &[
                "simulation.grid=16".into(),
                "simulation.particles=4096".into(),
            ],
        )
        .unwrap();
    LiveShow::new(show, presets, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn live(text: &str) -> LiveShow {
        test_live(text)
    }

    const SHOW: &str = "[[key]]\nt = 0\nfade = 0\ntime_scale = 0.5\nheading_deg = 0\n\
        [[key]]\nt = 1\nfade = 1\ntemperature = 0.2\n\
        [[key]]\nt = 2\nrestart = true\nheading_deg = 90\nview_axis = \"face-on\"\n\
        [[key]]\nt = 3\ntemperature = 0.4\n";

    /// The clock runs only while playing; keys and actions are passed in order, each on
    /// the first frame at or after its time, whatever the frame steps.
    #[test]
    fn keys_fire_on_the_first_frame_at_or_after_their_time() {
        for step in [0.05, 0.3, 0.7] {
            let mut s = live(SHOW);
            let mut dome = DomeSettings::default();
            let first = s.tick(step, &mut dome, 1.0);
            assert_eq!(first.frame.show_time_s, 0.0, "standing by: the clock holds");
            assert_eq!(first.passed.len(), 1, "key 0 at t = 0 applies at once");
            assert_eq!(dome.fade, 0.0);
            assert_eq!(first.time_scale, Some(0.5));
            s.go();
            let mut passed = Vec::new();
            let mut actions = Vec::new();
            while s.clock.time_s < 3.5 {
                let tick = s.tick(step, &mut dome, 0.5);
                for p in &tick.passed {
                    assert!(p.show_time_s >= p.key_time_s, "{p:?}");
                    assert!(p.previous_show_time_s < p.key_time_s, "{p:?}");
                    assert!(p.show_time_s - p.key_time_s < step + 1e-9, "{p:?}");
                    passed.push(p.index);
                }
                actions.extend(
                    tick.events
                        .iter()
                        .map(|e| (e.show_time_s, e.action.clone())),
                );
            }
            assert_eq!(passed, [1, 2, 3], "step {step}");
            assert_eq!(actions.len(), 3, "{actions:?}");
            assert!(matches!(actions[0].1, SimAction::Temperature(t) if t == 0.2));
            assert!(matches!(actions[1].1, SimAction::Restart(_)));
            assert!(matches!(actions[2].1, SimAction::Temperature(t) if t == 0.4));
            assert_eq!(dome.heading_deg, 90.0);
            assert_eq!(dome.view_axis, crate::render::ViewAxis::FaceOn);
        }
    }

    /// A field moved by hand is held (the show stops writing it) until released; the
    /// others keep following the show; a field no key sets is never written.
    #[test]
    fn take_over_holds_until_release() {
        let mut s = live(SHOW);
        let mut dome = DomeSettings {
            gamma: 1.7,
            ..DomeSettings::default()
        };
        s.go();
        s.tick(0.5, &mut dome, 1.0);
        assert_eq!(dome.fade, 0.5, "halfway from 0 (t 0) to 1 (t 1)");
        dome.fade = 0.9; // the operator's slider
        dome.view_axis = crate::render::ViewAxis::EdgeOn;
        let t = s.tick(0.25, &mut dome, 0.3); // and the speed slider
        assert_eq!(dome.fade, 0.9, "held: the show no longer writes it");
        assert!(
            s.held().contains(&LiveField::Dome(DomeNumber::Fade)),
            "{:?}",
            s.held()
        );
        assert!(s.held().contains(&LiveField::TimeScale));
        assert_eq!(t.time_scale, None);
        assert_eq!(dome.gamma, 1.7, "not keyed: left alone");
        s.tick(1.5, &mut dome, 0.3);
        assert_eq!(
            dome.view_axis,
            crate::render::ViewAxis::EdgeOn,
            "switched by hand before the key: held through it"
        );
        assert_eq!(dome.heading_deg, 90.0, "other fields follow the show");
        s.release(LiveField::Dome(DomeNumber::Fade));
        s.tick(0.1, &mut dome, 0.3);
        assert_eq!(dome.fade, 1.0, "released: the show's value again");
        assert!(!s.held().contains(&LiveField::Dome(DomeNumber::Fade)));
        s.release_all();
        let t = s.tick(0.1, &mut dome, 0.3);
        assert_eq!(dome.view_axis, crate::render::ViewAxis::FaceOn);
        assert_eq!(t.time_scale, Some(0.5));
    }

    /// A jump sets the clock to the key's time and restarts the run current there with
    /// its last temperature; the keys after it fire again from there.
    #[test]
    fn a_jump_restarts_the_run_of_its_key() {
        let mut s = live(SHOW);
        let mut dome = DomeSettings::default();
        s.tick(0.0, &mut dome, 1.0);
        let actions = s.jump(3).unwrap();
        assert_eq!(s.clock.time_s, 3.0);
        assert_eq!(actions.len(), 2);
        assert!(
            matches!(&actions[0].action, SimAction::Restart(p) if p.source_name.contains("cold-collapse"))
        );
        assert!(matches!(actions[1].action, SimAction::Temperature(t) if t == 0.4));
        let t = s.tick(0.0, &mut dome, 1.0);
        assert!(
            t.events.is_empty(),
            "the jump's actions were returned by jump"
        );
        assert_eq!(t.passed.len(), 1);
        assert!(t.passed[0].jump && t.passed[0].index == 3);
        assert_eq!(s.current_key(), Some(3));
        // Back to key 1: the first run (no restart before it), temperature 0.2.
        let actions = s.jump(1).unwrap();
        assert_eq!(actions.len(), 2);
        assert!(matches!(actions[1].action, SimAction::Temperature(t) if t == 0.2));
        s.go();
        let mut fired = Vec::new();
        for _ in 0..30 {
            fired.extend(s.tick(0.1, &mut dome, 0.5).events);
        }
        assert_eq!(
            fired.len(),
            2,
            "the restart at 2 and temperature at 3 again"
        );
        assert!(
            s.jump(4)
                .unwrap_err()
                .to_string()
                .contains("allowed: 0..=3")
        );
    }

    /// What is saved: the show's values put back to the base, held fields kept.
    #[test]
    fn the_settings_to_save_are_the_operators() {
        let mut s = live(SHOW);
        let base = DomeSettings {
            heading_deg: 12.0,
            ..DomeSettings::default()
        };
        s.set_base(Base {
            settings: base.clone(),
            time_scale: 0.8,
            ..Base::default()
        });
        let mut dome = base.clone();
        s.go();
        s.tick(2.5, &mut dome, 0.8);
        assert_eq!(dome.heading_deg, 90.0);
        dome.fade = 0.3; // by hand
        dome.gamma = 2.0; // not keyed
        s.tick(0.1, &mut dome, 0.5);
        let (saved, speed) = s.without_show_values(&dome, 0.5);
        assert_eq!(saved.heading_deg, 12.0, "the show's heading is not saved");
        assert_eq!(saved.view_axis, base.view_axis);
        assert_eq!(speed, 0.8, "nor its time scale");
        assert_eq!(saved.fade, 0.3, "held by hand: the operator's");
        assert_eq!(saved.gamma, 2.0, "never keyed: the operator's");
    }

    /// Blackout fades to black at its rate and back when toggled off.
    #[test]
    fn blackout_fades_fast_and_toggles() {
        let mut s = live(SHOW);
        let mut dome = DomeSettings::default();
        s.blackout = true;
        s.tick(0.1, &mut dome, 1.0);
        assert!((s.blackout_level() - 0.6).abs() < 1e-6);
        s.tick(0.1, &mut dome, 1.0);
        s.tick(0.1, &mut dome, 1.0);
        assert_eq!(s.blackout_level(), 0.0);
        s.blackout = false;
        s.tick(0.1, &mut dome, 1.0);
        assert!((s.blackout_level() - 0.4).abs() < 1e-6);
    }
}
