//! What the console's panels, its keys, OSC and a live show ask for ([`Intent`]), and
//! the one place that carries intents out ([`Console::apply`]): commands to the
//! simulation through [`crate::protocol::SimControl`], changes of the console's settings
//! and draft, and [`WindowAction`]s for the window layer. A panel never changes the
//! console's state itself; it returns the intents it raises.

use super::{Console, Fade, KeyAction, WindowAction};
use crate::protocol::{ConsoleSettings, SimCommand};
use crate::render::DomeSettings;
use crate::render::settings::DomeNumber;
use crate::sim::Preset;
use crate::sim::ensemble::RunSpec;

/// One thing the operator (by widget, key, OSC or a show's key) asks of the console.
#[derive(Clone, Debug, PartialEq)]
pub enum Intent {
    /// The parameters of the next run, as a widget left them.
    Draft(Box<Preset>),
    /// A new run from the draft's initial conditions.
    Restart,
    /// The explorer in place of the run: these runs side by side on the dome (a
    /// show's `explore` key, or the panel's Compare δ), until the next restart.
    Explore(Box<Vec<RunSpec>>),
    /// A preset (built-in name or path) becomes the draft, and the run restarts.
    LoadPreset(String),
    /// Pause (`true`) or resume.
    SetPaused(bool),
    /// Pause if running, resume if paused.
    TogglePause,
    /// One step (one snapshot while playing snapshots), while paused.
    Step,
    /// The running model's temperature T (or entropy S of an adiabatic run), applied
    /// live; the draft keeps it for the next run.
    Temperature(f64),
    /// Simulation time per real second.
    Speed(f64),
    /// The dome settings, as the dome panel's widgets left them.
    Dome(Box<DomeSettings>),
    /// One numeric dome setting (OSC): a value for `fade` stops a fade in progress.
    DomeNumber(DomeNumber, f32),
    /// The console's own persistent choices (the export panel's fields).
    Console(Box<ConsoleSettings>),
    /// Start a fade (`None`: stop the one in progress).
    Fade(Option<Fade>),
    /// Fade to `level` over `seconds` (0: at once).
    FadeTo {
        /// Target brightness, 0..=1.
        level: f32,
        /// Duration, seconds.
        seconds: f32,
    },
    /// A command of the show's keyboard (console keys, dome window, drag, scroll).
    Key(KeyAction),
    /// A request to the window layer.
    Window(WindowAction),
    /// A message for the operator.
    Notify(String),
    /// The operator dismissed the messages.
    DismissMessages,
}

impl Console {
    /// Carries out `intents` in order.
    pub fn apply_all(&mut self, intents: impl IntoIterator<Item = Intent>) {
        for i in intents {
            self.apply(i);
        }
    }

    /// Carries out one intent.
    pub fn apply(&mut self, intent: Intent) {
        match intent {
            Intent::Draft(p) => self.view.draft = *p,
            Intent::Restart => self.restart(),
            Intent::Explore(runs) => self.explore(*runs),
            Intent::LoadPreset(name) => self.load_preset(&name),
            Intent::SetPaused(p) => self.set_paused(p),
            Intent::TogglePause => self.set_paused(!self.view.paused),
            Intent::Step => self.control.send(SimCommand::Step),
            Intent::Temperature(v) => {
                let s = &mut self.view.draft.simulation;
                match s.model {
                    crate::sim::Model::Adiabatic => s.entropy = v,
                    _ => s.temperature = v,
                }
                self.control.send(SimCommand::SetTemperature(v));
            }
            Intent::Speed(v) => {
                self.view.settings.console.sim_seconds_per_second = v;
                self.control.send(SimCommand::SetSimSecondsPerSecond(v));
            }
            Intent::Dome(d) => self.view.settings.dome = *d,
            Intent::DomeNumber(field, v) => {
                if field == DomeNumber::Fade {
                    // A value set by hand stops a fade in progress (as the slider does
                    // not, but a remote desk expects the value it sent).
                    self.view.fade = None;
                }
                field.set(&mut self.view.settings.dome, v);
            }
            Intent::Console(c) => self.view.settings.console = *c,
            Intent::Fade(f) => self.view.fade = f,
            Intent::FadeTo { level, seconds } => self.fade_to(level, seconds),
            Intent::Key(k) => self.apply_key(k),
            Intent::Window(a) => self.actions.push(a),
            Intent::Notify(m) => self.view.messages.push(m),
            Intent::DismissMessages => self.view.messages.clear(),
        }
    }
}
