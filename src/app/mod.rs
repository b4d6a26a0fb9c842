//! The live show: a simulation thread, the render loop (dome output window and
//! operator console, winit + wgpu + egui), settings persistence and the export panel's
//! job. `docs/live-show.md` describes threads, data flow and use.
//!
//! - [`exchange`]: the published state and the lock-free triple buffer.
//! - [`playback`]: keyframes, display clock and interpolation (render side, no GPU).
//! - [`sim_thread`]: the simulation thread, its commands and events.
//! - `snapshot_thread` (feature `snapshots`): the snapshot playback thread that takes
//!   the simulation thread's place with `vplanet show --snapshots`.
//! - [`worker`]: what both threads share (channels, command loop, pacing, publishing).
//! - [`startup`]: settings file merged with the flags; which thread feeds the show.
//! - [`export_job`]: the console's PNG-sequence export.
//! - [`surface`]: adapter and device, window surfaces (set-up, acquire).
//! - [`console_layer`]: the console window's egui layer (input, paint, preview).
//! - [`dome_view`]: the dome image: renderer, particle upload, when to redraw.
//! - [`gpu`]: the dome image texture, the surface blit, PNG writing.
//! - [`screenshot`]: `--screenshot-dir` (console and dome PNGs).
//! - [`frame_log`]: `--frame-log` (one CSV row per frame).
//! - [`live_show`]: `--show`: the show loaded into the console, its log and exit time.
//! - [`remote`]: `--osc`: the listener's commands carried out by the console, the
//!   status it answers.
//! - [`web`]: `--web`: the web remote's requests carried out by the console, the
//!   status its pages show, the dome preview read back.
//! - [`window_keys`]: the dome window's key presses (the console's key table).
//! - [`window`]: the winit application (windows, frame loop, the console's intents).
//!
//! The commands, events and settings the window shares with the console are in
//! [`crate::protocol`].

pub mod console_layer;
pub mod dome_view;
pub mod error;
pub mod exchange;
pub mod explorer_sim;
pub mod explorer_window;
pub mod export_job;
pub mod frame_log;
pub mod gpu;
pub mod live_show;
pub mod playback;
pub mod remote;
pub mod screenshot;
pub mod signals;
pub mod sim_thread;
#[cfg(feature = "snapshots")]
pub mod snapshot_thread;
pub mod startup;
pub mod surface;
pub mod web;
pub mod window;
pub mod window_keys;
pub mod worker;

use std::path::PathBuf;

pub use error::AppError;
pub use live_show::{LiveShowOptions, TimecodeInput};
pub use sim_thread::SimThreadOptions;
pub use web::WebOptions;

use crate::render::output::OutputKind;
use crate::sim::Preset;

/// How the show is started (from `vplanet show` flags).
#[derive(Clone, Debug)]
pub struct ShowOptions {
    /// The preset to start with.
    pub preset: Preset,
    /// Its name as given (shown in the picker).
    pub preset_name: String,
    /// Dome output in a normal window instead of fullscreen.
    pub windowed: bool,
    /// Fullscreen dome on this monitor (overrides the saved choice).
    pub dome_monitor: Option<usize>,
    /// Panels over the dome view in one window (laptop demo).
    pub single_window: bool,
    /// Quit after this many frames showing a simulation state (smoke tests,
    /// benchmarks).
    pub exit_after_frames: Option<u64>,
    /// Save `dome.png` and `console.png` here on the last frame (with
    /// `exit_after_frames`) or on exit.
    pub screenshot_dir: Option<PathBuf>,
    /// Settings file (`None`: the user's config directory; see [`settings`]).
    pub settings_path: Option<PathBuf>,
    /// Do not read or write any settings file.
    pub no_settings: bool,
    /// Size of the windowed dome output, pixels.
    pub dome_size_px: [u32; 2],
    /// Size of the console window, pixels.
    pub console_size_px: [u32; 2],
    /// Rendered-particle budget (overrides the saved one; 0 = all).
    pub particle_budget: Option<usize>,
    /// Simulation time per real second (overrides the saved one).
    pub sim_seconds_per_second: Option<f64>,
    /// Write one CSV line per frame (frame times, display and simulation time) here.
    pub frame_log: Option<PathBuf>,
    /// The simulation thread.
    pub sim: SimThreadOptions,
    /// Play this snapshot sequence instead of simulating (`--snapshots`; needs the
    /// `snapshots` feature).
    pub snapshots: Option<SnapshotShowOptions>,
    /// The dome window's image: the domemaster, warped (`--warp`, the mesh already
    /// loaded and checked) or a 360° frame (`--projection equirect|cubemap`).
    pub output: OutputKind,
    /// `--projection fisheye|perspective`: over the saved dome projection.
    pub projection: Option<crate::render::Projection>,
    /// `--osc [ADDR:]PORT`: listen for OSC show control here.
    pub osc: Option<std::net::SocketAddr>,
    /// `--osc-feedback HOST:PORT` (repeatable): send the show's state there.
    pub osc_feedback: Vec<std::net::SocketAddr>,
    /// `--web [ADDR:]PORT` (with `--web-token`): serve the web remote here.
    pub web: Option<WebOptions>,
    /// `--show FILE|NAME`: a show script to play live (loaded and checked).
    pub show: Option<LiveShowOptions>,
    /// Testing: one deliberate GPU validation error in this frame (hidden
    /// `--debug-gpu-error-at-frame`).
    pub debug_gpu_error_at_frame: Option<u64>,
}

/// `vplanet show --snapshots`: what to play (validated by the command line).
#[derive(Clone, Debug, Default)]
pub struct SnapshotShowOptions {
    /// Directories and/or snapshot files.
    pub inputs: Vec<PathBuf>,
    /// Keep about this many particles (`--max-particles`, 1 ..= 100,000,000).
    pub max_particles: u64,
    /// Units where the files carry none: length cm, mass g, velocity cm/s.
    pub fallback_units: Option<[f64; 3]>,
}

impl ShowOptions {
    /// The `vplanet export` arguments that render this show without a display.
    pub fn export_hint(&self) -> String {
        match &self.snapshots {
            Some(s) => {
                let inputs: Vec<String> =
                    s.inputs.iter().map(|p| p.display().to_string()).collect();
                format!(
                    "--snapshots {} --out frames --time-scale 0.05 --duration 10 --size 2048",
                    inputs.join(" ")
                )
            }
            None => format!(
                "--preset {} --out frames --duration 10 --size 2048",
                self.preset_name
            ),
        }
    }
}

/// No display server is named by the environment.
#[derive(Debug, thiserror::Error)]
#[error("neither DISPLAY nor WAYLAND_DISPLAY is set")]
pub struct NoDisplayServer;

/// Whether a display server is reachable (by the environment).
pub fn display_available() -> Result<(), NoDisplayServer> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if cfg!(target_os = "linux")
        && !set("DISPLAY")
        && !set("WAYLAND_DISPLAY")
        && !set("WAYLAND_SOCKET")
    {
        return Err(NoDisplayServer);
    }
    Ok(())
}

/// Runs the show until the operator quits (or `exit_after_frames`).
pub fn run(options: ShowOptions) -> Result<(), AppError> {
    if let Err(reason) = display_available() {
        return Err(AppError::NoDisplay {
            reason: reason.to_string(),
            export_args: options.export_hint(),
        });
    }
    window::run(options)
}
