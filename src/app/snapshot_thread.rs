//! The snapshot playback thread (`vplanet show --snapshots`): it takes the simulation
//! thread's place. It opens the sequence ([`Playback::open`]), computes positions with
//! [`Playback::frame_at`] (which may read a snapshot from disk: never on the render
//! thread) and publishes them through the same triple buffer, in the same [`SimState`]
//! shape, so keyframes, the display clock, interpolation, the dome render and the
//! console preview are the simulation's.
//!
//! Time: a published state's `time` is the snapshot time. States are published every
//! `speed × PUBLISH_EVERY_S` of snapshot time (landing exactly on every snapshot time),
//! paced like the simulation: while the newest state is less than the displayed time
//! plus `speed × (0.1 s + 2 × publish wall time)`. The render side's clock advances at
//! the console's speed, so playback runs at that speed.
//!
//! Commands (the simulation's channel): `Pause`, `Step` (to the next snapshot time),
//! `SetSimSecondsPerSecond`, `Restart` (back to the first snapshot; the preset is ignored),
//! `Shutdown`. `SetTemperature` and `Snapshot` do not apply and are ignored.
//!
//! Colour: each particle's type is published by name (`SimState::particle_type`); the
//! renderer colours each type in its own colour
//! ([`crate::render::particles::type_color_coordinate`]) unless the dome's colour is
//! `fixed`. `speed` and `density` are empty (adaptive sprites keep their base size).

use std::path::PathBuf;
use std::time::Instant;

use super::AppError;
use super::worker::{self, Ends, Job, SimHandle};
use crate::protocol::{PlaybackInfo, SimCommand, SimEvent, StepStats};
use crate::snapshot::{
    Playback, PlaybackFrame, PlaybackOptions, SnapshotError, TYPE_DARK_MATTER, TYPE_GAS,
    TYPE_STARS, Units,
};

/// Real seconds between two published states (at the requested speed).
pub const PUBLISH_EVERY_S: f64 = 0.05;

/// What the playback thread plays, and how.
#[derive(Clone, Debug)]
pub struct PlaybackThreadOptions {
    /// Snapshot directories and/or files (multi-file snapshots by any part).
    pub inputs: Vec<PathBuf>,
    /// Keep about this many particles (`--max-particles`; deterministic by ID).
    pub budget: u64,
    /// Units where the files carry none.
    pub fallback_units: Option<Units>,
    /// Initial requested speed (snapshot time per real second).
    pub speed: f64,
    /// Publish as fast as possible, ignoring the displayed time (tests).
    pub free_run: bool,
}

/// Starts the playback thread (`vplanet-playback`). It opens the sequence itself, so a
/// slow first read does not hold up the windows; damaged snapshots are reported as
/// [`SimEvent::Warning`]s (and on stderr), and a sequence with no usable snapshot as
/// [`SimEvent::Error`] (the show keeps running; the console says why).
pub fn spawn_playback(options: PlaybackThreadOptions) -> Result<SimHandle, AppError> {
    worker::start(options.speed, options.free_run, move |ends| {
        let mut w = Worker {
            ends,
            options,
            playback: None,
            info: PlaybackInfo::default(),
            frame: PlaybackFrame::default(),
            time: 0.0,
            published: 0,
            restart: false,
        };
        std::thread::Builder::new()
            .name("vplanet-playback".into())
            .spawn(move || {
                w.open();
                worker::run(&mut w)
            })
    })
    .map_err(|_| AppError::Thread("snapshot playback"))
}

struct Worker {
    ends: Ends,
    options: PlaybackThreadOptions,
    playback: Option<Playback>,
    info: PlaybackInfo,
    frame: PlaybackFrame,
    /// Snapshot time of the newest published state.
    time: f64,
    /// States published in this run.
    published: u64,
    /// A restart was asked for in this round of commands.
    restart: bool,
}

fn units_line(units: (Option<Units>, bool)) -> String {
    match units {
        (Some(u), from_file) => format!(
            "{} : L {:.3e} cm, M {:.3e} g, v {:.3e} cm/s (t {:.3e} s)",
            if from_file { "file" } else { "flags" },
            u.length_cm,
            u.mass_g,
            u.velocity_cm_per_s,
            u.time_s()
        ),
        (None, _) => "code units (none in the files)".into(),
    }
}

impl Job for Worker {
    fn ends(&mut self) -> &mut Ends {
        &mut self.ends
    }

    fn wants_work(&mut self) -> bool {
        let Some(pb) = &self.playback else {
            return false;
        };
        self.published > 0 && self.time < pb.end_time() && self.ends.wants_work(self.time)
    }

    fn handle(&mut self, cmd: SimCommand) -> bool {
        match self.ends.common_command(cmd) {
            Some(SimCommand::Restart(_)) => self.restart = true,
            Some(SimCommand::Explore(_)) => self.ends.error(
                "the explorer compares simulations; snapshot playback has none to run".into(),
            ),
            Some(SimCommand::Shutdown) => return false,
            // Nothing to change live, and no simulation state to copy.
            _ => {}
        }
        true
    }

    fn after_commands(&mut self) -> bool {
        if !std::mem::take(&mut self.restart) {
            return false;
        }
        if self.playback.is_none() {
            // The sequence could not be opened (or read) before: try again.
            self.open();
        } else {
            self.restart();
        }
        true
    }

    fn work(&mut self) {
        self.advance();
    }
}

impl Worker {
    /// Opens the sequence (reporting damaged snapshots) and publishes its first state.
    fn open(&mut self) {
        let tx = self.ends.events.clone();
        let reporter = Box::new(move |e: &SnapshotError| {
            let message = format!("skipping snapshot: {}", e.chain());
            eprintln!("warning: {message}");
            let _ = tx.try_send(SimEvent::Warning(message));
        });
        let opts = PlaybackOptions {
            budget: self.options.budget.max(1),
            fallback_units: self.options.fallback_units,
            ..PlaybackOptions::default()
        };
        match Playback::open(&self.options.inputs, &opts, Some(reporter)) {
            Ok(pb) => {
                for note in pb.notes() {
                    eprintln!("note: {note}");
                }
                self.playback = Some(pb);
                self.restart();
            }
            Err(e) => {
                self.ends.generation += 1;
                self.ends.error(format!("--snapshots: {}", e.chain()));
            }
        }
    }

    fn refresh_info(&mut self) {
        let Some(pb) = &self.playback else { return };
        self.info.files = pb.paths().iter().map(|p| p.display().to_string()).collect();
        self.info.times = pb.times();
        self.info.box_size = pb.box_size();
        self.info.periodic = pb.is_periodic();
        self.info.subsampled = !pb.subsample().keeps_all();
        self.info.budget = self.options.budget;
        self.info.units = units_line(pb.units());
        self.info.skipped = pb.skipped().to_vec();
    }

    fn send_info(&self) {
        self.ends.emit(SimEvent::Playback {
            generation: self.ends.generation,
            info: Box::new(self.info.clone()),
        });
    }

    /// Back to the first snapshot, as a new run.
    fn restart(&mut self) {
        let Some(pb) = &self.playback else { return };
        self.ends.generation += 1;
        self.published = 0;
        self.ends.pacing.work_wall_s = 0.0;
        self.ends.pacing.step_once = false;
        let start = pb.start_time();
        if self.publish_at(start) {
            let mut counts = [0usize; 4];
            for &t in &self.frame.ptype {
                let k = match t {
                    TYPE_GAS => 0,
                    TYPE_DARK_MATTER => 1,
                    TYPE_STARS => 2,
                    _ => 3,
                };
                counts[k] += 1;
            }
            self.info.counts = counts;
        }
        self.refresh_info();
        self.send_info();
    }

    /// Publishes the next state: one interval on at the current speed (a step: the next
    /// snapshot), never skipping a snapshot time, never past the last.
    fn advance(&mut self) {
        let step = std::mem::take(&mut self.ends.pacing.step_once);
        let Some(pb) = &self.playback else { return };
        let next_snapshot = pb
            .times()
            .into_iter()
            .find(|&s| s > self.time)
            .unwrap_or(pb.end_time());
        let t = if step {
            next_snapshot
        } else {
            (self.time + self.ends.pacing.sim_time_per_s * PUBLISH_EVERY_S).min(next_snapshot)
        };
        let skipped = pb.skipped().len();
        self.publish_at(t);
        if self.playback.as_ref().map(|p| p.skipped().len()) != Some(skipped) {
            // A snapshot failed to load on the way: the console's list changes.
            self.refresh_info();
            self.send_info();
        }
    }

    /// Computes the positions at snapshot time `t` and publishes them; false (and an
    /// error event) when no snapshot can be read any more.
    fn publish_at(&mut self, t: f64) -> bool {
        let Some(pb) = &mut self.playback else {
            return false;
        };
        let t0 = Instant::now();
        if let Err(e) = pb.frame_at(t, &mut self.frame) {
            self.playback = None;
            self.ends.error(format!("--snapshots: {}", e.chain()));
            return false;
        }
        let box_size = pb.box_size();
        let frame = &self.frame;
        let stats = StepStats {
            time_step: self.ends.pacing.sim_time_per_s * PUBLISH_EVERY_S,
            publish_ms: self.ends.pacing.work_wall_s * 1e3,
            ..StepStats::default()
        };
        let published = self
            .ends
            .publish(frame.time, self.published, box_size, |s| {
                s.x.clone_from(&frame.x);
                s.y.clone_from(&frame.y);
                s.z.clone_from(&frame.z);
                s.density.clear();
                s.speed.clear();
                s.particle_type.clone_from(&frame.ptype);
                s.stats = stats;
            });
        self.ends.pacing.record_work(t0.elapsed().as_secs_f64());
        if !published {
            return false;
        }
        self.time = self.frame.time;
        self.published += 1;
        true
    }
}
