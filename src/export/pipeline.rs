//! The export pipeline: simulation thread -> render thread -> parallel PNG encoders,
//! joined by bounded channels so the slowest stage sets the pace.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};

use super::dome_output::DomeOutput;
use super::png_out::{Pixels, encode_png, write_atomically};
use super::source::{FrameData, FrameRequest, FrameSource, SimSource};
use super::{ExportError, ExportOptions};
use crate::render::{
    DomeRenderer, GpuContext, OffscreenTarget, ParticleSet, Scene, format_for_bit_depth,
};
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
    /// Bytes of PNG written by this run.
    pub bytes_written: u64,
    /// Wall-clock time of the pipeline, seconds (after validation and GPU setup).
    pub wall_s: f64,
    /// Frames written per wall-clock second.
    pub frames_per_s: f64,
    /// Simulation busy time per frame written (including frames simulated but skipped
    /// on resume), milliseconds.
    pub sim_ms_per_frame: f64,
    /// Render + readback busy time per frame, milliseconds.
    pub render_ms_per_frame: f64,
    /// PNG encode + write busy time per frame (one thread), milliseconds.
    pub encode_ms_per_frame: f64,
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
            .max(encode);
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

/// The first frame index (0-based) whose file is missing in the output directory
/// (`frame_count` when all exist).
pub fn first_missing_frame(opts: &ExportOptions) -> u64 {
    (0..opts.frame_count())
        .find(|&k| !opts.frame_path(k).is_file())
        .unwrap_or(opts.frame_count())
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
    let total = opts.frame_count();
    let start = first_frame_to_write(opts)?;
    let gpu = GpuContext::new_headless()?;
    let adapter = gpu.adapter_summary();
    if progress {
        eprintln!("vplanet export: adapter {adapter}");
    }
    let format = format_for_bit_depth(&gpu.adapter, &gpu.device, opts.bit_depth)?;
    let size = opts.frame_size_px();
    let target = OffscreenTarget::new(&gpu.device, size, format)?;
    // The dome renderer and what draws after it (warp, 360° resampling).
    let (mut renderer, output) = DomeOutput::new(&gpu, opts, format)?;
    renderer.set_settings(opts.settings.clone())?;
    let sprites = renderer.sprites_in_use(&gpu.device, size).to_string();
    if progress {
        eprintln!("vplanet export: sprites {sprites}");
    }
    let bar = progress_bar(progress, total, start);

    let (frame_tx, frame_rx) = bounded::<FrameData>(QUEUE_DEPTH);
    let (pixel_tx, pixel_rx) = bounded::<(u64, Pixels)>(QUEUE_DEPTH);
    let (done_tx, done_rx) = bounded::<StageResult>(QUEUE_DEPTH * 4);
    let began = Instant::now();
    let sim = spawn_stage("vplanet-export-sim".into(), {
        let (opts, done, stop) = (opts.clone(), done_tx.clone(), control.clone());
        move || simulation_stage(&opts, start, make_source, &frame_tx, &done, &stop)
    })?;
    let render = spawn_stage("vplanet-export-render".into(), {
        let stage = RenderStage {
            gpu,
            renderer,
            output,
            target,
        };
        let (opts, done, stop) = (opts.clone(), done_tx.clone(), control.clone());
        move || stage.run(&opts, &frame_rx, &pixel_tx, &done, &stop)
    })?;
    let mut encoders = Vec::new();
    for i in 0..opts.encoder_threads.max(1) {
        let (rx, tx, opts) = (pixel_rx.clone(), done_tx.clone(), opts.clone());
        encoders.push(spawn_stage(format!("vplanet-export-png-{i}"), move || {
            encode_stage(&opts, size, &rx, &tx)
        })?);
    }
    drop(pixel_rx);
    drop(done_tx);

    let (written, bytes, first_error) = collect_results(&done_rx, &bar, control);
    let join = |h: std::thread::JoinHandle<Duration>, name: &str| {
        h.join().map_err(|_| ExportError::Thread(name.to_owned()))
    };
    let sim_busy = join(sim, "vplanet-export-sim")?;
    let render_busy = join(render, "vplanet-export-render")?;
    let mut encode_busy = Duration::ZERO;
    for h in encoders {
        encode_busy += join(h, "vplanet-export-png")?;
    }
    bar.finish_and_clear();
    if let Some(e) = first_error {
        return Err(e);
    }
    let wall_s = began.elapsed().as_secs_f64();
    let per = |d: Duration| {
        if written > 0 {
            d.as_secs_f64() * 1e3 / written as f64
        } else {
            0.0
        }
    };
    Ok(ExportSummary {
        frames_total: total,
        frames_written: written,
        first_frame: start,
        bytes_written: bytes,
        wall_s,
        frames_per_s: if wall_s > 0.0 {
            written as f64 / wall_s
        } else {
            0.0
        },
        sim_ms_per_frame: per(sim_busy),
        render_ms_per_frame: per(render_busy),
        encode_ms_per_frame: per(encode_busy),
        encoder_threads: opts.encoder_threads.max(1),
        cancelled: control.is_cancelled() && start + written < total,
        adapter,
        sprites,
    })
}

/// What a stage reports for each frame it finishes: the frame index and the bytes
/// written (encoders), or the error that stopped it.
type StageResult = Result<(u64, u64), ExportError>;

/// The first frame this run writes: after the last complete frame with `--resume`
/// (the temp files of a killed run are incomplete by construction and are removed),
/// else 0, refusing a directory that already holds frames of this export.
fn first_frame_to_write(opts: &ExportOptions) -> Result<u64, ExportError> {
    let total = opts.frame_count();
    let start = if opts.resume {
        first_missing_frame(opts)
    } else {
        if let Some(k) = (0..total).find(|&k| opts.frame_path(k).exists()) {
            return Err(ExportError::FramesExist {
                path: opts.out_dir.clone(),
                first: opts.frame_name(k),
            });
        }
        0
    };
    opts.validate(start)?;
    for k in start..total {
        let _ = std::fs::remove_file(opts.temp_path(k));
    }
    Ok(start)
}

/// Frames, frames/s and ETA on stderr (hidden without `progress`).
fn progress_bar(progress: bool, total: u64, start: u64) -> indicatif::ProgressBar {
    let bar = if progress {
        indicatif::ProgressBar::new(total)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40.cyan/blue}] {pos}/{len} frames  {per_sec}  ETA {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(start);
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
    for k in 0..opts.frame_count() {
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

/// Stage 2's GPU state, owned by the render thread and dropped there.
struct RenderStage {
    gpu: GpuContext,
    renderer: DomeRenderer,
    output: DomeOutput,
    target: OffscreenTarget,
}

impl RenderStage {
    /// Renders and reads back every frame the simulation sends, in order.
    fn run(
        mut self,
        opts: &ExportOptions,
        frames: &Receiver<FrameData>,
        pixels: &Sender<(u64, Pixels)>,
        done: &Sender<StageResult>,
        stop: &ExportControl,
    ) -> Duration {
        let mut busy = Duration::ZERO;
        for frame in frames.iter() {
            if stop.is_cancelled() {
                break;
            }
            let t0 = Instant::now();
            let result = render_frame(
                &self.gpu,
                &mut self.renderer,
                &mut self.output,
                &self.target,
                opts,
                &frame,
            );
            busy += t0.elapsed();
            match result {
                Ok(p) => {
                    if pixels.send((frame.index, p)).is_err() {
                        break;
                    }
                }
                Err(e) => {
                    let _ = done.send(Err(e));
                    break;
                }
            }
        }
        // GPU teardown on this thread, in dependency order, before it is joined:
        // resources first, then the context (device, adapter, instance).
        let Self {
            gpu,
            renderer,
            output,
            target,
        } = self;
        drop(output);
        drop(renderer);
        drop(target);
        drop(gpu);
        busy
    }
}

/// Stage 3 (one of several threads): PNG encode and atomic write.
fn encode_stage(
    opts: &ExportOptions,
    size: [u32; 2],
    pixels: &Receiver<(u64, Pixels)>,
    done: &Sender<StageResult>,
) -> Duration {
    let mut busy = Duration::ZERO;
    for (k, p) in pixels.iter() {
        let t0 = Instant::now();
        let result = encode_png(k + 1, size, &p).and_then(|bytes| {
            write_atomically(&opts.temp_path(k), &opts.frame_path(k), &bytes)
                .map(|()| (k, bytes.len() as u64))
        });
        busy += t0.elapsed();
        let failed = result.is_err();
        if done.send(result).is_err() || failed {
            break;
        }
    }
    busy
}

/// Counts the frames written and their bytes until every stage has ended; the first
/// error cancels the export and is returned.
fn collect_results(
    done: &Receiver<StageResult>,
    bar: &indicatif::ProgressBar,
    control: &ExportControl,
) -> (u64, u64, Option<ExportError>) {
    let mut first_error = None;
    let (mut written, mut bytes) = (0u64, 0u64);
    for result in done.iter() {
        match result {
            Ok((_, b)) => {
                written += 1;
                bytes += b;
                bar.inc(1);
            }
            Err(e) => {
                control.cancel();
                first_error.get_or_insert(e);
            }
        }
    }
    (written, bytes, first_error)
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

/// Uploads, renders and reads back one frame.
fn render_frame(
    gpu: &GpuContext,
    renderer: &mut DomeRenderer,
    output: &mut DomeOutput,
    target: &OffscreenTarget,
    opts: &ExportOptions,
    frame: &FrameData,
) -> Result<Pixels, ExportError> {
    renderer.set_settings(opts.frame_settings(frame.index))?;
    renderer.set_caption(opts.frame_caption(frame.index).as_ref())?;
    renderer.set_scene(Scene::from_box_size(frame.box_size));
    let nonempty = |v: &[f32]| v.len() == frame.x.len() && !v.is_empty();
    renderer.upload_particles(
        &gpu.device,
        &gpu.queue,
        &ParticleSet {
            x: &frame.x,
            y: &frame.y,
            z: &frame.z,
            quantity: nonempty(&frame.quantity).then_some(frame.quantity.as_slice()),
            density: nonempty(&frame.density).then_some(frame.density.as_slice()),
            particle_type: (frame.particle_type.len() == frame.x.len()
                && !frame.particle_type.is_empty())
            .then_some(frame.particle_type.as_slice()),
        },
    )?;
    output.render(gpu, renderer, target)?;
    Ok(if opts.bit_depth == 8 {
        Pixels::Rgba8(target.read_rgba8(&gpu.device, &gpu.queue)?)
    } else {
        Pixels::Rgba16(target.read_rgba16(&gpu.device, &gpu.queue)?)
    })
}
