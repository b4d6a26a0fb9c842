//! `vplanet export` (numbered domemaster PNG or EXR frames, a video through ffmpeg, a
//! range of frames; `--check` verifies a frame directory) and `vplanet bench-render`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use vplanet::export::exr_out::ExrSamples;
use vplanet::export::{ExportOptions, bench, run_export};
use vplanet::render::DomeSettings;

use super::SimArgs;

/// Arguments of `vplanet export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    sim: SimArgs,
    #[command(flatten)]
    explore: super::explore::ExploreFlags,
    /// Output directory of the frames (created when missing). Optional with --video.
    #[arg(long, value_name = "DIR", required_unless_present_any = ["video", "check"])]
    out: Option<PathBuf>,
    /// Frame files: png (sRGB, --bit-depth 8 or 16), exr (linear light in half floats,
    /// with the column density as the channel Sigma), exr-float (32-bit floats).
    #[arg(long, value_name = "FORMAT", default_value = "png")]
    format: FormatArg,
    /// Only frames A to B (file numbers, 1-based, inclusive), byte-identical to those
    /// of the whole export: the simulation runs up to frame A first. For splitting a
    /// show across machines (docs/rendering.md).
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// A video of the frames through the system's ffmpeg (.mp4, .mov or .mkv); with
    /// --out the frames are written too.
    #[arg(long, value_name = "FILE")]
    video: Option<PathBuf>,
    /// Video codec: h264, hevc, prores (ProRes 4444) or ffv1 (lossless). Default: h264
    /// for .mp4, prores for .mov, ffv1 for .mkv.
    #[arg(long, value_name = "CODEC", requires = "video")]
    codec: Option<String>,
    /// Constant-rate factor of h264/hevc (0 ..= 51; default 18 and 20).
    #[arg(long, value_name = "N", requires = "video", allow_hyphen_values = true)]
    crf: Option<i64>,
    /// Verify a frame directory instead of exporting: every number present (1 to the
    /// last found, or --frames A..B, or the --duration x --fps count), each file
    /// decoded to the end, one size and bit depth; exits non-zero listing what is
    /// wrong. Uses --prefix.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "video", "show"])]
    check: Option<PathBuf>,
    /// File name prefix: PREFIX_00001.png, ...
    #[arg(long, default_value = "frame")]
    prefix: String,
    /// Frames per second of the show (1 ..= 240).
    #[arg(long, default_value_t = 30.0, allow_hyphen_values = true)]
    fps: f64,
    /// Length of the show, seconds (default: 10, or with --show the last key's time).
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Render a show script (docs/shows.md): a TOML file or a built-in name (see
    /// `vplanet shows`). Its keys drive the dome settings, the time scale and the
    /// simulation (restarts, presets, temperature); --preset, --set and --particles
    /// override the file's; --dome and --time-scale give the values before their first
    /// key.
    #[arg(long, value_name = "FILE|NAME", conflicts_with_all = ["orbit", "snapshots"])]
    show: Option<String>,
    /// Simulation time per second of show.
    #[arg(
        long,
        value_name = "SIM_TIME_PER_SECOND",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    time_scale: f64,
    /// Frame side in pixels (512 ..= 8192).
    #[arg(long, default_value_t = 4096, allow_hyphen_values = true)]
    size: i64,
    /// PNG bit depth (8 or 16).
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    bit_depth: i64,
    /// Continue after the last complete frame (byte-identical to an uninterrupted run).
    #[arg(long)]
    resume: bool,
    /// Camera orbit about the cloud, degrees per second of show.
    #[arg(
        long,
        value_name = "DEG_PER_S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    orbit: f64,
    /// Dome look: a TOML file of dome settings (aperture_deg, tilt_deg, exposure, ...;
    /// see docs/rendering.md). Missing keys take their defaults.
    #[arg(long, value_name = "FILE.toml")]
    dome: Option<PathBuf>,
    /// Projection: fisheye (domemaster), perspective, equirect (2:1 full sphere, --size
    /// is the height) or cubemap (3x2 faces: left front right / back up down, --size is
    /// the height). Default: the --dome file's, else fisheye.
    #[arg(long, value_name = "NAME")]
    projection: Option<ProjectionArg>,
    /// Spherical-mirror warp: a Paul Bourke .data mesh, or `mirror-16x9` (built in). The
    /// --size domemaster is drawn through it onto --projector-size frames.
    #[arg(long, value_name = "FILE.data")]
    warp: Option<vplanet::render::warp::WarpSource>,
    /// Projector frame size with --warp, WxH (e.g. 1920x1080).
    #[arg(long, value_name = "WxH")]
    projector_size: Option<String>,
    /// Play a snapshot sequence instead of simulating: directories and/or HDF5 files in
    /// the GADGET-4/SWIFT/AREPO layout (multi-file snapshots by any part). Types 0 (gas),
    /// 1 (dark matter) and 4 (stars), each in its own colour, positions interpolated
    /// between snapshots; show time 0 is the first snapshot, --time-scale is snapshot
    /// time per second of show. Damaged snapshots are reported and skipped.
    #[arg(long, value_name = "DIR_OR_FILES", num_args = 1..)]
    snapshots: Vec<PathBuf>,
    /// Start the simulation from a restart file (a snapshot `vplanet run
    /// --snapshot-every` wrote) instead of the preset's initial state: its stored preset
    /// and state, continued bit-identically, so with --frames A..B a late range need
    /// not simulate the show from t = 0. Frame A must show a time at or after the
    /// file's.
    #[arg(long, value_name = "FILE.hdf5", conflicts_with_all = ["show", "snapshots", "check"])]
    restart: Option<PathBuf>,
    /// With --snapshots: keep about this many particles (a deterministic subsample by
    /// ParticleIDs, the same particles in every snapshot).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 2_000_000,
        allow_hyphen_values = true
    )]
    max_particles: i64,
    /// With --snapshots: length unit in cm where the files carry no UnitLength_in_cm.
    #[arg(long, value_name = "CM", allow_hyphen_values = true)]
    unit_length_cm: Option<f64>,
    /// With --snapshots: mass unit in g where the files carry no UnitMass_in_g.
    #[arg(long, value_name = "G", allow_hyphen_values = true)]
    unit_mass_g: Option<f64>,
    /// With --snapshots: velocity unit in cm/s where the files carry no
    /// UnitVelocity_in_cm_per_s.
    #[arg(long, value_name = "CM_PER_S", allow_hyphen_values = true)]
    unit_velocity_cm_per_s: Option<f64>,
}

/// `--format` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum FormatArg {
    Png,
    Exr,
    ExrFloat,
}

/// `--frames A..B` (also `A-B`).
fn parse_frames(s: &str) -> Result<[u64; 2]> {
    s.split_once("..")
        .or_else(|| s.split_once('-'))
        .and_then(|(a, b)| Some([a.trim().parse().ok()?, b.trim().parse().ok()?]))
        .ok_or_else(|| anyhow::anyhow!("--frames {s}: expected A..B, frame numbers (e.g. 1..300)"))
}

/// `vplanet export --check DIR`.
fn check(dir: &std::path::Path, a: &ExportArgs) -> Result<()> {
    let expected = match (&a.frames, a.duration) {
        (Some(f), _) => {
            let [first, last] = parse_frames(f)?;
            Some(first..=last)
        }
        (None, Some(d)) => Some(1..=(a.fps * d).round().max(0.0) as u64),
        (None, None) => None,
    };
    let report = vplanet::export::check::check_frames(dir, &a.prefix, expected)
        .with_context(|| format!("--check {}: cannot read the directory", dir.display()))?;
    println!("{report}");
    if !report.is_ok() {
        anyhow::bail!("--check {}: the frames are not complete", dir.display());
    }
    Ok(())
}

/// `--video`, `--codec`, `--crf`.
fn video_spec(a: &ExportArgs) -> Result<Option<vplanet::export::video::VideoSpec>> {
    use vplanet::export::video::{VideoCodec, VideoSpec};
    let Some(path) = &a.video else {
        return Ok(None);
    };
    let codec = match &a.codec {
        None => None,
        Some(c) => Some(c.parse::<VideoCodec>().map_err(|_| {
            anyhow::anyhow!(
                "--codec {c}: unknown codec (allowed: {})",
                <VideoCodec as strum::VariantNames>::VARIANTS.join(", ")
            )
        })?),
    };
    let crf = match a.crf {
        None => None,
        Some(n) => Some(
            u8::try_from(n)
                .ok()
                .filter(|n| vplanet::export::video::CRF_RANGE.contains(n))
                .ok_or_else(|| anyhow::anyhow!("--crf {n}: allowed 0 ..= 51"))?,
        ),
    };
    Ok(Some(VideoSpec {
        path: path.clone(),
        codec,
        crf,
    }))
}

/// `--projection` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ProjectionArg {
    Fisheye,
    Perspective,
    Equirect,
    Cubemap,
}

/// `WxH` in pixels.
fn parse_size(flag: &str, s: &str) -> Result<[u32; 2]> {
    s.split_once(['x', 'X'])
        .and_then(|(w, h)| Some([w.trim().parse().ok()?, h.trim().parse().ok()?]))
        .ok_or_else(|| anyhow::anyhow!("{flag} {s}: expected WxH in pixels, e.g. 1920x1080"))
}

fn to_u32(flag: &str, v: i64, allowed: &str) -> Result<u32> {
    u32::try_from(v).map_err(|_| anyhow::anyhow!("{flag} {v}: allowed {allowed}"))
}

pub fn run(a: &ExportArgs) -> Result<()> {
    if let Some(dir) = &a.check {
        return check(dir, a);
    }
    let settings = match &a.dome {
        None => DomeSettings::default(),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("--dome {}: cannot read", path.display()))?;
            DomeSettings::from_toml_strict(&text)
                .map_err(|e| anyhow::anyhow!("--dome {}: {e}", path.display()))?
        }
    };
    let mut settings = settings;
    let panorama = match a.projection {
        None => None,
        Some(ProjectionArg::Fisheye) => {
            settings.projection = vplanet::render::Projection::Fisheye;
            None
        }
        Some(ProjectionArg::Perspective) => {
            settings.projection = vplanet::render::Projection::Perspective;
            None
        }
        Some(ProjectionArg::Equirect) => Some(vplanet::render::panorama::PanoramaKind::Equirect),
        Some(ProjectionArg::Cubemap) => Some(vplanet::render::panorama::PanoramaKind::Cubemap),
    };
    let projector_size_px = match &a.projector_size {
        Some(s) => Some(parse_size("--projector-size", s)?),
        None => None,
    };
    let mut overrides = a.sim.set.clone();
    if let Some(n) = &a.sim.particles {
        overrides.push(format!("simulation.particles={n}"));
    }
    let show = match &a.show {
        None => None,
        Some(name) => Some(
            vplanet::show::Show::load(
                name,
                vplanet::show::Base {
                    settings: settings.clone(),
                    time_scale: a.time_scale,
                    ..vplanet::show::Base::default()
                },
            )
            .map_err(|e| anyhow::anyhow!("--show {e}"))?,
        ),
    };
    let duration_s = match (&show, a.duration) {
        (_, Some(d)) => d,
        (Some(show), None) => show.duration_s(),
        (None, None) => 10.0,
    };
    let frame_format = match a.format {
        FormatArg::Png => vplanet::export::FrameFormat::Png,
        FormatArg::Exr => vplanet::export::FrameFormat::Exr(ExrSamples::Half),
        FormatArg::ExrFloat => vplanet::export::FrameFormat::Exr(ExrSamples::Float),
    };
    let frame_numbers = a.frames.as_deref().map(parse_frames).transpose()?;
    let opts = ExportOptions {
        preset: a.sim.preset.clone(),
        overrides,
        out_dir: a.out.clone().unwrap_or_default(),
        write_frames: a.out.is_some(),
        frame_format,
        frame_numbers,
        video: video_spec(a)?,
        prefix: a.prefix.clone(),
        fps: a.fps,
        duration_s,
        time_scale: a.time_scale,
        size_px: to_u32("--size", a.size, "512 ..= 8192")?,
        bit_depth: u8::try_from(a.bit_depth)
            .map_err(|_| anyhow::anyhow!("--bit-depth {}: allowed 8 or 16", a.bit_depth))?,
        resume: a.resume,
        orbit_deg_per_s: a.orbit,
        settings,
        panorama,
        warp: a.warp.clone(),
        projector_size_px,
        ..ExportOptions::default()
    };
    let summary = if a.explore.wanted() {
        export_explorer(opts.clone(), a)?
    } else if let Some(show) = &show {
        export_show(show, opts.clone(), a)?
    } else if let Some(path) = &a.restart {
        export_from_restart(path, opts.clone(), a)?
    } else if a.snapshots.is_empty() {
        // The export's simulation thread runs in its own pool of this many workers.
        let opts = ExportOptions {
            sim_threads: a.sim.thread_count()?,
            ..opts.clone()
        };
        run_export(&opts, true)?
    } else {
        super::snapshots::export(
            opts.clone(),
            &super::snapshots::SnapshotExportArgs {
                inputs: a.snapshots.clone(),
                max_particles: a.max_particles,
                unit_length_cm: a.unit_length_cm,
                unit_mass_g: a.unit_mass_g,
                unit_velocity_cm_per_s: a.unit_velocity_cm_per_s,
                sim_flags_given: !a.sim.set.is_empty()
                    || a.sim.particles.is_some()
                    || a.sim.preset != vplanet::sim::config::DEFAULT_PRESET,
            },
        )?
    };
    print_summary(&summary, &opts);
    Ok(())
}

/// The export's closing line: what was written where, and each stage's cost.
fn print_summary(summary: &vplanet::export::ExportSummary, opts: &ExportOptions) {
    let place = match (&opts.video, opts.write_frames) {
        (Some(v), true) => format!("{} and {}", opts.out_dir.display(), v.path.display()),
        (Some(v), false) => v.path.display().to_string(),
        (None, _) => opts.out_dir.display().to_string(),
    };
    eprintln!(
        "wrote {} of {} frames to {} ({:.1} MiB) in {:.1} s: {:.2} frames/s (slowest stage alone: {:.2}); per frame: sim {:.0} ms, render {:.0} ms, files {:.0} ms x {} threads, video {:.0} ms [{}]",
        summary.frames_written,
        summary.frames_total,
        place,
        summary.bytes_written as f64 / (1 << 20) as f64,
        summary.wall_s,
        summary.frames_per_s,
        summary.slowest_stage_frames_per_s(),
        summary.sim_ms_per_frame,
        summary.render_ms_per_frame,
        summary.encode_ms_per_frame,
        summary.encoder_threads,
        summary.video_ms_per_frame,
        summary.adapter
    );
}

/// Whether `--preset` was on the command line (its default cannot tell "not given"
/// from "the default given"; a show's own preset yields only to a given one).
pub(super) fn preset_flag_given() -> bool {
    std::env::args_os().any(|a| {
        let a = a.to_string_lossy();
        a == "--preset" || a.starts_with("--preset=")
    })
}

/// `vplanet export --restart FILE`: the restart file's preset and state, refused before
/// any work when the first frame to write shows a time before the file's.
fn export_from_restart(
    path: &std::path::Path,
    mut opts: ExportOptions,
    a: &ExportArgs,
) -> Result<vplanet::export::ExportSummary> {
    if !a.sim.set.is_empty() || a.sim.particles.is_some() || preset_flag_given() {
        anyhow::bail!(
            "--restart {}: the preset comes from the snapshot; --preset, --set and \
             --particles are not allowed with it",
            path.display()
        );
    }
    let restart = super::snapshots::Restart::read(path)?;
    opts.preset = restart.preset().source_name.clone();
    opts.sim_threads = a.sim.thread_count()?;
    opts.validate_values()?;
    let first = if opts.resume && opts.write_frames {
        vplanet::export::first_missing_frame(&opts)
    } else {
        opts.frames_to_write().start
    };
    let start_time = restart.output_time();
    if first < opts.frames_to_write().end && opts.frame_time(first) < start_time {
        let earliest = (0..opts.frame_count())
            .find(|&k| opts.frame_time(k) >= start_time)
            .map_or("none of this export's".into(), |k| (k + 1).to_string());
        anyhow::bail!(
            "--restart {}: the file is at t = {start_time}, after frame {} (t = {}); \
             allowed: --frames starting at frame {earliest} or later",
            path.display(),
            first + 1,
            opts.frame_time(first)
        );
    }
    let file = path.to_path_buf();
    Ok(vplanet::export::run_export_with_source(
        &opts,
        true,
        &vplanet::export::ExportControl::new(),
        move || {
            let sim = restart.into_simulation().map_err(|e| {
                vplanet::export::ExportError::Source(format!("--restart {}: {e:#}", file.display()))
            })?;
            Ok(vplanet::export::SimSource::from_simulation(sim))
        },
    )?)
}

/// `vplanet export --explore`: every run's preset loaded and the layout checked before
/// the output directory is touched; then the export of the runs side by side.
fn export_explorer(
    mut opts: ExportOptions,
    a: &ExportArgs,
) -> Result<vplanet::export::ExportSummary> {
    for (given, flag) in [
        (a.show.is_some(), "--show"),
        (!a.snapshots.is_empty(), "--snapshots"),
        (a.restart.is_some(), "--restart"),
        (a.orbit != 0.0, "--orbit"),
        (a.warp.is_some(), "--warp"),
        (a.projection.is_some(), "--projection"),
    ] {
        if given {
            anyhow::bail!(
                "--explore: {flag} is not allowed with it (the explorer draws its own fisheye of several runs)"
            );
        }
    }
    let runs = a.explore.runs(&a.sim.preset, &opts.overrides)?;
    opts.explorer_layout = a.explore.layout()?;
    opts.sim_threads = a.sim.thread_count()?;
    opts.validate_values()?;
    eprintln!(
        "vplanet export --explore: {} runs ({}), stepped in turn on one pool",
        runs.len(),
        runs.iter()
            .map(|r| r.label.replace('\n', " "))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(vplanet::export::run_export_with_source(
        &opts,
        true,
        &vplanet::export::ExportControl::new(),
        move || {
            let ensemble = vplanet::sim::ensemble::Ensemble::from_runs(runs)?;
            Ok(vplanet::export::EnsembleSource::from_ensemble(ensemble))
        },
    )?)
}

/// `vplanet export --show`: every preset of the show loaded and the frames planned
/// before the output directory is touched; then the export of that plan.
fn export_show(
    show: &vplanet::show::Show,
    mut opts: ExportOptions,
    a: &ExportArgs,
) -> Result<vplanet::export::ExportSummary> {
    let cli_preset = preset_flag_given().then_some(a.sim.preset.as_str());
    let presets = show
        .load_presets(cli_preset, &opts.overrides)
        .map_err(|e| anyhow::anyhow!("--show {e}"))?;
    opts.validate_values()?;
    let plan = show.plan(&presets, opts.fps, opts.frame_count());
    opts.preset = presets.initial.source_name.clone();
    opts.plan = Some(std::sync::Arc::new(plan));
    opts.sim_threads = a.sim.thread_count()?;
    Ok(vplanet::export::run_export_of(
        &opts,
        (*presets.initial).clone(),
        true,
    )?)
}

/// Arguments of `vplanet bench-render`.
#[derive(Debug, Args)]
pub struct BenchRenderArgs {
    /// Particles of the synthetic cloud.
    #[arg(long, default_value_t = 1_000_000)]
    particles: usize,
    /// Frame sides to time, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1024u32, 2048, 4096])]
    sizes: Vec<u32>,
    /// Timed repetitions per size (after one warm-up).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Frames of the end-to-end export measurement (0 skips it).
    #[arg(long, default_value_t = 12)]
    export_frames: u32,
    /// Frame side of the end-to-end export and of the video encode timing.
    #[arg(long, default_value_t = 2048)]
    export_size: u32,
    /// Frames fed to each video codec through ffmpeg (0 skips the video timing).
    #[arg(long, default_value_t = 8)]
    video_frames: u32,
    /// Print the report as one JSON object (every median, per size, look and sprite
    /// path) instead of text.
    #[arg(long)]
    json: bool,
}

pub fn bench_render(a: &BenchRenderArgs) -> Result<()> {
    let report = bench::run(&bench::BenchOptions {
        particles: a.particles,
        sizes_px: a.sizes.clone(),
        repeats: a.repeats,
        export_frames: a.export_frames,
        export_size_px: a.export_size,
        video_frames: a.video_frames,
        ..bench::BenchOptions::default()
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("{report}");
    }
    Ok(())
}
