//! The δ explorer on the command line: `vplanet export --explore` (several runs of one
//! family side by side on one dome, numbered domemaster frames on show time) and
//! `vplanet explore` (the flags checked; the live window is not built yet, so it says
//! how to export instead).

use anyhow::{Result, bail};
use clap::Args;

use vplanet::render::explorer::ExplorerLayout;
use vplanet::sim::ensemble::{
    DEFAULT_DELTAS, EnsembleError, EnsembleSpec, MAX_RUNS, MIN_RUNS, Members, RunSpec,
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
}

/// `vplanet explore`: checks the runs, then says how to see them (the live window of
/// several runs is not built yet; the export is).
pub fn run(a: &ExploreArgs) -> Result<()> {
    let mut overrides = a.sim.set.clone();
    if let Some(n) = &a.sim.particles {
        overrides.push(format!("simulation.particles={n}"));
    }
    let runs = a.explore.runs(&a.sim.preset, &overrides)?;
    a.explore.layout()?;
    let labels: Vec<String> = runs.iter().map(|r| r.label.replace('\n', " ")).collect();
    let mut again: Vec<String> = std::env::args().skip(2).collect();
    again.retain(|s| s != "--explore");
    bail!(
        "the live explorer window is not available yet; these {} runs ({}) are \
         exported side by side on one dome with:\n  vplanet export --explore {} --out DIR \
         --size 2048 --fps 1 --duration 7 --frames 7..7",
        runs.len(),
        labels.join(", "),
        again.join(" ")
    )
}
