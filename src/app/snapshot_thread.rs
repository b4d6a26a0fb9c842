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
//! `SetSpeed`, `Restart` (back to the first snapshot; the preset is ignored),
//! `Shutdown`. `SetTemperature` and `Snapshot` do not apply and are ignored.
//!
//! Colour: each particle's `speed` holds its type's colormap coordinate
//! ([`type_color_coordinate`]), as `vplanet export --snapshots` does; `density` is empty
//! (adaptive sprites keep their base size). The window renders with colour by `speed`
//! on a manual range 0..1 unless the dome's colour is `fixed`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};

use super::AppError;
use super::exchange::{StatePublisher, StepStats, state_exchange};
use super::sim_thread::{
    COMMAND_CAPACITY, DisplayTime, EVENT_CAPACITY, PlaybackInfo, SimCommand, SimControl, SimEvent,
    SimHandle,
};
use crate::snapshot::{
    Playback, PlaybackFrame, PlaybackOptions, SnapshotError, TYPE_DARK_MATTER, TYPE_GAS,
    TYPE_STARS, Units, type_color_coordinate,
};

/// Real seconds between two published states (at the requested speed).
pub const PUBLISH_EVERY_S: f64 = 0.05;
/// Real-time lead of the playback ahead of the display, on top of two publish times.
const LEAD_S: f64 = 0.1;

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
    let (control, commands) = SimControl::channel(COMMAND_CAPACITY);
    let (events_tx, events) = bounded(EVENT_CAPACITY);
    let (publisher, reader) = state_exchange();
    let display = DisplayTime::default();
    let stop = Arc::new(AtomicBool::new(false));
    let speed = if options.speed.is_finite() && options.speed > 0.0 {
        options.speed
    } else {
        1.0
    };
    let mut worker = Worker {
        commands,
        events: events_tx,
        publisher,
        display: display.clone(),
        stop: stop.clone(),
        options,
        playback: None,
        info: PlaybackInfo::default(),
        frame: PlaybackFrame::default(),
        generation: 0,
        time: 0.0,
        published: 0,
        paused: false,
        step_once: false,
        speed,
        publish_wall_s: 0.0,
    };
    let join = std::thread::Builder::new()
        .name("vplanet-playback".into())
        .spawn(move || worker.run())
        .map_err(|_| AppError::Thread("snapshot playback"))?;
    Ok(SimHandle::from_parts(
        control, reader, events, display, stop, join,
    ))
}

struct Worker {
    commands: Receiver<SimCommand>,
    events: Sender<SimEvent>,
    publisher: StatePublisher,
    display: DisplayTime,
    stop: Arc<AtomicBool>,
    options: PlaybackThreadOptions,
    playback: Option<Playback>,
    info: PlaybackInfo,
    frame: PlaybackFrame,
    generation: u64,
    /// Snapshot time of the newest published state.
    time: f64,
    /// States published in this run.
    published: u64,
    paused: bool,
    step_once: bool,
    speed: f64,
    publish_wall_s: f64,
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

impl Worker {
    fn emit(&self, e: SimEvent) {
        let _ = self.events.try_send(e);
    }

    fn run(&mut self) {
        self.open();
        loop {
            if self.stop.load(Ordering::SeqCst) {
                return;
            }
            let next = if self.wants_publish() {
                self.commands.try_recv().ok()
            } else {
                match self.commands.recv_timeout(Duration::from_millis(5)) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            };
            let mut restart = false;
            let mut next = next;
            while let Some(cmd) = next {
                match cmd {
                    SimCommand::Restart(_) => restart = true,
                    SimCommand::Pause(p) => {
                        self.paused = p;
                        self.emit(SimEvent::Paused(p));
                    }
                    SimCommand::Step => self.step_once = true,
                    SimCommand::SetSpeed(s) => {
                        if s.is_finite() && s > 0.0 {
                            self.speed = s;
                        }
                    }
                    // Nothing to change live, and no simulation state to copy.
                    SimCommand::SetTemperature(_) | SimCommand::Snapshot(_) => {}
                    SimCommand::Shutdown => return,
                }
                next = self.commands.try_recv().ok();
            }
            if restart {
                if self.playback.is_none() {
                    // The sequence could not be opened (or read) before: try again.
                    self.open();
                } else {
                    self.restart();
                }
                continue;
            }
            if self.wants_publish() {
                self.advance();
            }
        }
    }

    /// Opens the sequence (reporting damaged snapshots) and publishes its first state.
    fn open(&mut self) {
        let tx = self.events.clone();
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
                self.playback = Some(pb);
                self.restart();
            }
            Err(e) => {
                self.generation += 1;
                self.emit(SimEvent::Error {
                    generation: self.generation,
                    message: format!("--snapshots: {}", e.chain()),
                });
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
        self.emit(SimEvent::Playback {
            generation: self.generation,
            info: Box::new(self.info.clone()),
        });
    }

    /// Back to the first snapshot, as a new run.
    fn restart(&mut self) {
        let Some(pb) = &self.playback else { return };
        self.generation += 1;
        self.published = 0;
        self.publish_wall_s = 0.0;
        self.step_once = false;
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

    fn wants_publish(&self) -> bool {
        let Some(pb) = &self.playback else {
            return false;
        };
        if self.published == 0 {
            return false;
        }
        if self.time >= pb.end_time() {
            return false;
        }
        if self.paused {
            return self.step_once;
        }
        if self.options.free_run {
            return true;
        }
        let lead = self.speed * (LEAD_S + 2.0 * self.publish_wall_s);
        self.time < self.display.get(self.generation) + lead
    }

    /// Publishes the next state: one interval on at the current speed (a step: the next
    /// snapshot), never skipping a snapshot time, never past the last.
    fn advance(&mut self) {
        let step = std::mem::take(&mut self.step_once);
        let Some(pb) = &self.playback else { return };
        let next_snapshot = pb
            .times()
            .into_iter()
            .find(|&s| s > self.time)
            .unwrap_or(pb.end_time());
        let t = if step {
            next_snapshot
        } else {
            (self.time + self.speed * PUBLISH_EVERY_S).min(next_snapshot)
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
            self.emit(SimEvent::Error {
                generation: self.generation,
                message: format!("--snapshots: {}", e.chain()),
            });
            return false;
        }
        let box_size = pb.box_size();
        let frame = &self.frame;
        let generation = self.generation;
        let step = self.published;
        let time_step = self.speed * PUBLISH_EVERY_S;
        let publish_ms = self.publish_wall_s * 1e3;
        let result = self.publisher.publish_with(|s| {
            s.generation = generation;
            s.time = frame.time;
            s.step = step;
            s.box_size = box_size;
            s.x.clone_from(&frame.x);
            s.y.clone_from(&frame.y);
            s.z.clone_from(&frame.z);
            s.density.clear();
            s.speed.clear();
            s.speed
                .extend(frame.ptype.iter().map(|&p| type_color_coordinate(p)));
            s.stats = StepStats {
                time_step,
                publish_ms,
                ..StepStats::default()
            };
        });
        let wall = t0.elapsed().as_secs_f64();
        self.publish_wall_s = if self.publish_wall_s > 0.0 {
            0.8 * self.publish_wall_s + 0.2 * wall
        } else {
            wall
        };
        if let Err(e) = result {
            self.emit(SimEvent::Error {
                generation,
                message: e.to_string(),
            });
            return false;
        }
        self.time = self.frame.time;
        self.published += 1;
        true
    }
}
