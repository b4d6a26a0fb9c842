//! The console's export panel: a PNG-sequence export with the same engine as
//! `vplanet export` ([`crate::export::run_export_with_source`]), on its own thread, with
//! progress read from the frames on disk and a cancel button.

use std::path::PathBuf;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, bounded};

use crate::export::source::fill_from_simulation;
use crate::export::{
    ExportControl, ExportError, ExportOptions, ExportSummary, FrameData, FrameRequest, FrameSource,
    SimSource, run_export_with_source,
};
use crate::protocol::LiveCopy;
use crate::sim::{Preset, Simulation};
use crate::ui::ExportStatus;

/// A simulation continued from a snapshot of the live run: export time 0 is the
/// snapshot's time.
pub struct LiveCopySource {
    sim: Simulation,
    start_time: f64,
}

impl LiveCopySource {
    /// Rebuilds a simulation from `snapshot` (forces are recomputed; the half-step
    /// velocities are taken as they are, an error of half a time step in velocity).
    pub fn new(snapshot: LiveCopy) -> Result<Self, ExportError> {
        let sim = Simulation::from_particles(&snapshot.preset, snapshot.particles, snapshot.time)?;
        Ok(Self {
            sim,
            start_time: snapshot.time,
        })
    }
}

impl FrameSource for LiveCopySource {
    fn advance_past(&mut self, time: f64) -> Result<(), ExportError> {
        Ok(self.sim.advance_past(time + self.start_time)?)
    }

    fn fill(&mut self, request: FrameRequest, frame: &mut FrameData) -> Result<(), ExportError> {
        let time = request.time + self.start_time;
        fill_from_simulation(&self.sim, FrameRequest { time, ..request }, frame)
    }
}

/// Where the exported run starts.
#[derive(Debug)]
pub enum ExportStart {
    /// Re-simulate this preset from t = 0.
    FromStart(Box<Preset>),
    /// Continue from a snapshot of the live run, delivered on this channel by the
    /// simulation thread.
    FromNow(Receiver<LiveCopy>),
}

/// A running (or finished) export.
pub struct ExportJob {
    options: ExportOptions,
    control: ExportControl,
    result: Receiver<Result<ExportSummary, ExportError>>,
    join: Option<JoinHandle<()>>,
    started: Instant,
    frames_seen: u64,
    last_scan: Option<Instant>,
    /// The outcome once finished.
    pub outcome: Option<Result<ExportSummary, ExportError>>,
}

impl ExportJob {
    /// Starts the export on a thread named `vplanet-export`.
    pub fn start(options: ExportOptions, start: ExportStart) -> Result<Self, ExportError> {
        options.validate_values()?;
        let control = ExportControl::new();
        let (tx, result) = bounded(1);
        let opts = options.clone();
        let ctl = control.clone();
        let join = std::thread::Builder::new()
            .name("vplanet-export".into())
            .spawn(move || {
                let r = match start {
                    ExportStart::FromStart(preset) => {
                        run_export_with_source(&opts, false, &ctl, move || SimSource::new(&preset))
                    }
                    ExportStart::FromNow(rx) => {
                        run_export_with_source(&opts, false, &ctl, move || {
                            match rx.recv_timeout(Duration::from_secs(30)) {
                                Ok(s) => LiveCopySource::new(s),
                                Err(_) => Err(ExportError::Thread(
                                    "no snapshot of the live run arrived".into(),
                                )),
                            }
                        })
                    }
                };
                let _ = tx.send(r);
            })
            .map_err(|e| ExportError::Thread(format!("could not start the export thread: {e}")))?;
        Ok(Self {
            options,
            control,
            result,
            join: Some(join),
            started: Instant::now(),
            frames_seen: 0,
            last_scan: None,
            outcome: None,
        })
    }

    /// Polls for completion and, at most twice a second, counts the finished frames
    /// on disk. Returns (frames done, frames total).
    pub fn poll(&mut self) -> (u64, u64) {
        let total = self.options.frame_count();
        if self.outcome.is_none() {
            if let Ok(r) = self.result.try_recv() {
                self.outcome = Some(r);
                if let Some(j) = self.join.take() {
                    let _ = j.join();
                }
            }
            let due = self
                .last_scan
                .is_none_or(|t| t.elapsed() >= Duration::from_millis(500));
            if due {
                while self.frames_seen < total
                    && self.options.frame_path(self.frames_seen).is_file()
                {
                    self.frames_seen += 1;
                }
                self.last_scan = Some(Instant::now());
            }
        }
        if let Some(Ok(s)) = &self.outcome {
            return (s.frames_written + s.first_frame, total);
        }
        (self.frames_seen, total)
    }

    /// Polls (see [`Self::poll`]) and says how the export stands, for the console: the
    /// progress while it runs, a summary or the error once it is over.
    pub fn status(&mut self) -> ExportStatus {
        let (frames_done, frames_total) = self.poll();
        let message = self.outcome.as_ref().map(|outcome| match outcome {
            Ok(s) if s.cancelled => format!(
                "cancelled after {} frames in {}",
                s.frames_written,
                self.out_dir().display()
            ),
            Ok(s) => format!(
                "{} frames in {} ({:.1} frames/s)",
                s.frames_written,
                self.out_dir().display(),
                s.frames_per_s
            ),
            Err(e) => format!("export failed: {e}"),
        });
        ExportStatus {
            running: !self.is_finished(),
            frames_done,
            frames_total,
            message,
        }
    }

    /// Asks the export to stop after the frames in flight.
    pub fn cancel(&self) {
        self.control.cancel();
    }

    /// Whether the job has finished (successfully, with an error, or cancelled).
    pub fn is_finished(&self) -> bool {
        self.outcome.is_some()
    }

    /// Wall time since the start.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// The output directory.
    pub fn out_dir(&self) -> &PathBuf {
        &self.options.out_dir
    }
}

impl Drop for ExportJob {
    fn drop(&mut self) {
        self.control.cancel();
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}
