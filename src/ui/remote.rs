//! Remote control of the console (OSC, `vplanet show --osc`, and the web remote,
//! `vplanet show --web`, whose actions are the same commands): each command is carried
//! out by the same console intents as the widgets and keys (pause, restart, presets,
//! live temperature, speed, fades, dome settings, quit), and the listeners' counts are
//! shown in the dome panel. The fade in progress (buttons and `/vplanet/fade`) lives
//! here too.

use egui::RichText;

use super::{Console, Intent, ShowCommandError, View, WindowAction, dome::FADE_PER_S};
use crate::osc::{OscCommand, OscCounts, OscRejection, OscStatus};
use crate::render::settings::ViewAxis;
use crate::web::{Cue, ShowStatus, WebCounts, WebStatus};

/// What the console shows of the OSC listener (handed in with the window state).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OscPanel {
    /// The address bound.
    pub address: String,
    /// The listener's counts.
    pub counts: OscCounts,
    /// Feedback subscribers now.
    pub subscribers: usize,
}

/// What the console shows of the web remote (handed in with the window state).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WebPanel {
    /// The address bound.
    pub address: String,
    /// The page's address, with the token when one is needed.
    pub url: String,
    /// Pages connected now (an open event stream each).
    pub clients: usize,
    /// The server's counts.
    pub counts: WebCounts,
}

/// A fade in progress: towards `level` at `per_s` (fraction of full brightness per
/// second).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fade {
    /// Target brightness, 0 (black) ..= 1 (full).
    pub level: f32,
    /// Rate, brightness per second (> 0).
    pub per_s: f32,
}

impl Fade {
    /// A fade to `level` at the buttons' rate ([`FADE_PER_S`]).
    pub fn buttons(level: f32) -> Self {
        Self {
            level,
            per_s: FADE_PER_S,
        }
    }
}

impl Console {
    /// Fades to `level` (0..=1) over `seconds` (0: at once), as the fade buttons do but
    /// with the duration given.
    pub fn fade_to(&mut self, level: f32, seconds: f32) {
        let f = &mut self.view.settings.dome.fade;
        let distance = (level - *f).abs();
        if seconds <= 0.0 || distance == 0.0 {
            *f = level;
            self.view.fade = None;
        } else {
            self.view.fade = Some(Fade {
                level,
                per_s: distance / seconds,
            });
        }
    }

    /// Advances the fade in progress by `dt_s` seconds. Returns whether one is running.
    pub fn advance_fade(&mut self, dt_s: f32) -> bool {
        let Some(Fade { level, per_s }) = self.view.fade else {
            return false;
        };
        let f = &mut self.view.settings.dome.fade;
        let step = per_s * dt_s;
        *f = if *f < level {
            (*f + step).min(level)
        } else {
            (*f - step).max(level)
        };
        if *f == level {
            self.view.fade = None;
        }
        true
    }

    /// Carries out a remote command (already parsed and range-checked by
    /// [`crate::osc::parse_message`] with the console's ranges) through the console's own
    /// intents. Refuses what this show cannot do: presets and physics while playing
    /// snapshots (as keys 1-4 are), show commands without a show (`vplanet show
    /// --show`), and a cue past the show's last key.
    pub fn apply_remote(&mut self, cmd: OscCommand) -> Result<(), OscRejection> {
        let show_error = |address: &str, e: ShowCommandError| match e {
            ShowCommandError::NoShow => OscRejection::NoShow(address.into()),
            e => OscRejection::OutOfRange {
                address: address.into(),
                reason: e.to_string(),
            },
        };
        let intent = match cmd {
            OscCommand::ShowGo => {
                return self
                    .show_go()
                    .map_err(|e| show_error("/vplanet/show/go", e));
            }
            OscCommand::ShowPause => {
                return self
                    .show_pause()
                    .map_err(|e| show_error("/vplanet/show/pause", e));
            }
            OscCommand::ShowTime(t) => {
                return self
                    .show_time_sample(t, std::time::Instant::now())
                    .map_err(|e| show_error("/vplanet/show/time", e));
            }
            OscCommand::ShowCue(i) => {
                return self
                    .show_cue(i as usize)
                    .map_err(|e| show_error("/vplanet/show/cue", e));
            }
            cmd => self.remote_intents(cmd)?,
        };
        self.apply_all(intent);
        Ok(())
    }

    /// The intents of a command other than the show's; the simulation's parameters are
    /// refused while playing snapshots.
    fn remote_intents(&self, cmd: OscCommand) -> Result<Vec<Intent>, OscRejection> {
        let snapshots_refuse = |address: &str| OscRejection::OutOfRange {
            address: address.into(),
            reason: "playing snapshots: the simulation's parameters do not apply".into(),
        };
        let snapshots = self.view.snapshot_mode;
        Ok(match cmd {
            OscCommand::Pause => vec![Intent::SetPaused(true)],
            OscCommand::Resume => vec![Intent::SetPaused(false)],
            OscCommand::Restart => vec![Intent::Restart],
            OscCommand::Preset(_) if snapshots => return Err(snapshots_refuse("/vplanet/preset")),
            OscCommand::Preset(name) => vec![Intent::LoadPreset(name)],
            OscCommand::Delta(_) if snapshots => return Err(snapshots_refuse("/vplanet/delta")),
            OscCommand::Delta(v) => {
                // As the δ slider: a new dispersion restarts the run.
                let mut draft = self.view.draft.clone();
                draft.initial.dispersion = v;
                vec![Intent::Draft(Box::new(draft)), Intent::Restart]
            }
            OscCommand::Temperature(_) if snapshots => {
                return Err(snapshots_refuse("/vplanet/temperature"));
            }
            // As the T / S slider with "change live": the running model reads it (T, or
            // S for an adiabatic run).
            OscCommand::Temperature(v) => vec![Intent::Temperature(v)],
            OscCommand::Speed(v) => vec![Intent::Speed(f64::from(v))],
            OscCommand::Fade { level, seconds } => vec![Intent::FadeTo { level, seconds }],
            OscCommand::Blackout => vec![Intent::FadeTo {
                level: 0.0,
                seconds: 0.0,
            }],
            OscCommand::Dome(field, v) => vec![Intent::DomeNumber(field, v)],
            OscCommand::Quit => vec![Intent::Window(WindowAction::Quit)],
            OscCommand::FreezeRange(on) => {
                let mut dome = self.view.settings.dome.clone();
                dome.freeze_range = on;
                vec![Intent::Dome(Box::new(dome))]
            }
            OscCommand::View(axis) => {
                let mut dome = self.view.settings.dome.clone();
                dome.view_axis = axis;
                vec![Intent::Dome(Box::new(dome))]
            }
            OscCommand::Panels(visible) => {
                let mut console = self.view.settings.console.clone();
                console.panels_visible = visible;
                vec![Intent::Console(Box::new(console))]
            }
            OscCommand::Compare(_) if snapshots => {
                return Err(snapshots_refuse("/vplanet/compare"));
            }
            OscCommand::Compare(deltas) => {
                let runs = deltas
                    .iter()
                    .map(|&d| crate::sim::ensemble::RunSpec::with_dispersion(&self.view.draft, d))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| OscRejection::OutOfRange {
                        address: "/vplanet/compare".into(),
                        reason: e.to_string(),
                    })?;
                vec![Intent::Explore(Box::new(runs))]
            }
            OscCommand::Explore(_) => {
                return Err(OscRejection::NotInThisMode {
                    address: "/vplanet/explore".into(),
                    reason: "the explorer's commands apply in `vplanet explore` only".into(),
                });
            }
            // Carried out by `apply_remote` through the show panel.
            OscCommand::ShowGo
            | OscCommand::ShowPause
            | OscCommand::ShowCue(_)
            | OscCommand::ShowTime(_) => Vec::new(),
        })
    }
}

impl Console {
    /// The state `/vplanet/status` answers and the feedback sends: `display_time` is
    /// the simulation time on the dome, `fps` the render loop's rate.
    pub fn osc_status(&self, display_time: f64, fps: f32) -> OscStatus {
        let settings = self.settings();
        let live = self.live_show();
        let cue = live.and_then(|l| l.current_key());
        let cue_name = match (live, cue) {
            (Some(l), Some(i)) => key_name(&l.show.file.keys[i], i),
            _ => String::new(),
        };
        let run = self.view.status.running.as_ref();
        OscStatus {
            sim_time: display_time as f32,
            paused: self.paused(),
            // While the explorer runs its runs name what is shown (as `vplanet explore`
            // says them).
            preset: if self.view.status.exploring.is_empty() {
                settings.console.preset.clone()
            } else {
                format!("explore: {}", self.view.status.exploring.join(", ")).replace('\n', " ")
            },
            fade: settings.dome.fade,
            show_time_s: self.show_time_s().map(|t| t as f32),
            cue: cue.and_then(|i| u32::try_from(i).ok()),
            cue_name,
            delta: run.map_or(self.view.draft.initial.dispersion, |p| p.initial.dispersion),
            temperature: run.map_or(self.view.draft.simulation.temperature, |p| {
                p.simulation.temperature
            }),
            fps,
            freeze_range: settings.dome.freeze_range,
            view: match settings.dome.view_axis {
                ViewAxis::Orbit => "orbit",
                ViewAxis::FaceOn => "face-on",
                ViewAxis::EdgeOn => "edge-on",
            }
            .into(),
            commands_applied: 0,
        }
    }
}

/// A show key's name: its caption, else `key N at T s`.
fn key_name(key: &crate::show::Key, i: usize) -> String {
    match key.caption.as_deref() {
        Some(c) if !c.is_empty() => c.to_owned(),
        _ => format!("key {i} at {} s", key.t_s),
    }
}

impl Console {
    /// The state the web remote's status and pages show: the OSC status's fields (as
    /// [`Console::osc_status`]), the speed, the fade in progress, the show's clock and
    /// cues, and the built-in presets. The server fills in its own counts.
    pub fn web_status(&self, display_time: f64, fps: f32) -> WebStatus {
        let o = self.osc_status(display_time, fps);
        let show = self.live_show().map(|l| ShowStatus {
            time_s: l.clock.time_s,
            playing: l.clock.playing,
            cue: o.cue,
            cue_name: o.cue_name.clone(),
            cues: l
                .show
                .file
                .keys
                .iter()
                .enumerate()
                .map(|(i, k)| Cue {
                    index: u32::try_from(i).unwrap_or(u32::MAX),
                    t_s: k.t_s,
                    name: key_name(k, i),
                })
                .collect(),
        });
        WebStatus {
            sim_time: display_time,
            paused: o.paused,
            preset: o.preset,
            delta: o.delta,
            temperature: o.temperature,
            speed: self.settings().console.sim_seconds_per_second,
            fade: o.fade,
            fading_to: self.view.fade.map(|f| f.level),
            view: o.view,
            freeze_range: o.freeze_range,
            fps,
            snapshots: self.view.snapshot_mode,
            show,
            presets: crate::sim::config::builtin()
                .iter()
                .map(|b| b.name.to_owned())
                .collect(),
            ..WebStatus::default()
        }
    }
}

/// The remotes' sections of the dome panel: OSC (with `--osc`) and the web remote
/// (with `--web`).
pub fn remote_ui(view: &View, ui: &mut egui::Ui) {
    osc_ui(view, ui);
    web_ui(view, ui);
}

/// The web remote's section: where it listens, the pages connected and the counts.
fn web_ui(view: &View, ui: &mut egui::Ui) {
    let Some(web) = &view.window.web else {
        return;
    };
    let n = &web.counts;
    counts_section(ui, "Web remote", n.last_error.as_deref(), |row| {
        row("Page", web.url.clone());
        row("Connected", format!("{} page(s)", web.clients));
        row("Requests", n.requests.to_string());
        row(
            "Commands",
            format!("{} applied, {} refused by the show", n.applied, n.refused),
        );
        row("Refused: token", n.unauthorized.to_string());
        row(
            "Refused: input",
            format!(
                "{} malformed, {} out of range, {} too large, {} foreign host",
                n.bad_request, n.out_of_range, n.too_large, n.forbidden_host
            ),
        );
        row("Dropped (full)", n.dropped_full.to_string());
    });
}

/// The OSC section of the dome panel (only with `--osc`).
fn osc_ui(view: &View, ui: &mut egui::Ui) {
    let Some(osc) = &view.window.osc else {
        return;
    };
    let n = &osc.counts;
    counts_section(ui, "OSC", n.last_error.as_deref(), |row| {
        row("Listening on", osc.address.clone());
        row("Commands", n.accepted.to_string());
        row("Status replies", n.status_replies.to_string());
        row(
            "Malformed",
            format!(
                "{} (not OSC {}, address {}, type {}, arguments {}, range {})",
                n.malformed(),
                n.not_osc,
                n.unknown_address,
                n.wrong_type,
                n.arguments,
                n.out_of_range
            ),
        );
        row("No show loaded", n.no_show.to_string());
        row("Dropped (full)", n.dropped_full.to_string());
        row(
            "Feedback to",
            format!(
                "{} subscriber(s) ({} subscribe requests)",
                osc.subscribers, n.subscriptions
            ),
        );
    });
}

/// A remote's section of the dome panel: its title, a grid of name/value rows (filled by
/// `rows`, which gets the row writer) and the last refusal, if any.
fn counts_section(
    ui: &mut egui::Ui,
    title: &str,
    last_error: Option<&str>,
    rows: impl FnOnce(&mut dyn FnMut(&str, String)),
) {
    ui.add_space(6.0);
    ui.label(RichText::new(title).strong());
    egui::Grid::new(title)
        .num_columns(2)
        .spacing([10.0, 4.0])
        .show(ui, |ui| {
            rows(&mut |name: &str, value: String| {
                ui.label(name);
                ui.monospace(value);
                ui.end_row();
            });
        });
    if let Some(e) = last_error {
        ui.label(RichText::new(format!("last refused: {e}")).small().weak());
    }
}
