//! The δ explorer on the command line: `vplanet explore` (several runs of one family
//! side by side on one dome, live in a window; without a display it says how to
//! export) and `vplanet export --explore` (the same as numbered domemaster frames on
//! show time).

use anyhow::{Result, bail};
use clap::Args;

use vplanet::render::explorer::ExplorerLayout;
use vplanet::sim::ensemble::{
    DEFAULT_DELTAS, DEFAULT_HISTORY_BUDGET_BYTES, EnsembleError, EnsembleSpec, MAX_RUNS, MIN_RUNS,
    Members, PlayerCommand, RunSpec, check_delta,
};

/// Which runs the explorer compares, and where they go on the dome.
#[derive(Debug, Args, Clone)]
pub struct ExploreFlags {
    /// Several runs side by side on one dome: `--preset` at each δ of `--deltas`
    /// (default 0.1,0.3,0.5,0.8), or the presets of `--presets`, stepped together.
    #[arg(long)]
    pub explore: bool,
    /// The explorer's δ values, comma separated (2 ..= 6 values, each 0 ..= 10),
    /// applied to `--preset` as `initial.dispersion`. Implies --explore.
    #[arg(
        long,
        value_name = "D1,D2,...",
        conflicts_with = "presets",
        allow_hyphen_values = true
    )]
    pub deltas: Option<String>,
    /// The explorer's runs as presets, comma separated (2 ..= 6 built-in names or
    /// files). Implies --explore.
    #[arg(long, value_name = "P1,P2,...")]
    pub presets: Option<String>,
    /// Elevation of the clouds' ring on the dome, degrees (10 ..= 60).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 35.0,
        allow_hyphen_values = true
    )]
    pub elevation: f32,
}

impl ExploreFlags {
    /// Whether an explorer was asked for.
    pub fn wanted(&self) -> bool {
        self.explore || self.deltas.is_some() || self.presets.is_some()
    }

    /// The layout of the dome, range-checked.
    pub fn layout(&self) -> Result<ExplorerLayout> {
        let layout = ExplorerLayout {
            elevation_deg: self.elevation,
            ..ExplorerLayout::default()
        };
        if layout.validate().is_err() {
            bail!(
                "--elevation {}: allowed 10 ..= 60 (degrees)",
                self.elevation
            );
        }
        Ok(layout)
    }

    /// Every run's preset, loaded and checked before any work: `preset` and
    /// `overrides` as `--preset`, `--set` and `--particles` give them. Errors name the
    /// flag, the value and the allowed range.
    pub fn runs(&self, preset: &str, overrides: &[String]) -> Result<Vec<RunSpec>> {
        let members = match (&self.deltas, &self.presets) {
            (Some(d), _) => Members::Deltas(parse_deltas(d)?),
            (None, Some(p)) => Members::Presets(split_list(p)),
            (None, None) => Members::Deltas(DEFAULT_DELTAS.to_vec()),
        };
        let spec = EnsembleSpec {
            base_preset: preset.to_string(),
            overrides: overrides.to_vec(),
            members,
        };
        let flag = match (&self.deltas, &self.presets) {
            (Some(d), _) => format!("--deltas {d}"),
            (None, Some(p)) => format!("--presets {p}"),
            (None, None) => format!("--preset {preset}"),
        };
        spec.runs().map_err(|e| match e {
            EnsembleError::RunCount { count } => anyhow::anyhow!(
                "{flag}: {count} run{}; the explorer compares {MIN_RUNS} ..= {MAX_RUNS}",
                if count == 1 { "" } else { "s" }
            ),
            EnsembleError::Delta { value } => {
                anyhow::anyhow!("{flag}: delta {value} is outside the allowed range 0 ..= 10")
            }
            other => anyhow::anyhow!("{flag}: {other}"),
        })
    }
}

fn split_list(s: &str) -> Vec<String> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(str::to_string)
        .collect()
}

/// `--deltas 0.1,0.3`: numbers, or an error naming the one that is not.
fn parse_deltas(s: &str) -> Result<Vec<f64>> {
    split_list(s)
        .iter()
        .map(|v| {
            v.parse::<f64>().map_err(|_| {
                anyhow::anyhow!("--deltas {s}: '{v}' is not a number (allowed: 0 ..= 10)")
            })
        })
        .collect()
}

/// Arguments of `vplanet explore`.
#[derive(Debug, Args)]
pub struct ExploreArgs {
    #[command(flatten)]
    sim: super::SimArgs,
    #[command(flatten)]
    explore: ExploreFlags,
    /// Simulation time per second of show.
    #[arg(
        long,
        value_name = "SIM_TIME_PER_SECOND",
        default_value_t = 0.5,
        allow_hyphen_values = true
    )]
    time_scale: f64,
    /// Dome look: a TOML file of dome settings (as `vplanet export --dome`).
    #[arg(long, value_name = "FILE.toml")]
    dome: Option<std::path::PathBuf>,
    /// Window size, pixels (a square shows the whole fisheye).
    #[arg(
        long,
        value_name = "PX",
        default_value_t = 1024,
        allow_hyphen_values = true
    )]
    size: i64,
    /// Quit after this many frames (tests, demos).
    #[arg(long, value_name = "N")]
    exit_after_frames: Option<u64>,
    /// Memory for the scrub history, MB (64 ..= 262144): keyframes of every run every
    /// 0.05, their interval doubled whenever they would pass it, so a scrub replays at
    /// most one interval (docs/explorer.md, "Scrubbing back").
    #[arg(
        long,
        value_name = "MB",
        default_value_t = (DEFAULT_HISTORY_BUDGET_BYTES / 1_000_000) as i64,
        allow_hyphen_values = true
    )]
    history_mb: i64,
    /// Quit once the runs show this simulation time (demos; with --screenshot-dir, the
    /// console's image then).
    #[arg(long, value_name = "T", allow_hyphen_values = true, hide = true)]
    exit_at: Option<f64>,
    /// OSC control on UDP [ADDR:]PORT (docs/osc.md, "The explorer"): a bare port
    /// listens on 127.0.0.1.
    #[arg(long, value_name = "[ADDR:]PORT")]
    osc: Option<String>,
    /// The dome window only, without the operator console window.
    #[arg(long)]
    no_console: bool,
    /// Save the console's image as DIR/console.png on the last frame
    /// (with --exit-after-frames).
    #[arg(long, value_name = "DIR")]
    screenshot_dir: Option<std::path::PathBuf>,
    /// A console command at a frame, as if the operator gave it then (tests, demos;
    /// repeatable): FRAME:pause, FRAME:play, FRAME:live, FRAME:scrub=T,
    /// FRAME:delta=RUN,D (RUN counted from 0 in ring order, as OSC's).
    #[arg(long = "at", value_name = "FRAME:COMMAND", hide = true)]
    at: Vec<String>,
}

/// One `--at FRAME:COMMAND`, checked.
fn parse_at(s: &str, runs: usize) -> Result<(u64, PlayerCommand)> {
    let bad = |why: &str| anyhow::anyhow!("--at {s}: {why}");
    let (frame, command) = s
        .split_once(':')
        .ok_or_else(|| bad("expected FRAME:COMMAND"))?;
    let frame: u64 = frame
        .trim()
        .parse()
        .map_err(|_| bad("FRAME must be a frame count 0 ..= 2^64-1"))?;
    let number = |v: &str, what: &str| -> Result<f64> {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(&format!("{what} '{v}' is not a number")))
    };
    let command = match command.trim().split_once('=') {
        None if command.trim() == "pause" => PlayerCommand::Pause,
        None if command.trim() == "play" => PlayerCommand::Play,
        None if command.trim() == "live" => PlayerCommand::Live,
        Some(("scrub", t)) => PlayerCommand::ScrubTo(number(t, "T")?),
        Some(("delta", v)) => {
            let (run, delta) = v
                .split_once(',')
                .ok_or_else(|| bad("expected delta=RUN,D"))?;
            let run: usize = run
                .trim()
                .parse()
                .ok()
                .filter(|r| *r < runs)
                .ok_or_else(|| bad(&format!("RUN '{run}' is outside 0 ..= {}", runs - 1)))?;
            let delta = number(delta, "D")?;
            check_delta(delta).map_err(|e| bad(&e.to_string()))?;
            PlayerCommand::SetDelta { run, delta }
        }
        _ => {
            return Err(bad(
                "COMMAND is one of pause, play, live, scrub=T, delta=RUN,D",
            ));
        }
    };
    Ok((frame, command))
}

/// `vplanet explore`: the runs and flags checked before anything starts, then the live
/// window; without a display, how to export the same runs instead.
pub fn run(a: &ExploreArgs) -> Result<()> {
    let mut overrides = a.sim.set.clone();
    if let Some(n) = &a.sim.particles {
        overrides.push(format!("simulation.particles={n}"));
    }
    let runs = a.explore.runs(&a.sim.preset, &overrides)?;
    let layout = a.explore.layout()?;
    if a.screenshot_dir.is_some()
        && ((a.exit_after_frames.is_none() && a.exit_at.is_none()) || a.no_console)
    {
        bail!(
            "--screenshot-dir needs --exit-after-frames N (or --exit-at T) and the console \
             (the console's image is taken on the last frame)"
        );
    }
    if let Some(t) = a.exit_at
        && !(t.is_finite() && (0.0..=1.0e6).contains(&t))
    {
        bail!("--exit-at {t}: allowed 0 ..= 1000000 (simulation time)");
    }
    if !(64..=262_144).contains(&a.history_mb) {
        bail!("--history-mb {}: allowed 64 ..= 262144", a.history_mb);
    }
    let osc = a
        .osc
        .as_deref()
        .map(vplanet::osc::parse_bind_address)
        .transpose()?;
    let scripted =
        a.at.iter()
            .map(|s| parse_at(s, runs.len()))
            .collect::<Result<Vec<_>>>()?;
    if !(a.time_scale.is_finite() && a.time_scale > 0.0 && a.time_scale <= 100.0) {
        bail!("--time-scale {}: allowed 0 < T <= 100", a.time_scale);
    }
    let size = u32::try_from(a.size)
        .ok()
        .filter(|s| (256..=8192).contains(s))
        .ok_or_else(|| anyhow::anyhow!("--size {}: allowed 256 ..= 8192", a.size))?;
    let settings = match &a.dome {
        None => vplanet::render::DomeSettings::default(),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("--dome {}: cannot read ({e})", path.display()))?;
            vplanet::render::DomeSettings::from_toml_strict(&text)
                .map_err(|e| anyhow::anyhow!("--dome {}: {e}", path.display()))?
        }
    };
    if let Err(reason) = vplanet::app::display_available() {
        let mut again: Vec<String> = std::env::args().skip(2).collect();
        again.retain(|s| s != "--explore");
        bail!(
            "no display to open the explorer window on ({reason}). Without one, render \
             these {} runs side by side to PNG frames instead, e.g.\n  vplanet export \
             --explore {} --out frames --size 2048 --fps 1 --duration 7 --frames 7..7\n\
             or run under a virtual display: xvfb-run -a vplanet explore ...",
            runs.len(),
            again.join(" ")
        );
    }
    vplanet::app::explorer_window::run(vplanet::app::explorer_window::ExplorerOptions {
        runs,
        layout,
        settings,
        sim_threads: a.sim.thread_count()?,
        time_scale: a.time_scale,
        size_px: [size, size],
        exit_after_frames: a.exit_after_frames,
        exit_at_time: a.exit_at,
        history_budget_bytes: a.history_mb as usize * 1_000_000,
        console: !a.no_console,
        screenshot_dir: a.screenshot_dir.clone(),
        scripted,
        osc,
    })?;
    Ok(())
}
