//! The show panel of the console (`vplanet show --show`; docs/shows.md
//! "Live"): the cue list with the current key highlighted, Go / Pause, jump to a key,
//! Blackout, the fields held by hand with Release, and authoring (Add key here, key
//! times, recording the camera, Save). The show itself is [`crate::show::LiveShow`]
//! (plain data); its simulation actions go out through the console's own intents.

use egui::{Color32, RichText};

use super::Console;
use crate::protocol::SimCommand;
use crate::render::DomeSettings;
use crate::show::{Base, LiveShow, LiveTick, SimAction, SimEvent};

/// The console's side of a live show.
pub struct ShowPanel {
    /// The show.
    pub live: LiveShow,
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

impl Console {
    /// Loads a show: standing by at show time 0, its base the operator's settings now;
    /// the simulation is paused until Go (or, with `go`, Go comes by itself as soon as
    /// the first simulation state is shown).
    pub fn load_show(&mut self, mut live: LiveShow, go: bool) {
        live.set_base(Base {
            settings: self.settings.dome.clone(),
            time_scale: self.settings.console.sim_seconds_per_second,
            ..Base::default()
        });
        let save_path = live
            .path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "show.toml".into());
        self.show = Some(Box::new(ShowPanel {
            live,
            go_when_ready: go,
            last: None,
            save_path,
            record_rate: 4.0,
        }));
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
    pub fn show_go(&mut self) -> Result<(), String> {
        let s = self.show.as_mut().ok_or("no show loaded")?;
        s.live.go();
        s.go_when_ready = false;
        self.set_paused(false);
        Ok(())
    }

    /// Pause: the show clock stands and the simulation pauses.
    pub fn show_pause(&mut self) -> Result<(), String> {
        let s = self.show.as_mut().ok_or("no show loaded")?;
        s.live.pause();
        s.go_when_ready = false;
        self.set_paused(true);
        Ok(())
    }

    /// Jumps to key `index` (see [`LiveShow::jump`]).
    pub fn show_cue(&mut self, index: usize) -> Result<(), String> {
        let s = self.show.as_mut().ok_or("no show loaded")?;
        let actions = s.live.jump(index)?;
        self.carry_out(actions);
        Ok(())
    }

    /// Carries out the show's simulation actions through the console's intents: a
    /// restart as Restart with the key's preset (which becomes the draft), a
    /// temperature as the live T / S slider.
    fn carry_out(&mut self, actions: Vec<SimEvent>) {
        for e in actions {
            match e.action {
                SimAction::Restart(p) => {
                    self.draft = (*p).clone();
                    self.restart();
                }
                SimAction::Temperature(v) => {
                    match self.draft.simulation.model {
                        crate::sim::Model::Adiabatic => self.draft.simulation.entropy = v,
                        _ => self.draft.simulation.temperature = v,
                    }
                    self.control.send(SimCommand::SetTemperature(v));
                }
            }
        }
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
        let s = self.show.as_mut()?;
        s.live.record(&self.settings.dome);
        let speed = self.settings.console.sim_seconds_per_second;
        let tick = s.live.tick(wall_s, &mut self.settings.dome, speed);
        if let Some(ts) = tick.time_scale
            && ts != speed
        {
            self.settings.console.sim_seconds_per_second = ts;
            if ts > 0.0 {
                self.control.send(SimCommand::SetSimSecondsPerSecond(ts));
            }
        }
        let actions = tick.events.clone();
        self.carry_out(actions);
        let s = self.show.as_mut()?;
        s.last = Some(tick);
        s.last.as_ref()
    }

    /// The settings to save in the settings file: the operator's, where a show is
    /// loaded with the values it writes put back to what they were when it started
    /// (fields held by hand keep the operator's values).
    pub fn settings_to_save(&self) -> crate::protocol::ShowSettings {
        let mut s = self.settings.clone();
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
        let mut d = self.settings.dome.clone();
        if let Some(s) = &self.show {
            d.fade *= s.live.blackout_level();
        }
        d
    }
}

/// Draws the show panel (only with a show loaded).
pub fn show_ui(c: &mut Console, ui: &mut egui::Ui) {
    let Some(panel) = c.show.as_mut() else {
        return;
    };
    let mut messages: Vec<String> = Vec::new();
    let mut intent: Option<Intent> = None;
    let live = &mut panel.live;
    let file = &live.show.file;
    ui.heading(match &file.title {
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
    ui.horizontal(|ui| {
        if ui.button("Go").clicked() {
            intent = Some(Intent::Go);
        }
        if ui.button("Pause").clicked() {
            intent = Some(Intent::Pause);
        }
        let label = if live.blackout {
            RichText::new("Blackout (on)").color(Color32::from_rgb(230, 80, 70))
        } else {
            RichText::new("Blackout")
        };
        if ui.button(label).clicked() {
            live.blackout = !live.blackout;
        }
    });

    ui.add_space(4.0);
    ui.label(RichText::new("Cues").strong());
    let current = live.current_key();
    let times: Vec<f64> = file.keys.iter().map(|k| k.t_s).collect();
    let summaries: Vec<String> = file.keys.iter().map(key_summary).collect();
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
                            intent = Some(Intent::KeyTime(i, edited));
                        }
                        if ui.small_button("Jump").clicked() {
                            intent = Some(Intent::Cue(i));
                        }
                        ui.label(RichText::new(&summaries[i]).small());
                        ui.end_row();
                    }
                });
        });

    ui.add_space(4.0);
    let held: Vec<_> = live.held().iter().copied().collect();
    if held.is_empty() {
        ui.label(RichText::new("No field held by hand").small().weak());
    } else {
        ui.label(RichText::new("Held by hand").strong());
        ui.horizontal_wrapped(|ui| {
            for f in &held {
                if ui.small_button(format!("Release {}", f.name())).clicked() {
                    live.release(*f);
                }
            }
            if ui.button("Release all").clicked() {
                live.release_all();
            }
        });
    }

    ui.add_space(4.0);
    ui.label(RichText::new("Authoring").strong());
    ui.horizontal(|ui| {
        if ui.button("Add key here").clicked() {
            intent = Some(Intent::AddKey);
        }
        ui.add(
            egui::Slider::new(&mut panel.record_rate, 1.0..=10.0)
                .step_by(1.0)
                .suffix(" keys/s"),
        );
    });
    ui.horizontal(|ui| {
        if panel.live.recording().is_some() {
            if ui
                .button(RichText::new("Stop recording").color(Color32::from_rgb(230, 80, 70)))
                .clicked()
            {
                panel.live.stop_recording();
            }
        } else if ui.button("Record camera").clicked()
            && let Err(e) = panel.live.start_recording(panel.record_rate)
        {
            messages.push(e.to_string());
        }
    });
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut panel.save_path).desired_width(180.0));
        if ui.button("Save").clicked() {
            let path = std::path::PathBuf::from(panel.save_path.trim());
            match panel.live.save(&path) {
                Ok(()) => messages.push(format!("show saved to {}", path.display())),
                Err(e) => messages.push(e.to_string()),
            }
        }
    });
    ui.add_space(8.0);

    match intent {
        Some(Intent::Go) => {
            let _ = c.show_go();
        }
        Some(Intent::Pause) => {
            let _ = c.show_pause();
        }
        Some(Intent::Cue(i)) => {
            if let Err(e) = c.show_cue(i) {
                messages.push(e);
            }
        }
        Some(Intent::KeyTime(i, t)) => {
            if let Some(s) = c.show.as_mut()
                && let Err(e) = s.live.set_key_time(i, t)
            {
                messages.push(e.to_string());
            }
        }
        Some(Intent::AddKey) => {
            let dome = c.settings.dome.clone();
            if let Some(s) = c.show.as_mut() {
                let i = s.live.add_key_here(&dome);
                messages.push(format!("key {i} stored at {:.2} s", s.live.clock.time_s));
            }
        }
        None => {}
    }
    for m in messages {
        c.notify(m);
    }
}

/// What a click in the panel asks for (carried out after drawing).
enum Intent {
    Go,
    Pause,
    Cue(usize),
    KeyTime(usize, f64),
    AddKey,
}
