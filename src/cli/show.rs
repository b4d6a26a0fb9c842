//! `vplanet show` (and `vplanet` with no subcommand): the live show.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

use vplanet::app::{ShowOptions, SimThreadOptions};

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

/// Runs the live show.
pub fn run(a: &ShowArgs) -> Result<()> {
    let preset = a.sim.preset()?;
    let threads = match &a.sim.threads {
        None => 0,
        Some(t) => match t.parse::<usize>() {
            Ok(n) if (1..=256).contains(&n) => n,
            _ => bail!("--threads {t}: allowed an integer 1 ..= 256"),
        },
    };
    if a.screenshot_dir.is_some() && a.exit_after_frames.is_none() {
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
        preset_name: a.sim.preset.clone(),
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
        speed: a.speed,
        frame_log: a.frame_log.clone(),
        sim: SimThreadOptions {
            threads,
            debug_step_sleep: Duration::from_millis(a.debug_sim_sleep_ms),
            free_run: false,
            speed: 0.0,
        },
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
