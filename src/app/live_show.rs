//! `vplanet show --show`: the window's side of the live show player. Once per frame,
//! before the dome is drawn, the console advances the show ([`Console::advance_show`]:
//! the show clock, the settings it writes, the simulation actions of the keys passed);
//! this module loads the show into the console, writes the hidden `--show-log` (one
//! line per key applied, with the key's time and the frame's show time) and ends the
//! show at `--exit-after-show-s`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use super::AppError;
use crate::show::LiveShow;
use crate::ui::Console;

/// A show to play live (validated by the command line before any window opens).
#[derive(Clone, Debug)]
pub struct LiveShowOptions {
    /// The show and its presets.
    pub live: LiveShow,
    /// Go as soon as the simulation's first state is shown (else: stand by for Go).
    pub go: bool,
    /// Testing: append one line per key applied to this file.
    pub log: Option<PathBuf>,
    /// Testing: quit (after the frame's screenshots) once the show time reaches this.
    pub exit_after_show_s: Option<f64>,
    /// `--chase artnet|mtc=DEVICE`: the receiver of the external clock to start (the
    /// chase itself is in `live.chase`; `--chase osc` needs no receiver of its own).
    pub timecode: Option<TimecodeInput>,
}

/// Where a chased clock comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TimecodeInput {
    /// ArtTimeCode on this UDP address.
    ArtNet(std::net::SocketAddr),
    /// MIDI timecode from this raw MIDI device (or FIFO).
    Mtc(PathBuf),
}

impl TimecodeInput {
    /// Starts its receiver thread, logging where it listens.
    pub fn start(&self) -> Result<crate::osc::timecode::TimecodeReceiver, super::AppError> {
        use crate::osc::timecode::TimecodeReceiver;
        let r = match self {
            Self::ArtNet(a) => TimecodeReceiver::art_net(*a),
            Self::Mtc(p) => TimecodeReceiver::mtc(p),
        }
        .map_err(|e| super::AppError::Timecode(e.to_string()))?;
        eprintln!("vplanet show: chasing {}", r.origin);
        Ok(r)
    }
}

/// The window's show state: the log and the exit time.
pub struct ShowHook {
    log: Option<BufWriter<File>>,
    exit_after_show_s: Option<f64>,
}

impl ShowHook {
    /// Loads the show into `console` and opens the log.
    pub fn start(options: LiveShowOptions, console: &mut Console) -> Result<Self, AppError> {
        let log = match &options.log {
            Some(p) => Some(BufWriter::new(File::create(p).map_err(|source| {
                AppError::Io {
                    path: p.clone(),
                    source,
                }
            })?)),
            None => None,
        };
        console.load_show(options.live, options.go);
        Ok(Self {
            log,
            exit_after_show_s: options.exit_after_show_s,
        })
    }

    /// One frame of the show (`state_shown`: the dome shows a simulation state).
    /// Returns whether the show time reached `--exit-after-show-s`.
    pub fn frame(&mut self, console: &mut Console, wall_s: f64, state_shown: bool) -> bool {
        let Some(tick) = console.advance_show(wall_s, state_shown) else {
            return false;
        };
        let passed = tick.passed.clone();
        let time_scale = tick.frame.time_scale;
        let show_time = tick.frame.show_time_s;
        if let Some(log) = &mut self.log {
            let d = console.dome_to_render();
            for p in passed {
                // The values the dome is drawn with on the frame that applied the key.
                let _ = writeln!(
                    log,
                    "key {} t_key={} show_t={} previous_show_t={} jump={} fade={} \
                     heading_deg={} time_scale={} speed={}",
                    p.index,
                    p.key_time_s,
                    p.show_time_s,
                    p.previous_show_time_s,
                    p.jump,
                    d.fade,
                    d.heading_deg,
                    time_scale,
                    console.settings().console.sim_seconds_per_second
                );
            }
            let _ = log.flush();
        }
        let done = self.exit_after_show_s.is_some_and(|s| show_time >= s);
        if done && let Some(log) = &mut self.log {
            let _ = writeln!(log, "exit show_t={show_time}");
            let _ = log.flush();
        }
        done
    }
}
