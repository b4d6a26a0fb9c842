//! The explorer's simulation thread, `vplanet-explore-sim`: it owns the runs
//! ([`Player`]: the ensemble, its history, the A2 series) inside its own rayon pool
//! (`sim-worker-N`: the runs stepped in turn, each step parallel), carries out the
//! console's, keys' and OSC's commands between frames, and hands each frame to the
//! window.
//!
//! Channels, all bounded: commands in (64; a full channel refuses the command, which
//! the console shows), frames out (1: every run's state at the frame's time and, every
//! [`THUMBNAIL_EVERY`], the console's previews; the thread computes the next frame
//! while the window shows this one and waits when the window has not taken it, so the
//! show runs at the slower of the two and the runs never drift apart), and the status
//! out (4, newest wins: the window drains it; during a δ change's catch-up it reports
//! the progress every 100 ms while no frame is made).
//!
//! Frame `k` of playing shows the previous frame's time plus `time_scale / 30`; paused,
//! a frame is made only when something changed (a scrub, a δ change).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TryRecvError, TrySendError, bounded};

use super::AppError;
use crate::export::{FrameData, FrameRequest, fill_from_ensemble};
use crate::render::ColorQuantity;
use crate::render::settings::Colormap;
use crate::render::thumbnail::{HALF_WIDTH_IN_R50, Thumbnail, face_on_thumbnails};
use crate::sim::Simulation;
use crate::sim::ensemble::{
    DEFAULT_KEYFRAME_INTERVAL, DEFAULT_SAMPLE_INTERVAL, Ensemble, History, PlayState, Player,
    PlayerCommand, RunSpec, sample_at,
};
use crate::threads::JoinedPool;
use crate::ui::explorer::{ExplorerStatus, RunStatus};

/// Frames per second of show: playing, each frame moves the time on by
/// `time_scale / FRAMES_PER_S`.
pub const FRAMES_PER_S: f64 = 30.0;
/// How often the console's previews are remade while playing.
pub const THUMBNAIL_EVERY: Duration = Duration::from_millis(250);
/// Side of a preview, pixels, at most (fewer for fewer particles: about four
/// particles per pixel where the cloud is, so the preview shows structure, not noise).
pub const THUMBNAIL_PX: usize = 192;

/// The preview's side for runs of `particles` particles.
fn thumbnail_px(particles: usize) -> usize {
    ((particles as f64 / 4.0).sqrt() as usize).clamp(64, THUMBNAIL_PX)
}
/// Capacity of the command channel.
pub const COMMAND_CAPACITY: usize = 64;

/// One frame for the window.
pub struct ExplorerFrame {
    /// Every run's state at the frame's time.
    pub data: FrameData,
    /// New previews for the console, when due.
    pub thumbnails: Option<Vec<Thumbnail>>,
}

/// What the thread is given.
pub struct ExplorerSimOptions {
    /// The runs.
    pub runs: Vec<RunSpec>,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Simulation time per second of show.
    pub time_scale: f64,
    /// The previews' colormap (the dome's).
    pub colormap: Colormap,
    /// Memory budget of the scrub history's keyframes, bytes.
    pub history_budget_bytes: usize,
}

/// The running thread and the window's ends of its channels.
pub struct ExplorerSim {
    /// Frames.
    pub frames: Receiver<ExplorerFrame>,
    /// Status.
    pub status: Receiver<ExplorerStatus>,
    commands: Sender<PlayerCommand>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Result<(), String>>>,
}

impl ExplorerSim {
    /// Starts the thread.
    pub fn spawn(options: ExplorerSimOptions) -> Result<Self, AppError> {
        let (frame_tx, frames) = bounded::<ExplorerFrame>(1);
        let (status_tx, status) = bounded::<ExplorerStatus>(4);
        let (commands, command_rx) = bounded::<PlayerCommand>(COMMAND_CAPACITY);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let ends = Ends {
            frames: frame_tx,
            status: status_tx,
            commands: command_rx,
        };
        let handle = std::thread::Builder::new()
            .name("vplanet-explore-sim".into())
            .spawn(move || simulate(options, &ends, &flag))
            .map_err(|_| AppError::Thread("vplanet-explore-sim"))?;
        Ok(Self {
            frames,
            status,
            commands,
            stop,
            handle: Some(handle),
        })
    }

    /// Sends a command; false when the channel is full or the thread is gone.
    pub fn send(&self, command: PlayerCommand) -> bool {
        self.commands.try_send(command).is_ok()
    }

    /// Stops the thread (its channels dropped, so a waiting send returns) and joins
    /// it; returns its error, if any.
    pub fn finish(mut self) -> Option<String> {
        self.stop.store(true, Ordering::SeqCst);
        let handle = self.handle.take();
        drop(self.frames);
        drop(self.status);
        match handle.map(std::thread::JoinHandle::join) {
            Some(Ok(Err(e))) => Some(e),
            Some(Err(_)) => Some("the simulation thread panicked".into()),
            _ => None,
        }
    }
}

/// The thread's ends of the channels.
struct Ends {
    frames: Sender<ExplorerFrame>,
    status: Sender<ExplorerStatus>,
    commands: Receiver<PlayerCommand>,
}

impl Ends {
    /// Publishes `status`; a full channel drops it (the window drains to the newest).
    /// False when the window is gone.
    fn publish(&self, status: ExplorerStatus) -> bool {
        !matches!(
            self.status.try_send(status),
            Err(TrySendError::Disconnected(_))
        )
    }
}

fn simulate(options: ExplorerSimOptions, ends: &Ends, stop: &AtomicBool) -> Result<(), String> {
    let pool = JoinedPool::new("sim-worker", options.threads, |_| {}).map_err(|e| e.to_string())?;
    pool.install(|| {
        let ensemble = Ensemble::from_runs(options.runs).map_err(|e| chain(&e))?;
        let history = History::new(DEFAULT_KEYFRAME_INTERVAL, options.history_budget_bytes);
        let mut player = Player::new(ensemble, history, DEFAULT_SAMPLE_INTERVAL);
        let frame_time = options.time_scale / FRAMES_PER_S;
        let mut scratch = FrameData::default();
        let mut refused = None;
        let mut done = 0u64;
        let mut changed = true;
        let mut index = 0u64;
        let mut last_thumbnails: Option<Instant> = None;
        while !stop.load(Ordering::SeqCst) {
            loop {
                let command = match ends.commands.try_recv() {
                    Ok(c) => c,
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => return Ok(()),
                };
                refused = carry_out(&mut player, &command, done, ends, stop).err();
                done += 1;
                changed = true;
                if stop.load(Ordering::SeqCst) {
                    return Ok(());
                }
            }
            let before = player.shown_time();
            player.advance_frame(frame_time).map_err(|e| chain(&e))?;
            changed |= player.shown_time() != before;
            if !ends.publish(status_of(&player, refused.clone(), done)) {
                return Ok(());
            }
            if !changed {
                // Paused and nothing asked for: look again shortly.
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            changed = false;
            let time = player.shown_time();
            let mut data = FrameData {
                index,
                time,
                ..FrameData::default()
            };
            let request = FrameRequest {
                time,
                quantity: ColorQuantity::Density,
            };
            fill_from_ensemble(player.ensemble(), request, &mut scratch, &mut data)
                .map_err(|e| chain(&e))?;
            let due = player.state() == PlayState::Paused
                || last_thumbnails.is_none_or(|t| t.elapsed() >= THUMBNAIL_EVERY);
            let thumbnails = due.then(|| {
                last_thumbnails = Some(Instant::now());
                face_on_thumbnails(
                    &data.x,
                    &data.y,
                    &data.clouds,
                    preview_half_width(&player),
                    thumbnail_px(data.clouds.first().map_or(0, |c| c.range.len())),
                    options.colormap,
                )
            });
            index += 1;
            if ends
                .frames
                .send(ExplorerFrame { data, thumbnails })
                .is_err()
            {
                break;
            }
        }
        Ok(())
    })
}

/// Half the previews' side: [`HALF_WIDTH_IN_R50`] half-mass radii of the most compact
/// run at the shown time, read from the runs' own samples (the diagnostics' r50, not
/// computed again per preview).
fn preview_half_width(player: &Player) -> f32 {
    let r50 = (0..player.ensemble().len())
        .filter_map(|k| sample_at(player.samples(k), player.shown_time()))
        .map(|s| s.r50)
        .fold(f64::INFINITY, f64::min);
    let r50 = if r50.is_finite() && r50 > 0.0 {
        r50
    } else {
        1.0
    };
    HALF_WIDTH_IN_R50 * r50 as f32
}

/// Carries out one command, reporting a δ change's catch-up as it goes. Returns the
/// refusal shown on the console when the command could not be carried out.
fn carry_out(
    player: &mut Player,
    command: &PlayerCommand,
    done: u64,
    ends: &Ends,
    stop: &AtomicBool,
) -> Result<(), String> {
    let mut status = status_of(player, None, done);
    let target = player.frontier_time();
    let what = match command {
        PlayerCommand::SetDelta { run, delta } => {
            format!("restarting run {} at δ = {delta}", run + 1)
        }
        PlayerCommand::ScrubTo(t) => format!(
            "replaying to t = {:.2}",
            t.clamp(player.earliest_time(), player.frontier_time())
        ),
        PlayerCommand::Live => "replaying to the latest time".to_string(),
        PlayerCommand::Play | PlayerCommand::Pause => String::new(),
    };
    let mut last = Instant::now();
    let mut on_step = |sim: &Simulation| {
        if last.elapsed() >= Duration::from_millis(100) {
            last = Instant::now();
            status.busy = Some(format!("{what}: t = {:.2} of {target:.2}", sim.time()));
            ends.publish(status.clone());
        }
        !stop.load(Ordering::SeqCst)
    };
    player
        .apply(command, &mut on_step)
        .map_err(|e| format!("{}: {}", describe(command), chain(&e)))
}

/// How the console names a command.
fn describe(command: &PlayerCommand) -> String {
    match command {
        PlayerCommand::Play => "play".into(),
        PlayerCommand::Pause => "pause".into(),
        PlayerCommand::Live => "live".into(),
        PlayerCommand::ScrubTo(t) => format!("scrub to t = {t}"),
        PlayerCommand::SetDelta { run, delta } => {
            format!("run {}: δ = {delta}", run + 1)
        }
    }
}

/// The console's view of `player`, `done` commands carried out so far.
fn status_of(player: &Player, refused: Option<String>, done: u64) -> ExplorerStatus {
    let runs = player
        .ensemble()
        .runs()
        .iter()
        .enumerate()
        .map(|(k, r)| RunStatus {
            label: r.label().to_string(),
            delta: r.spec().delta(),
            samples: player.samples(k).to_vec(),
            particles: r.simulation().particles().len(),
        })
        .collect();
    let history = player.history();
    ExplorerStatus {
        shown_time: player.shown_time(),
        frontier_time: player.frontier_time(),
        earliest_time: player.earliest_time(),
        playing: player.state() == PlayState::Playing,
        runs,
        busy: None,
        refused,
        keyframes: (history.len(), history.bytes(), history.interval()),
        commands_done: done,
    }
}

/// An error and its causes, one after the other.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}
