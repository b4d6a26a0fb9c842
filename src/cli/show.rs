//! `vplanet show` (and `vplanet` with no subcommand): the live show.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

use vplanet::app::{LiveShowOptions, ShowOptions, SimThreadOptions, SnapshotShowOptions};
use vplanet::render::output::OutputKind;

use super::SimArgs;

/// Options of the live show.
#[derive(Debug, Args, Clone)]
pub struct ShowArgs {
    #[command(flatten)]
    pub sim: SimArgs,
    /// Dome output in a normal window instead of fullscreen (testing).
    #[arg(long)]
    pub windowed: bool,
    /// Put the dome output fullscreen on monitor N (0-based; see the console's list).
    #[arg(long, value_name = "N")]
    pub dome_monitor: Option<usize>,
    /// One window: the operator panels over the dome view (H hides them).
    #[arg(long)]
    pub single_window: bool,
    /// Quit after N frames that show the simulation (counted from the first published
    /// state; smoke tests and benchmarks).
    #[arg(long, value_name = "N")]
    pub exit_after_frames: Option<u64>,
    /// Save dome.png and console.png (each window's own image) here on the last frame
    /// (needs --exit-after-frames).
    #[arg(long, value_name = "DIR")]
    pub screenshot_dir: Option<PathBuf>,
    /// Settings file (default: show.toml in the user's config directory, e.g.
    /// ~/.config/vplanet/show.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Neither read nor write a settings file.
    #[arg(long)]
    pub no_config: bool,
    /// Size of the windowed dome output (or of the single window), WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "800x800")]
    pub dome_size: String,
    /// Size of the console window, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "1280x800")]
    pub console_size: String,
    /// Draw at most N particles (a deterministic subsample; 0 = all). Default: the
    /// saved choice (200,000 on a software adapter the first time).
    #[arg(long, value_name = "N")]
    pub particle_budget: Option<usize>,
    /// Simulation time per real second (default: the saved choice, 0.5).
    #[arg(long, value_name = "RATE")]
    pub speed: Option<f64>,
    /// Write one CSV line per frame (frame time, dome render time, display and
    /// simulation time) to FILE.
    #[arg(long, value_name = "FILE")]
    pub frame_log: Option<PathBuf>,
    /// Debug: sleep MS milliseconds after every simulation step (a deliberately slow
    /// simulation, to check that frame pacing does not depend on it).
    #[arg(long, value_name = "MS", default_value_t = 0)]
    pub debug_sim_sleep_ms: u64,
    /// Play a snapshot sequence on the dome instead of simulating: directories and/or
    /// HDF5 files in the GADGET-4/SWIFT/AREPO layout (multi-file snapshots by any part;
    /// ours too). Types 0 (gas), 1 (dark matter) and 4 (stars), each in its own colour,
    /// positions interpolated between snapshots; --speed is snapshot time per second.
    /// Damaged snapshots are reported in the console and skipped.
    #[arg(long, value_name = "DIR_OR_FILES", num_args = 1..)]
    pub snapshots: Vec<PathBuf>,
    /// With --snapshots: keep about N particles (a deterministic subsample by
    /// ParticleIDs, the same particles in every snapshot). Default 2,000,000.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub max_particles: Option<i64>,
    /// With --snapshots: length unit in cm where the files carry no UnitLength_in_cm.
    #[arg(long, value_name = "CM", allow_hyphen_values = true)]
    pub unit_length_cm: Option<f64>,
    /// With --snapshots: mass unit in g where the files carry no UnitMass_in_g.
    #[arg(long, value_name = "G", allow_hyphen_values = true)]
    pub unit_mass_g: Option<f64>,
    /// With --snapshots: velocity unit in cm/s where the files carry no
    /// UnitVelocity_in_cm_per_s.
    #[arg(long, value_name = "CM_PER_S", allow_hyphen_values = true)]
    pub unit_velocity_cm_per_s: Option<f64>,
    /// Spherical-mirror warp of the dome window: a Paul Bourke .data mesh, or
    /// `mirror-16x9` (built in). The window shows the warped image at its own
    /// resolution (a projector-shaped window, e.g. 1920x1080 fullscreen).
    #[arg(long, value_name = "FILE.data")]
    pub warp: Option<vplanet::render::warp::WarpSource>,
    /// Dome window projection: fisheye (domemaster), perspective, equirect (the full
    /// sphere, best in a 2:1 window) or cubemap (3x2 faces, best in a 3:2 window).
    /// Default: the saved choice (fisheye or perspective).
    #[arg(long, value_name = "NAME")]
    pub projection: Option<ProjectionArg>,
    /// OSC show control on UDP [ADDR:]PORT (docs/osc.md). A bare port listens on
    /// 127.0.0.1 only; another address (e.g. 0.0.0.0:9000) only when given, and logged.
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub osc: Option<String>,
    /// Web remote on HTTP [ADDR:]PORT (docs/web.md): a touch page for a tablet or phone
    /// and a JSON API. A bare port listens on 127.0.0.1 only; any other address (e.g.
    /// 0.0.0.0:8090) only when given, and then every request needs the token
    /// (--web-token, or one generated and printed at start). 0 picks a free port.
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub web: Option<String>,
    /// With --web: the token every request must carry (Authorization: Bearer TOKEN, or
    /// ?token=TOKEN), 16 ..= 256 characters of A-Z a-z 0-9 - . _ ~. Default: none on
    /// loopback, else generated at start and printed.
    #[arg(long, value_name = "TOKEN", requires = "web")]
    pub web_token: Option<String>,
    /// Send the show's state to this OSC receiver (a Companion or QLab panel) on every
    /// change and at least 20 times a second (docs/osc.md, "Feedback"); repeatable,
    /// with --osc.
    #[arg(long, value_name = "HOST:PORT", requires = "osc")]
    pub osc_feedback: Vec<String>,
    /// With --show: the show clock follows an external clock (docs/show-control.md):
    /// `artnet` (ArtTimeCode on 0.0.0.0:6454, or `artnet=ADDR:PORT`), `mtc=DEVICE`
    /// (MIDI timecode from a raw MIDI device such as /dev/snd/midiC1D0) or `osc`
    /// (`/vplanet/show/time t`, with --osc).
    #[arg(long, value_name = "SOURCE")]
    pub chase: Option<String>,
    /// With --chase: seconds without time after which the source counts as lost
    /// (0.05 ..= 10).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 0.5,
        allow_hyphen_values = true
    )]
    pub chase_lost_after: f64,
    /// With --chase: what the show does when the source is lost: hold (the clock
    /// stands, the simulation pauses) or free-run (the clock runs on).
    #[arg(long, value_name = "hold|free-run", default_value = "hold")]
    pub chase_on_loss: String,
    /// Soak testing (hidden): restart the simulation every SECONDS (0.5 ..= 86400), as
    /// the operator's Restart does (`tests/cpu/live_soak.rs`, docs/reliability.md).
    #[arg(long, value_name = "SECONDS", hide = true)]
    pub soak_restart_every: Option<f64>,
    /// Play a show script live (docs/shows.md): a TOML file or a built-in name (see
    /// `vplanet shows`). Checked before any window opens; its preset and `set` apply,
    /// --preset, --set and --particles override them. The show stands by at 0 for Go
    /// (the console's show panel, or OSC /vplanet/show/go).
    #[arg(long, value_name = "FILE|NAME")]
    pub show: Option<String>,
    /// With --show: Go at once (as soon as the simulation's first state is shown).
    #[arg(long)]
    pub go: bool,
    /// Testing (hidden): with --show, append one line per key applied (its time, the
    /// frame's show time, the values drawn) to FILE.
    #[arg(long, value_name = "FILE", hide = true)]
    pub show_log: Option<PathBuf>,
    /// Testing (hidden): with --show, quit once the show time reaches SECONDS (after the
    /// frame's --screenshot-dir images).
    #[arg(long, value_name = "SECONDS", hide = true)]
    pub exit_after_show_s: Option<f64>,
    /// Testing (hidden): make one deliberate GPU validation error in frame N, to check
    /// that the operator is told (console banner, non-zero exit; `tests/gpu/app_window.rs`).
    #[arg(long, value_name = "N", hide = true)]
    pub debug_gpu_error_at_frame: Option<u64>,
}

/// `--projection` values of the live show.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ProjectionArg {
    /// The domemaster (angular fisheye).
    Fisheye,
    /// A flat perspective view.
    Perspective,
    /// Equirectangular, the full sphere.
    Equirect,
    /// Six cube faces in one 3x2 image.
    Cubemap,
}

/// The dome window's output stage and projection from `--warp` and `--projection`,
/// checked (the mesh read) before any window opens.
fn output_options(a: &ShowArgs) -> Result<(OutputKind, Option<vplanet::render::Projection>)> {
    use vplanet::render::Projection;
    use vplanet::render::panorama::PanoramaKind;
    let (panorama, projection) = match a.projection {
        None => (None, None),
        Some(ProjectionArg::Fisheye) => (None, Some(Projection::Fisheye)),
        Some(ProjectionArg::Perspective) => (None, Some(Projection::Perspective)),
        Some(ProjectionArg::Equirect) => (Some(PanoramaKind::Equirect), None),
        Some(ProjectionArg::Cubemap) => (Some(PanoramaKind::Cubemap), None),
    };
    let output = match (&a.warp, panorama) {
        (Some(w), Some(_)) => bail!(
            "--warp {w} with --projection {}: a warp needs the dome projection (allowed: \
             --projection fisheye with --warp)",
            a.projection
                .map(|p| format!("{p:?}").to_lowercase())
                .unwrap_or_default()
        ),
        (Some(w), None) => {
            if projection == Some(Projection::Perspective) {
                bail!(
                    "--warp {w} with --projection perspective: a warp needs the dome \
                     projection (allowed: --projection fisheye with --warp)"
                );
            }
            let mesh = w.load().map_err(|e| anyhow::anyhow!("--warp: {e}"))?;
            OutputKind::Warp(mesh)
        }
        (None, Some(k)) => OutputKind::Panorama(k),
        (None, None) => OutputKind::Direct,
    };
    // A warp draws a domemaster: the fisheye, whatever was saved.
    let projection = match output {
        OutputKind::Warp(_) => Some(Projection::Fisheye),
        _ => projection,
    };
    Ok((output, projection))
}

/// Default of `--max-particles` (as `vplanet export --snapshots`).
const DEFAULT_MAX_PARTICLES: i64 = 2_000_000;

/// Validates the snapshot flags (before any window opens): `None` without
/// `--snapshots`.
fn snapshot_options(a: &ShowArgs) -> Result<Option<SnapshotShowOptions>> {
    let units_given = [a.unit_length_cm, a.unit_mass_g, a.unit_velocity_cm_per_s]
        .iter()
        .any(Option::is_some);
    if a.snapshots.is_empty() {
        if let Some(n) = a.max_particles {
            bail!("--max-particles {n}: only with --snapshots DIR_OR_FILES");
        }
        if units_given {
            bail!(
                "--unit-length-cm, --unit-mass-g, --unit-velocity-cm-per-s: only with \
                 --snapshots DIR_OR_FILES"
            );
        }
        return Ok(None);
    }
    if !cfg!(feature = "snapshots") {
        bail!("--snapshots: this vplanet was built without the `snapshots` feature (HDF5)");
    }
    if a.sim.preset != vplanet::sim::config::DEFAULT_PRESET {
        bail!(
            "--snapshots: --preset {} does not apply when playing snapshots (give one or \
             the other)",
            a.sim.preset
        );
    }
    if let Some(s) = a.sim.set.first() {
        bail!("--snapshots: --set {s} does not apply when playing snapshots");
    }
    if let Some(n) = &a.sim.particles {
        bail!(
            "--snapshots: --particles {n} does not apply when playing snapshots (use \
             --max-particles N to thin the sequence)"
        );
    }
    if a.debug_sim_sleep_ms != 0 {
        bail!(
            "--snapshots: --debug-sim-sleep-ms {} does not apply when playing snapshots",
            a.debug_sim_sleep_ms
        );
    }
    for p in &a.snapshots {
        if !p.exists() {
            bail!(
                "--snapshots {}: no such file or directory (allowed: snapshot directories \
                 and HDF5 files, *.hdf5 / *.h5)",
                p.display()
            );
        }
        if p.is_dir() {
            let has_snapshot = std::fs::read_dir(p)
                .map_err(|e| anyhow::anyhow!("--snapshots {}: cannot list ({e})", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .any(|f| {
                    f.is_file()
                        && !f
                            .file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                        && f.extension().is_some_and(|x| x == "hdf5" || x == "h5")
                });
            if !has_snapshot {
                bail!(
                    "--snapshots {}: the directory holds no snapshot files (*.hdf5, *.h5)",
                    p.display()
                );
            }
        }
    }
    let (max_particles, fallback_units) = super::snapshots::check_playback_flags(
        a.max_particles.unwrap_or(DEFAULT_MAX_PARTICLES),
        [a.unit_length_cm, a.unit_mass_g, a.unit_velocity_cm_per_s],
    )?;
    Ok(Some(SnapshotShowOptions {
        inputs: a.snapshots.clone(),
        max_particles,
        fallback_units,
    }))
}

/// `--soak-restart-every SECONDS`: a period of 0.5 s ..= 1 day, simulations only.
fn soak_restart_every(a: &ShowArgs) -> Result<Option<Duration>> {
    let Some(s) = a.soak_restart_every else {
        return Ok(None);
    };
    if !(0.5..=86_400.0).contains(&s) {
        bail!("--soak-restart-every {s}: allowed 0.5 ..= 86400 seconds");
    }
    if !a.snapshots.is_empty() {
        bail!("--soak-restart-every: only for a simulation, not with --snapshots");
    }
    Ok(Some(Duration::from_secs_f64(s)))
}

fn parse_size(flag: &str, s: &str) -> Result<[u32; 2]> {
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    if let [w, h] = parts.as_slice()
        && let (Ok(w), Ok(h)) = (w.trim().parse::<u32>(), h.trim().parse::<u32>())
        && (64..=16384).contains(&w)
        && (64..=16384).contains(&h)
    {
        return Ok([w, h]);
    }
    bail!("{flag} {s}: expected WIDTHxHEIGHT with each side 64 ..= 16384, e.g. 1280x800")
}

/// `--show`: the show and every preset it uses, loaded and checked (file:line errors,
/// as `vplanet export --show`) before any window opens. `None` without `--show`.
fn live_show(a: &ShowArgs) -> Result<Option<LiveShowOptions>> {
    let Some(name) = &a.show else {
        for (flag, given) in [
            ("--go", a.go),
            ("--show-log", a.show_log.is_some()),
            ("--exit-after-show-s", a.exit_after_show_s.is_some()),
            ("--chase", a.chase.is_some()),
        ] {
            if given {
                bail!("{flag}: only with --show FILE|NAME");
            }
        }
        return Ok(None);
    };
    if !a.snapshots.is_empty() {
        bail!("--show with --snapshots: a show drives the simulation (give one or the other)");
    }
    if let Some(s) = a.exit_after_show_s
        && !(s.is_finite() && s >= 0.0)
    {
        bail!("--exit-after-show-s {s}: allowed a finite number of seconds >= 0");
    }
    let file = vplanet::show::load_file(name).map_err(|e| anyhow::anyhow!("--show {e}"))?;
    let show = vplanet::show::Show::new(file, vplanet::show::Base::default());
    let mut overrides = a.sim.set.clone();
    if let Some(n) = &a.sim.particles {
        overrides.push(format!("simulation.particles={n}"));
    }
    let cli_preset = super::export::preset_flag_given().then_some(a.sim.preset.as_str());
    let presets = show
        .load_presets(cli_preset, &overrides)
        .map_err(|e| anyhow::anyhow!("--show {e}"))?;
    let path = std::path::Path::new(name);
    let path = path.is_file().then(|| path.to_path_buf());
    let mut live = vplanet::show::LiveShow::new(show, presets, path);
    let timecode = match &a.chase {
        Some(spec) => {
            let (chase, input) = chase_of(spec, a)?;
            live.chase = Some(chase);
            input
        }
        None => None,
    };
    Ok(Some(LiveShowOptions {
        live,
        go: a.go,
        log: a.show_log.clone(),
        exit_after_show_s: a.exit_after_show_s,
        timecode,
    }))
}

/// `--chase SOURCE` with `--chase-lost-after` and `--chase-on-loss`.
fn chase_of(
    spec: &str,
    a: &ShowArgs,
) -> Result<(vplanet::show::Chase, Option<vplanet::app::TimecodeInput>)> {
    use vplanet::app::TimecodeInput;
    use vplanet::show::{Chase, ChaseOptions, ChaseSource, OnLoss};
    let lost = a.chase_lost_after;
    if !(lost.is_finite() && (0.05..=10.0).contains(&lost)) {
        bail!("--chase-lost-after {lost}: allowed 0.05 ..= 10 seconds");
    }
    let on_loss = match a.chase_on_loss.as_str() {
        "hold" => OnLoss::Hold,
        "free-run" => OnLoss::FreeRun,
        other => bail!("--chase-on-loss {other}: allowed hold or free-run"),
    };
    let (source, input) = match spec.split_once('=') {
        None if spec == "artnet" => (
            ChaseSource::ArtNet,
            Some(TimecodeInput::ArtNet(std::net::SocketAddr::from((
                [0, 0, 0, 0],
                vplanet::osc::timecode::ART_NET_PORT,
            )))),
        ),
        None if spec == "osc" => {
            if a.osc.is_none() {
                bail!("--chase osc: needs --osc [ADDR:]PORT to receive /vplanet/show/time");
            }
            (ChaseSource::Osc, None)
        }
        Some(("artnet", addr)) => (
            ChaseSource::ArtNet,
            Some(TimecodeInput::ArtNet(addr.parse().map_err(|_| {
                anyhow::anyhow!("--chase artnet={addr}: expected ADDR:PORT, e.g. 0.0.0.0:6454")
            })?)),
        ),
        Some(("mtc", device)) if !device.is_empty() => {
            (ChaseSource::Mtc, Some(TimecodeInput::Mtc(device.into())))
        }
        _ => bail!(
            "--chase {spec}: allowed artnet, artnet=ADDR:PORT, mtc=DEVICE (a raw MIDI \
             device, e.g. /dev/snd/midiC1D0) or osc"
        ),
    };
    let options = ChaseOptions {
        lost_after_s: lost,
        on_loss,
        ..ChaseOptions::default()
    };
    Ok((Chase::new(source, options), input))
}

/// `--osc-feedback HOST:PORT` each resolved to one address (the first the name gives),
/// at most [`vplanet::osc::MAX_SUBSCRIBERS`].
fn feedback_addresses(given: &[String]) -> Result<Vec<std::net::SocketAddr>> {
    use std::net::ToSocketAddrs;
    if given.len() > vplanet::osc::MAX_SUBSCRIBERS {
        anyhow::bail!(
            "--osc-feedback given {} times: allowed at most {}",
            given.len(),
            vplanet::osc::MAX_SUBSCRIBERS
        );
    }
    given
        .iter()
        .map(|s| {
            s.to_socket_addrs()
                .ok()
                .and_then(|mut a| a.next())
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "--osc-feedback {s}: expected HOST:PORT (e.g. 127.0.0.1:9001, \
                         companion.local:12321)"
                    )
                })
        })
        .collect()
}

/// `--web [ADDR:]PORT` and `--web-token`, checked before any window opens.
fn web_options(a: &ShowArgs) -> Result<Option<vplanet::app::WebOptions>> {
    let Some(given) = &a.web else {
        return Ok(None);
    };
    let address = vplanet::web::parse_web_address(given)?;
    let access = vplanet::web::WebAccess::for_address(address, a.web_token.as_deref())?;
    Ok(Some(vplanet::app::WebOptions { address, access }))
}

/// Runs the live show.
pub fn run(a: &ShowArgs) -> Result<()> {
    let live = live_show(a)?;
    let snapshots = snapshot_options(a)?;
    let (output, projection) = output_options(a)?;
    let osc = match &a.osc {
        Some(s) => Some(vplanet::osc::parse_bind_address(s).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let web = web_options(a)?;
    // With a show: the show's first preset (the file's, unless --preset is given).
    let (preset, preset_name) = match &live {
        Some(l) => (
            (*l.live.presets.initial).clone(),
            match (super::export::preset_flag_given(), &l.live.show.file.preset) {
                (false, Some(p)) => p.clone(),
                _ => a.sim.preset.clone(),
            },
        ),
        None => (a.sim.preset()?, a.sim.preset.clone()),
    };
    let threads = match &a.sim.threads {
        None => 0,
        Some(t) => match t.parse::<usize>() {
            Ok(n) if (1..=256).contains(&n) => n,
            _ => bail!("--threads {t}: allowed an integer 1 ..= 256"),
        },
    };
    if a.screenshot_dir.is_some() && a.exit_after_frames.is_none() && a.exit_after_show_s.is_none()
    {
        bail!(
            "--screenshot-dir needs --exit-after-frames N (the screenshots are taken on the last frame)"
        );
    }
    if let Some(s) = a.speed
        && !(s.is_finite() && s > 0.0)
    {
        bail!("--speed {s}: must be > 0");
    }
    let options = ShowOptions {
        preset,
        preset_name,
        windowed: a.windowed,
        dome_monitor: a.dome_monitor,
        single_window: a.single_window,
        exit_after_frames: a.exit_after_frames,
        screenshot_dir: a.screenshot_dir.clone(),
        settings_path: a.config.clone(),
        no_settings: a.no_config,
        dome_size_px: parse_size("--dome-size", &a.dome_size)?,
        console_size_px: parse_size("--console-size", &a.console_size)?,
        particle_budget: a.particle_budget,
        sim_seconds_per_second: a.speed,
        frame_log: a.frame_log.clone(),
        sim: SimThreadOptions {
            threads,
            debug_step_sleep: Duration::from_millis(a.debug_sim_sleep_ms),
            free_run: false,
            speed: 0.0,
            soak_restart_every: soak_restart_every(a)?,
        },
        snapshots,
        output,
        projection,
        osc,
        osc_feedback: feedback_addresses(&a.osc_feedback)?,
        web,
        show: live,
        debug_gpu_error_at_frame: a.debug_gpu_error_at_frame,
    };
    Ok(vplanet::app::run(options)?)
}

/// The show with the default preset and default options (`vplanet` alone).
pub fn run_default() -> Result<()> {
    use clap::Parser;
    #[derive(Parser)]
    struct Wrapper {
        #[command(flatten)]
        show: ShowArgs,
    }
    let w = Wrapper::parse_from(["vplanet"]);
    run(&w.show)
}
