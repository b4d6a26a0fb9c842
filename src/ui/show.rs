//! The show panel of the console (`vplanet show --show`; docs/shows.md
//! "Live"): the cue list with the current key highlighted, Go / Pause, jump to a key,
//! Blackout, the fields held by hand with Release, and authoring (Add key here, key
//! times, recording the camera, Save). The show itself is [`crate::show::LiveShow`]
//! (plain data); its simulation actions go out through the console's own intents.

use egui::{Color32, RichText};

use super::{Console, Intent, View};
use crate::protocol::SimCommand;
use crate::render::DomeSettings;
use crate::show::{Base, LiveShow, LiveTick, NoSuchCue, ScheduledAction, SimAction};

/// A show command the console cannot carry out.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShowCommandError {
    /// No show is loaded (`vplanet show --show` loads one).
    #[error("no show loaded")]
    NoShow,
    /// A jump past the show's last key.
    #[error(transparent)]
    Cue(#[from] NoSuchCue),
    /// A time for a chase of another source (or none).
    #[error("the show does not chase OSC time (vplanet show --show ... --chase osc)")]
    NotChasingOsc,
}

/// The chase in words: the source, its state and rate, and the show clock's offset from
/// the source's time now.
fn chase_line(chase: &crate::show::Chase, clock_s: f64) -> RichText {
    use crate::show::{ChaseState, OnLoss};
    let now = std::time::Instant::now();
    let (state, colour) = match chase.state(now) {
        ChaseState::Waiting => ("waiting for time", Color32::from_rgb(240, 190, 60)),
        ChaseState::Locked => ("locked", Color32::from_rgb(90, 200, 120)),
        ChaseState::Lost(OnLoss::Hold) => ("LOST: holding", Color32::from_rgb(240, 90, 80)),
        ChaseState::Lost(OnLoss::FreeRun) => ("LOST: free-running", Color32::from_rgb(240, 90, 80)),
    };
    let rate = chase
        .rate_hz()
        .map_or("-".to_string(), |r| format!("{r:.1} Hz"));
    let offset = chase
        .time_at(now)
        .map_or("-".to_string(), |t| format!("{:+.3} s", clock_s - t));
    RichText::new(format!(
        "chasing {}: {state}, {rate}, offset {offset} ({} samples)",
        chase.source.name(),
        chase.samples()
    ))
    .color(colour)
}

/// The show panel: the console's side of a live show, which it owns.
pub struct ShowPanel {
    /// The show.
    live: LiveShow,
    /// Go as soon as the simulation shows its first state (`vplanet show --go`).
    go_when_ready: bool,
    /// The last frame's decisions (the caption, the show time shown).
    last: Option<LiveTick>,
    /// Where Save writes (edited in the panel).
    save_path: String,
    /// Recording rate, keys per show second.
    record_rate: f64,
}

/// One line describing what a key sets (for the cue list).
fn key_summary(key: &crate::show::Key) -> String {
    let mut parts: Vec<String> = key
        .numbers
        .iter()
        .map(|(t, v)| format!("{} {v:.3}", t.name()))
        .collect();
    parts.extend(
        key.discrete
            .iter()
            .map(|v| format!("{} {v}", v.field().name())),
    );
    // The explorer first: the line is cut at 60 characters.
    match &key.explore {
        Some(crate::show::ExploreKey::Deltas(d)) => {
            let d: Vec<String> = d.iter().map(f64::to_string).collect();
            parts.insert(0, format!("explore δ {}", d.join(", ")));
        }
        Some(crate::show::ExploreKey::Presets(p)) => {
            parts.insert(0, format!("explore {}", p.join(", ")));
        }
        Some(crate::show::ExploreKey::Off) => parts.insert(0, "one run".into()),
        None => {}
    }
    if let Some(p) = &key.preset {
        parts.push(format!("preset {p}"));
    } else if key.restart {
        parts.push("restart".into());
    }
    if let Some(t) = key.temperature {
        parts.push(format!("T {t}"));
    }
    if let Some(c) = &key.caption {
        parts.push(format!("caption {c:?}"));
    }
    let mut s = parts.join(", ");
    if s.chars().count() > 60 {
        s = s.chars().take(57).collect::<String>() + "…";
    }
    s
}

impl ShowPanel {
    /// The panel of `live`, its base the operator's settings now; with `go`, Go comes
    /// by itself as soon as the first simulation state is shown.
    fn new(mut live: LiveShow, settings: &crate::protocol::ShowSettings, go: bool) -> Self {
        live.set_base(Base {
            settings: settings.dome.clone(),
            time_scale: settings.console.sim_seconds_per_second,
            ..Base::default()
        });
        let save_path = live
            .path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "show.toml".into());
        Self {
            live,
            go_when_ready: go,
            last: None,
            save_path,
            record_rate: 4.0,
        }
    }

    /// Go: the show clock runs and the simulation with it.
    fn go(&mut self) -> Vec<Intent> {
        self.live.go();
        self.go_when_ready = false;
        vec![Intent::SetPaused(false)]
    }

    /// Pause: the show clock stands and the simulation pauses.
    fn pause(&mut self) -> Vec<Intent> {
        self.live.pause();
        self.go_when_ready = false;
        vec![Intent::SetPaused(true)]
    }

    /// Jumps to key `index` (see [`LiveShow::jump`]).
    fn cue(&mut self, index: usize) -> Result<Vec<Intent>, NoSuchCue> {
        Ok(sim_intents(self.live.jump(index)?))
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        let mut intents = Vec::new();
        self.status_ui(ui);
        if let Some((origin, n)) = &view.window.timecode {
            ui.label(
                RichText::new(format!(
                    "{origin}: {} samples, {} malformed, {} other packets, {} dropped",
                    n.samples, n.malformed, n.ignored, n.dropped_full
                ))
                .small()
                .weak(),
            );
            if let Some(e) = &n.last_error {
                ui.label(RichText::new(format!("last refused: {e}")).small().weak());
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Go").clicked() {
                intents.extend(self.go());
            }
            if ui.button("Pause").clicked() {
                intents.extend(self.pause());
            }
            let label = if self.live.blackout {
                RichText::new("Blackout (on)").color(Color32::from_rgb(230, 80, 70))
            } else {
                RichText::new("Blackout")
            };
            if ui.button(label).clicked() {
                self.live.blackout = !self.live.blackout;
            }
        });
        ui.add_space(4.0);
        ui.label(RichText::new("Cues").strong());
        intents.extend(self.cues_ui(ui));
        ui.add_space(4.0);
        self.held_ui(ui);
        ui.add_space(4.0);
        ui.label(RichText::new("Authoring").strong());
        intents.extend(self.authoring_ui(ui, view));
        ui.add_space(8.0);
        intents
    }

    /// Title, playing or standing by, show time.
    fn status_ui(&self, ui: &mut egui::Ui) {
        let live = &self.live;
        ui.heading(match &live.show.file.title {
            Some(t) => format!("Show: {t}"),
            None => "Show".to_string(),
        });
        ui.separator();
        ui.horizontal(|ui| {
            let (text, colour) = if live.clock.playing {
                ("PLAYING", Color32::from_rgb(90, 200, 120))
            } else {
                ("STANDING BY", Color32::from_rgb(120, 170, 240))
            };
            ui.label(RichText::new(text).strong().color(colour));
            ui.monospace(format!(
                "{:7.2} / {:.2} s",
                live.clock.time_s,
                live.show.duration_s()
            ));
            if live.dirty {
                ui.label(
                    RichText::new("edited")
                        .small()
                        .color(Color32::from_rgb(240, 190, 60)),
                );
            }
        });
        if let Some(chase) = &live.chase {
            ui.label(chase_line(chase, live.clock.time_s));
        }
    }

    /// The cue list: the current key highlighted, each key's time (editable) and Jump.
    fn cues_ui(&mut self, ui: &mut egui::Ui) -> Vec<Intent> {
        let current = self.live.current_key();
        let keys = &self.live.show.file.keys;
        let times: Vec<f64> = keys.iter().map(|k| k.t_s).collect();
        let summaries: Vec<String> = keys.iter().map(key_summary).collect();
        let mut moved: Option<(usize, f64)> = None;
        let mut jump: Option<usize> = None;
        egui::ScrollArea::vertical()
            .id_salt("cue list")
            .max_height(220.0)
            .show(ui, |ui| {
                egui::Grid::new("cues")
                    .num_columns(4)
                    .spacing([6.0, 3.0])
                    .show(ui, |ui| {
                        for (i, t) in times.iter().enumerate() {
                            let here = current == Some(i);
                            let label = format!("{}{i}", if here { "▶ " } else { "  " });
                            let text = RichText::new(label).monospace();
                            ui.label(if here {
                                text.strong().color(Color32::from_rgb(240, 190, 60))
                            } else {
                                text
                            });
                            let mut edited = *t;
                            let r = ui.add(
                                egui::DragValue::new(&mut edited)
                                    .speed(0.02)
                                    .range(0.0..=1e6)
                                    .max_decimals(3)
                                    .suffix(" s"),
                            );
                            if r.changed() && edited != *t {
                                moved = Some((i, edited));
                            }
                            if ui.small_button("Jump").clicked() {
                                jump = Some(i);
                            }
                            ui.label(RichText::new(&summaries[i]).small());
                            ui.end_row();
                        }
                    });
            });
        let mut intents = Vec::new();
        if let Some((i, t)) = moved
            && let Err(e) = self.live.set_key_time(i, t)
        {
            intents.push(Intent::Notify(e.to_string()));
        }
        if let Some(i) = jump {
            match self.cue(i) {
                Ok(more) => intents.extend(more),
                Err(e) => intents.push(Intent::Notify(e.to_string())),
            }
        }
        intents
    }

    /// The fields held by hand, each with its Release button.
    fn held_ui(&mut self, ui: &mut egui::Ui) {
        let held: Vec<_> = self.live.held().iter().copied().collect();
        if held.is_empty() {
            ui.label(RichText::new("No field held by hand").small().weak());
            return;
        }
        ui.label(RichText::new("Held by hand").strong());
        ui.horizontal_wrapped(|ui| {
            for f in &held {
                if ui.small_button(format!("Release {}", f.name())).clicked() {
                    self.live.release(*f);
                }
            }
            if ui.button("Release all").clicked() {
                self.live.release_all();
            }
        });
    }

    /// Add key here, the recording rate, Record camera, the save path and Save.
    fn authoring_ui(&mut self, ui: &mut egui::Ui, view: &View) -> Vec<Intent> {
        let mut messages: Vec<String> = Vec::new();
        ui.horizontal(|ui| {
            if ui.button("Add key here").clicked() {
                let i = self.live.add_key_here(&view.settings.dome);
                messages.push(format!("key {i} stored at {:.2} s", self.live.clock.time_s));
            }
            ui.add(
                egui::Slider::new(&mut self.record_rate, 1.0..=10.0)
                    .step_by(1.0)
                    .suffix(" keys/s"),
            );
        });
        ui.horizontal(|ui| {
            if self.live.recording().is_some() {
                if ui
                    .button(RichText::new("Stop recording").color(Color32::from_rgb(230, 80, 70)))
                    .clicked()
                {
                    self.live.stop_recording();
                }
            } else if ui.button("Record camera").clicked()
                && let Err(e) = self.live.start_recording(self.record_rate)
            {
                messages.push(e.to_string());
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.save_path).desired_width(180.0));
            if ui.button("Save").clicked() {
                let path = std::path::PathBuf::from(self.save_path.trim());
                match self.live.save(&path) {
                    Ok(()) => messages.push(format!("show saved to {}", path.display())),
                    Err(e) => messages.push(e.to_string()),
                }
            }
        });
        messages.into_iter().map(Intent::Notify).collect()
    }
}

/// The show's simulation actions as the console's intents: a restart as Restart with
/// the key's preset (which becomes the draft), the explorer as Explore with its runs,
/// a temperature as the live T / S slider.
fn sim_intents(actions: Vec<ScheduledAction>) -> Vec<Intent> {
    let mut intents = Vec::new();
    for e in actions {
        match e.action {
            SimAction::Restart(p) => {
                intents.push(Intent::Draft(Box::new((*p).clone())));
                intents.push(Intent::Restart);
            }
            SimAction::Explore(runs) => intents.push(Intent::Explore(Box::new((*runs).clone()))),
            SimAction::Temperature(v) => intents.push(Intent::Temperature(v)),
        }
    }
    intents
}

impl Console {
    /// Loads a show: standing by at show time 0, its base the operator's settings now;
    /// the simulation is paused until Go (or, with `go`, Go comes by itself as soon as
    /// the first simulation state is shown).
    pub fn load_show(&mut self, live: LiveShow, go: bool) {
        self.show = Some(Box::new(ShowPanel::new(live, &self.view.settings, go)));
        self.set_paused(true);
    }

    /// The live show, if one is loaded.
    pub fn live_show(&self) -> Option<&LiveShow> {
        self.show.as_ref().map(|s| &s.live)
    }

    /// Show time now, seconds (`None` without a show).
    pub fn show_time_s(&self) -> Option<f64> {
        self.live_show().map(|l| l.clock.time_s)
    }

    /// The last frame's show values (its caption is the one to draw on the dome).
    pub fn show_frame(&self) -> Option<&crate::show::ShowFrame> {
        self.show.as_ref()?.last.as_ref().map(|t| &t.frame)
    }

    /// Go: the show clock runs and the simulation with it.
    pub fn show_go(&mut self) -> Result<(), ShowCommandError> {
        let s = self.show.as_mut().ok_or(ShowCommandError::NoShow)?;
        let intents = s.go();
        self.apply_all(intents);
        Ok(())
    }

    /// Pause: the show clock stands and the simulation pauses.
    pub fn show_pause(&mut self) -> Result<(), ShowCommandError> {
        let s = self.show.as_mut().ok_or(ShowCommandError::NoShow)?;
        let intents = s.pause();
        self.apply_all(intents);
        Ok(())
    }

    /// A sample of the chased clock from OSC (`/vplanet/show/time`); refused unless
    /// the show chases OSC time.
    pub fn show_time_sample(
        &mut self,
        time_s: f64,
        at: std::time::Instant,
    ) -> Result<(), ShowCommandError> {
        let s = self.show.as_mut().ok_or(ShowCommandError::NoShow)?;
        let chases_osc = s
            .live
            .chase
            .as_ref()
            .is_some_and(|c| c.source == crate::show::ChaseSource::Osc);
        if !chases_osc {
            return Err(ShowCommandError::NotChasingOsc);
        }
        self.chase_samples(&[(time_s, at)]);
        Ok(())
    }

    /// Samples of the chased clock (time, arrival), in order: each that is a jump back
    /// restarts the run current there, as the cue list's jump does. Without a chase:
    /// nothing.
    pub fn chase_samples(&mut self, samples: &[(f64, std::time::Instant)]) {
        let Some(s) = self.show.as_mut() else {
            return;
        };
        let mut intents = Vec::new();
        for &(t, at) in samples {
            intents.extend(sim_intents(s.live.chase_sample(t, at)));
        }
        self.apply_all(intents);
    }

    /// Jumps to key `index` (see [`LiveShow::jump`]).
    pub fn show_cue(&mut self, index: usize) -> Result<(), ShowCommandError> {
        let s = self.show.as_mut().ok_or(ShowCommandError::NoShow)?;
        let intents = s.cue(index)?;
        self.apply_all(intents);
        Ok(())
    }

    /// One frame of the show (called by the window before the dome is drawn): records
    /// the camera while recording, advances the clock by `wall_s`, writes the show's
    /// values into the settings (except those held by hand), sets the simulation speed
    /// to the time scale and carries out the actions of the keys passed.
    /// `state_shown`: the dome shows a simulation state (for `--go`).
    pub fn advance_show(&mut self, wall_s: f64, state_shown: bool) -> Option<&LiveTick> {
        if self
            .show
            .as_ref()
            .is_some_and(|s| s.go_when_ready && state_shown)
        {
            let _ = self.show_go();
        }
        // A chase that locks is Go; one lost with "hold" is Pause.
        if let Some(go) = self
            .show
            .as_mut()
            .and_then(|s| s.live.chase_transition(std::time::Instant::now()))
        {
            let _ = if go {
                self.show_go()
            } else {
                self.show_pause()
            };
        }
        let s = self.show.as_mut()?;
        let settings = &mut self.view.settings;
        s.live.record(&settings.dome);
        let speed = settings.console.sim_seconds_per_second;
        let tick = s.live.tick(wall_s, &mut settings.dome, speed);
        if let Some(ts) = tick.time_scale
            && ts != speed
        {
            settings.console.sim_seconds_per_second = ts;
            if ts > 0.0 {
                self.control.send(SimCommand::SetSimSecondsPerSecond(ts));
            }
        }
        let intents = sim_intents(tick.events.clone());
        s.last = Some(tick);
        self.apply_all(intents);
        self.show.as_ref()?.last.as_ref()
    }

    /// The settings to save in the settings file: the operator's, where a show is
    /// loaded with the values it writes put back to what they were when it started
    /// (fields held by hand keep the operator's values).
    pub fn settings_to_save(&self) -> crate::protocol::ShowSettings {
        let mut s = self.view.settings.clone();
        if let Some(panel) = &self.show {
            let (dome, speed) = panel
                .live
                .without_show_values(&s.dome, s.console.sim_seconds_per_second);
            s.dome = dome;
            s.console.sim_seconds_per_second = speed;
        }
        s
    }

    /// The dome settings to draw with: the operator's, dimmed by Blackout.
    pub fn dome_to_render(&self) -> DomeSettings {
        let mut d = self.view.settings.dome.clone();
        if let Some(s) = &self.show {
            d.fade *= s.live.blackout_level();
        }
        d
    }
}
