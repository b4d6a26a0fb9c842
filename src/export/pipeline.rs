//! The export pipeline: simulation thread -> render thread -> parallel frame encoders
//! (PNG, EXR) and the video writer (ffmpeg), joined by bounded channels so the slowest
//! stage sets the pace.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};

use super::exr_out::encode_exr;
use super::options::FrameFormat;
use super::png_out::{Pixels, encode_png, write_atomically};
use super::render_stage::{RenderStage, Sinks};
use super::source::{FrameData, FrameRequest, FrameSource, SimSource};
use super::video::{Ffmpeg, VideoWriter};
use super::{ExportError, ExportOptions};
use crate::sim::Preset;
use crate::threads::JoinedPool;

/// Frames that may wait between two stages (per queue). Two keeps every stage busy
/// while bounding memory (a 4096² RGBA8 frame is 64 MiB).
pub const QUEUE_DEPTH: usize = 2;

/// What an export did, with the time each stage was busy.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ExportSummary {
    /// Frames of the whole show.
    pub frames_total: u64,
    /// Frames written by this run.
    pub frames_written: u64,
    /// Index (0-based) of the first frame this run wrote (`> 0` after `--resume`).
    pub first_frame: u64,
    /// Bytes of frame files and video written by this run.
    pub bytes_written: u64,
    /// Bytes of the video (0 without `--video`).
    pub video_bytes: u64,
    /// Wall-clock time of the pipeline, seconds (after validation and GPU setup).
    pub wall_s: f64,
    /// Frames written per wall-clock second.
    pub frames_per_s: f64,
    /// Simulation busy time per frame written (including frames simulated but skipped
    /// on resume), milliseconds.
    pub sim_ms_per_frame: f64,
    /// Render + readback busy time per frame, milliseconds.
    pub render_ms_per_frame: f64,
    /// Frame file encode + write busy time per frame (one thread), milliseconds.
    pub encode_ms_per_frame: f64,
    /// Time per frame the video writer spent handing frames to ffmpeg (waiting while
    /// ffmpeg encodes), and finishing the file, milliseconds (0 without `--video`).
    pub video_ms_per_frame: f64,
    /// Number of encoder threads.
    pub encoder_threads: usize,
    /// True when the export stopped early because [`ExportControl::cancel`] was called.
    pub cancelled: bool,
    /// The GPU adapter used.
    pub adapter: String,
    /// The sprite path that drew the frames, and why.
    pub sprites: String,
}

impl ExportSummary {
    /// The frame rate the slowest stage alone would allow (encoders count in parallel).
    pub fn slowest_stage_frames_per_s(&self) -> f64 {
        let encode = self.encode_ms_per_frame / self.encoder_threads.max(1) as f64;
        let slowest = self
            .sim_ms_per_frame
            .max(self.render_ms_per_frame)
            .max(encode)
            .max(self.video_ms_per_frame);
        if slowest > 0.0 { 1000.0 / slowest } else { 0.0 }
    }
}

/// A handle to stop a running export cleanly (Ctrl-C): the frames already written stay
/// complete and `--resume` continues from them.
#[derive(Clone, Debug, Default)]
pub struct ExportControl {
    cancelled: Arc<AtomicBool>,
}

impl ExportControl {
    /// A new, not cancelled, control.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the export to stop after the frames in flight.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::SeqCst);
    }

    /// Whether [`Self::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::SeqCst)
    }
}

/// The first frame index (0-based) of [`ExportOptions::frames_to_write`] whose file is
/// missing in the output directory (the range's end when all exist).
pub fn first_missing_frame(opts: &ExportOptions) -> u64 {
    let range = opts.frames_to_write();
    range
        .clone()
        .find(|&k| !opts.frame_path(k).is_file())
        .unwrap_or(range.end)
}

/// Runs `vplanet export`: validates everything (options, output directory, disk space,
/// preset, GPU adapter) before simulating, then runs the threaded pipeline. With
/// `progress` a progress bar (frames, frames/s, ETA) is drawn on stderr.
pub fn run_export(opts: &ExportOptions, progress: bool) -> Result<ExportSummary, ExportError> {
    opts.validate_values()?;
    let preset = Preset::load(&opts.preset, &opts.overrides)?;
    run_export_of(opts, preset, progress)
}

/// [`run_export`] of an already loaded preset (a show's first preset).
pub fn run_export_of(
    opts: &ExportOptions,
    preset: Preset,
    progress: bool,
) -> Result<ExportSummary, ExportError> {
    opts.validate_values()?;
    run_export_with_source(opts, progress, &ExportControl::new(), move || {
        SimSource::new(&preset)
    })
}

/// [`run_export`] with any deterministic [`FrameSource`], built on the simulation
/// thread by `make_source` (tests and benchmarks use a synthetic cloud), and a
/// [`ExportControl`] to cancel.
pub fn run_export_with_source<S, F>(
    opts: &ExportOptions,
    progress: bool,
    control: &ExportControl,
    make_source: F,
) -> Result<ExportSummary, ExportError>
where
    S: FrameSource,
    F: FnOnce() -> Result<S, ExportError> + Send + 'static,
{
    opts.validate_values()?;
    let range = opts.frames_to_write();
    let ffmpeg = match &opts.video {
        Some(video) => {
            let ffmpeg = Ffmpeg::find(&video.path)?;
            ffmpeg.require_encoder(video.codec_in_use()?)?;
            Some(ffmpeg)
        }
        None => None,
    };
    let start = first_frame_to_write(opts)?;
    let (stage, adapter, sprites) = RenderStage::new(opts, progress)?;
    let size = opts.frame_size_px();
    let bar = progress_bar(progress, range.clone(), start);

    let (frame_tx, frame_rx) = bounded::<FrameData>(QUEUE_DEPTH);
    let (pixel_tx, pixel_rx) = bounded::<(u64, Arc<Pixels>)>(QUEUE_DEPTH);
    let (video_tx, video_rx) = bounded::<(u64, Arc<Pixels>)>(QUEUE_DEPTH);
    let (done_tx, done_rx) = bounded::<StageResult>(QUEUE_DEPTH * 4);
    let began = Instant::now();
    let sim = spawn_stage("vplanet-export-sim".into(), {
        let (opts, done, stop) = (opts.clone(), done_tx.clone(), control.clone());
        move || simulation_stage(&opts, start, make_source, &frame_tx, &done, &stop)
    })?;
    let render = spawn_stage("vplanet-export-render".into(), {
        let sinks = Sinks {
            frames: opts.write_frames.then_some(pixel_tx),
            video: opts.video.is_some().then_some(video_tx),
        };
        let (opts, done, stop) = (opts.clone(), done_tx.clone(), control.clone());
        move || stage.run(&opts, &frame_rx, &sinks, &done, &stop)
    })?;
    let mut encoders = Vec::new();
    for i in 0..opts.encoder_threads.max(1) {
        let (rx, tx, opts) = (pixel_rx.clone(), done_tx.clone(), opts.clone());
        encoders.push(spawn_stage(
            format!("vplanet-export-frames-{i}"),
            move || encode_stage(&opts, size, &rx, &tx),
        )?);
    }
    drop(pixel_rx);
    let video = match (&opts.video, ffmpeg) {
        (Some(spec), Some(ffmpeg)) => Some(spawn_video(
            VideoJob {
                ffmpeg,
                spec: spec.clone(),
                size_px: size,
                fps: opts.fps,
                bit_depth: opts.bit_depth,
                frames: start..range.end,
            },
            video_rx,
            done_tx.clone(),
            control.clone(),
        )?),
        _ => None,
    };
    drop(done_tx);

    let counted = if opts.write_frames {
        Counted::Frames
    } else {
        Counted::VideoFrames
    };
    let results = collect_results(&done_rx, &bar, control, counted);
    let join = |h: std::thread::JoinHandle<Duration>, name: &str| {
        h.join().map_err(|_| ExportError::Thread(name.to_owned()))
    };
    let sim_busy = join(sim, "vplanet-export-sim")?;
    let render_busy = join(render, "vplanet-export-render")?;
    let mut encode_busy = Duration::ZERO;
    for h in encoders {
        encode_busy += join(h, "vplanet-export-frames")?;
    }
    let video_busy = match video {
        Some(h) => join(h, "vplanet-export-video")?,
        None => Duration::ZERO,
    };
    bar.finish_and_clear();
    if let Some(e) = results.first_error {
        return Err(e);
    }
    let busy = Busy {
        sim: sim_busy,
        render: render_busy,
        encode: encode_busy,
        video: video_busy,
    };
    Ok(ExportSummary {
        cancelled: control.is_cancelled() && start + results.written < range.end,
        adapter,
        sprites,
        ..summarise(opts, start, &results, &busy, began.elapsed().as_secs_f64())
    })
}

/// The time each stage was busy.
struct Busy {
    sim: Duration,
    render: Duration,
    encode: Duration,
    video: Duration,
}

/// The summary of an export that wrote `results` from frame `start` in `wall_s`
/// (not cancelled; adapter and sprites unnamed).
fn summarise(
    opts: &ExportOptions,
    start: u64,
    results: &Results,
    busy: &Busy,
    wall_s: f64,
) -> ExportSummary {
    let written = results.written;
    let per = |d: Duration| {
        if written > 0 {
            d.as_secs_f64() * 1e3 / written as f64
        } else {
            0.0
        }
    };
    ExportSummary {
        frames_total: opts.frame_count(),
        frames_written: written,
        first_frame: start,
        bytes_written: results.bytes + results.video_bytes,
        video_bytes: results.video_bytes,
        wall_s,
        frames_per_s: if wall_s > 0.0 {
            written as f64 / wall_s
        } else {
            0.0
        },
        sim_ms_per_frame: per(busy.sim),
        render_ms_per_frame: per(busy.render),
        encode_ms_per_frame: if opts.write_frames {
            per(busy.encode)
        } else {
            0.0
        },
        video_ms_per_frame: per(busy.video),
        encoder_threads: opts.encoder_threads.max(1),
        ..ExportSummary::default()
    }
}

/// What a stage reports as it goes.
#[derive(Clone, Copy, Debug)]
pub(super) enum Written {
    /// A frame file of this many bytes.
    File(u64),
    /// A frame handed to ffmpeg.
    VideoFrame,
    /// The finished video, of this many bytes.
    Video(u64),
}

/// A stage's report, or the error that stopped it.
pub(super) type StageResult = Result<Written, ExportError>;

/// The first frame this run writes: the range's first, or with `--resume` after the
/// last complete frame (the temp files of a killed run are incomplete by construction
/// and are removed), refusing a directory that already holds frames of the range.
fn first_frame_to_write(opts: &ExportOptions) -> Result<u64, ExportError> {
    let range = opts.frames_to_write();
    let start = if !opts.write_frames {
        range.start
    } else if opts.resume {
        first_missing_frame(opts)
    } else {
        if let Some(k) = range.clone().find(|&k| opts.frame_path(k).exists()) {
            return Err(ExportError::FramesExist {
                path: opts.out_dir.clone(),
                first: opts.frame_name(k),
            });
        }
        range.start
    };
    opts.validate(start)?;
    if opts.write_frames {
        for k in start..range.end {
            let _ = std::fs::remove_file(opts.temp_path(k));
        }
    }
    Ok(start)
}

/// Frames, frames/s and ETA on stderr (hidden without `progress`).
fn progress_bar(progress: bool, range: std::ops::Range<u64>, start: u64) -> indicatif::ProgressBar {
    let bar = if progress {
        indicatif::ProgressBar::new(range.end - range.start)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40.cyan/blue}] {pos}/{len} frames  {per_sec}  ETA {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(start - range.start);
    bar.reset_eta();
    bar
}

/// A named stage thread; it returns the time it was busy.
fn spawn_stage(
    name: String,
    f: impl FnOnce() -> Duration + Send + 'static,
) -> Result<std::thread::JoinHandle<Duration>, ExportError> {
    std::thread::Builder::new()
        .name(name.clone())
        .spawn(f)
        .map_err(|_| ExportError::Thread(name))
}

/// Stage 1: the simulation, in a pool of its own (joined when this stage ends), every
/// frame's particles sent to the render stage in order. Frames before `start` are
/// simulated (the same bits as an uninterrupted run) but not sent.
fn simulation_stage<S, F>(
    opts: &ExportOptions,
    start: u64,
    make_source: F,
    frames: &Sender<FrameData>,
    done: &Sender<StageResult>,
    stop: &ExportControl,
) -> Duration
where
    S: FrameSource,
    F: FnOnce() -> Result<S, ExportError> + Send,
{
    let pool = match JoinedPool::new("sim-worker", opts.sim_threads, |_| {}) {
        Ok(pool) => pool,
        Err(e) => {
            let _ = done.send(Err(ExportError::Thread(e.to_string())));
            return Duration::ZERO;
        }
    };
    pool.install(move || {
        let mut busy = Duration::ZERO;
        if let Err(e) = simulate_frames(opts, start, make_source, frames, stop, &mut busy) {
            let _ = done.send(Err(e));
        }
        busy
    })
}

/// The loop of [`simulation_stage`]; `busy` gathers the time spent simulating.
fn simulate_frames<S, F>(
    opts: &ExportOptions,
    start: u64,
    make_source: F,
    frames: &Sender<FrameData>,
    stop: &ExportControl,
    busy: &mut Duration,
) -> Result<(), ExportError>
where
    S: FrameSource,
    F: FnOnce() -> Result<S, ExportError>,
{
    let t0 = Instant::now();
    let source = make_source();
    *busy += t0.elapsed();
    let mut source = source?;
    for k in 0..opts.frames_to_write().end {
        if stop.is_cancelled() {
            break;
        }
        let t0 = Instant::now();
        let frame_time = opts.frame_time(k);
        apply_show_events(&mut source, opts.frame_events(k))?;
        source.advance_past(frame_time)?;
        if k < start {
            *busy += t0.elapsed();
            continue;
        }
        let mut frame = FrameData {
            index: k,
            time: frame_time,
            ..FrameData::default()
        };
        let quantity = match opts.plan {
            Some(_) => opts.frame_settings(k).color_quantity,
            None => opts.settings.color_quantity,
        };
        let request = FrameRequest {
            time: frame_time,
            quantity,
        };
        source.fill(request, &mut frame)?;
        *busy += t0.elapsed();
        if frames.send(frame).is_err() {
            break; // the render stage stopped (and reported why)
        }
    }
    Ok(())
}

/// Stage 3 (one of several threads): frame file encode (PNG or EXR) and atomic write.
fn encode_stage(
    opts: &ExportOptions,
    size: [u32; 2],
    pixels: &Receiver<(u64, Arc<Pixels>)>,
    done: &Sender<StageResult>,
) -> Duration {
    let mut busy = Duration::ZERO;
    for (k, p) in pixels.iter() {
        let t0 = Instant::now();
        let encoded = match (opts.frame_format, p.as_ref()) {
            (FrameFormat::Exr(samples), Pixels::Linear(v)) => encode_exr(k + 1, size, v, samples),
            (_, p) => encode_png(k + 1, size, p),
        };
        let result = encoded.and_then(|bytes| {
            write_atomically(&opts.temp_path(k), &opts.frame_path(k), &bytes)
                .map(|()| Written::File(bytes.len() as u64))
        });
        busy += t0.elapsed();
        let failed = result.is_err();
        if done.send(result).is_err() || failed {
            break;
        }
    }
    busy
}

/// Starts the video stage's thread (`vplanet-export-video`).
fn spawn_video(
    job: VideoJob,
    pixels: Receiver<(u64, Arc<Pixels>)>,
    done: Sender<StageResult>,
    stop: ExportControl,
) -> Result<std::thread::JoinHandle<Duration>, ExportError> {
    spawn_stage("vplanet-export-video".into(), move || {
        job.run(&pixels, &done, &stop)
    })
}

/// The video stage's work: ffmpeg started on the stage's thread, fed the frames of
/// `frames` in order, and finished only when every one of them came (else the hidden
/// file is removed).
struct VideoJob {
    ffmpeg: Ffmpeg,
    spec: super::video::VideoSpec,
    size_px: [u32; 2],
    fps: f64,
    bit_depth: u8,
    frames: std::ops::Range<u64>,
}

impl VideoJob {
    fn run(
        self,
        pixels: &Receiver<(u64, Arc<Pixels>)>,
        done: &Sender<StageResult>,
        stop: &ExportControl,
    ) -> Duration {
        let mut busy = Duration::ZERO;
        let t0 = Instant::now();
        let started = VideoWriter::start(
            &self.ffmpeg,
            &self.spec,
            self.size_px,
            self.fps,
            self.bit_depth,
        );
        busy += t0.elapsed();
        let mut writer = match started {
            Ok(w) => w,
            Err(e) => {
                let _ = done.send(Err(e));
                return busy;
            }
        };
        let mut next = self.frames.start;
        for (k, p) in pixels.iter() {
            let t0 = Instant::now();
            let result = if k == next {
                writer.write_frame(&p)
            } else {
                Err(ExportError::Thread(format!(
                    "vplanet-export-video (frame {} came before {})",
                    k + 1,
                    next + 1
                )))
            };
            busy += t0.elapsed();
            let failed = result.is_err();
            if done.send(result.map(|()| Written::VideoFrame)).is_err() || failed {
                return busy;
            }
            next += 1;
        }
        if next < self.frames.end || stop.is_cancelled() {
            return busy; // dropping the writer removes the unfinished video
        }
        let t0 = Instant::now();
        let finished = writer.finish();
        busy += t0.elapsed();
        let _ = done.send(finished.map(Written::Video));
        busy
    }
}

/// Which reports move the progress bar and count as frames written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Counted {
    Frames,
    VideoFrames,
}

/// What the stages reported.
struct Results {
    written: u64,
    bytes: u64,
    video_bytes: u64,
    first_error: Option<ExportError>,
}

/// Counts the frames written and their bytes until every stage has ended; the first
/// error cancels the export and is returned.
fn collect_results(
    done: &Receiver<StageResult>,
    bar: &indicatif::ProgressBar,
    control: &ExportControl,
    counted: Counted,
) -> Results {
    let mut r = Results {
        written: 0,
        bytes: 0,
        video_bytes: 0,
        first_error: None,
    };
    for result in done.iter() {
        let frame = match result {
            Ok(Written::File(b)) => {
                r.bytes += b;
                counted == Counted::Frames
            }
            Ok(Written::VideoFrame) => counted == Counted::VideoFrames,
            Ok(Written::Video(b)) => {
                r.video_bytes = b;
                false
            }
            Err(e) => {
                control.cancel();
                r.first_error.get_or_insert(e);
                false
            }
        };
        if frame {
            r.written += 1;
            bar.inc(1);
        }
    }
    r
}

/// A show's simulation actions before a frame: each at its own simulation
/// time, in key order.
fn apply_show_events<S: FrameSource>(
    source: &mut S,
    events: &[crate::show::ScheduledAction],
) -> Result<(), ExportError> {
    for event in events {
        if let Some(time) = event.advance_past {
            source.advance_past(time)?;
        }
        source.act(&event.action)?;
    }
    Ok(())
}
