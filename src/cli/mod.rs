//! Command-line interface: argument definitions and the subcommands.

use anyhow::{Result, bail};
use clap::{Args, Parser, Subcommand};

use vplanet::sim::config::{DEFAULT_PRESET, builtin};

mod adapters;
mod bench;
mod explore;
mod export;
mod ics;
mod reproduce;
mod run;
mod show;
mod snapshots;
mod warp_mesh;

/// Virtual Planetarium: a self-gravitating gas cloud (Kulikov & Protasov 2019) on a dome.
#[derive(Debug, Parser)]
#[command(name = "vplanet", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The GPU adapter of `show`, `export` and `bench-render`: its index or part of its
    /// name as `vplanet adapters` lists them (default: wgpu's choice; WGPU_BACKEND=
    /// vulkan|gl narrows the backends).
    #[arg(long, global = true, value_name = "NAME|INDEX")]
    adapter: Option<String>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a simulation headless, with a progress bar and a diagnostics CSV.
    Run(run::RunArgs),
    /// List the built-in presets.
    Presets,
    /// List the built-in show scripts (`vplanet export --show NAME`).
    Shows,
    /// Time the simulation step and its phases (median of many steps).
    Bench(bench::BenchArgs),
    /// Render a recorded show: numbered domemaster PNG frames on show time.
    Export(export::ExportArgs),
    /// The δ explorer: several runs of one family stepped together, side by side on one
    /// dome, live (`vplanet export --explore` records it).
    Explore(explore::ExploreArgs),
    /// Time the dome renderer (ms per frame by size, PNG encode, export frames/s).
    BenchRender(export::BenchRenderArgs),
    /// The live show: dome output window and operator console (the default command).
    Show(show::ShowArgs),
    /// Reproduce the paper's delta sweep: runs, 2x2 figures, A2(t) and r50(t), CSVs.
    Reproduce(reproduce::ReproduceArgs),
    /// Write a preset's initial conditions for SWIFT or GADGET-4 (HDF5, parameter
    /// files, README with the exact commands).
    Ics(ics::IcsArgs),
    /// Time writing and reading one snapshot (median wall times).
    BenchSnapshots(snapshots::BenchSnapshotsArgs),
    /// List every GPU adapter, its backend and driver, and which outputs run there.
    Adapters(adapters::AdaptersArgs),
    /// Write a spherical-mirror warp mesh (Paul Bourke's .data format) for a set-up.
    WarpMesh(warp_mesh::WarpMeshArgs),
}

/// Options shared by every command that builds a simulation.
#[derive(Debug, Args, Clone)]
pub struct SimArgs {
    /// Built-in preset name (see `vplanet presets`) or path to a preset TOML file.
    #[arg(long, default_value = DEFAULT_PRESET)]
    pub preset: String,
    /// Override one preset value: `section.key=value` (repeatable), e.g.
    /// `--set simulation.kernel=cic`.
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
    /// Number of particles (shorthand for `--set simulation.particles=N`).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub particles: Option<String>,
    /// Worker threads for the simulation (default: all cores).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub threads: Option<String>,
}

impl SimArgs {
    /// Loads and validates the preset with all overrides.
    pub fn preset(&self) -> Result<vplanet::sim::Preset> {
        let mut sets = self.set.clone();
        if let Some(n) = &self.particles {
            sets.push(format!("simulation.particles={n}"));
        }
        Ok(vplanet::sim::Preset::load(&self.preset, &sets)?)
    }

    /// The `--threads` value (0 when not given: one per core), range-checked.
    pub fn thread_count(&self) -> Result<usize> {
        Ok(match &self.threads {
            None => 0,
            Some(t) => match t.parse::<i64>() {
                Ok(n) if (1..=256).contains(&n) => n as usize,
                _ => bail!("--threads {t}: allowed an integer 1 ..= 256"),
            },
        })
    }

    /// Builds the rayon pool the simulation runs in (its workers are joined when it is
    /// dropped, before the command returns).
    pub fn pool(&self) -> Result<vplanet::threads::JoinedPool> {
        Ok(vplanet::threads::JoinedPool::new(
            "sim-worker",
            self.thread_count()?,
            |_| {},
        )?)
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    if let Some(a) = &cli.adapter {
        vplanet::render::gpu::set_adapter_choice(vplanet::render::AdapterChoice::parse(a));
    }
    match cli.command {
        Some(Command::Adapters(a)) => adapters::run(&a),
        Some(Command::Run(a)) => run::run(&a),
        Some(Command::Presets) => {
            print_presets();
            Ok(())
        }
        Some(Command::Shows) => {
            print_shows();
            Ok(())
        }
        Some(Command::Bench(a)) => bench::run(&a),
        Some(Command::Export(a)) => export::run(&a),
        Some(Command::Explore(a)) => explore::run(&a),
        Some(Command::BenchRender(a)) => export::bench_render(&a),
        Some(Command::Reproduce(a)) => reproduce::run(&a),
        Some(Command::Ics(a)) => ics::run(&a),
        Some(Command::BenchSnapshots(a)) => snapshots::bench(&a),
        Some(Command::Show(a)) => show::run(&a),
        Some(Command::WarpMesh(a)) => warp_mesh::run(&a),
        // No subcommand: the live show with the default preset.
        None => show::run_default(),
    }
}

fn print_presets() {
    println!("Built-in presets (editable copies in presets/; pass a file path to --preset):");
    for b in builtin() {
        let description = vplanet::sim::Preset::from_toml(b.text, b.name, &[])
            .map(|p| p.description)
            .unwrap_or_else(|e| format!("(invalid: {e})"));
        println!("  {:<18} {}", b.name, description);
    }
}

fn print_shows() {
    println!("Built-in shows (copies in assets/shows/; pass a file path to --show):");
    for b in vplanet::show::builtin::builtin() {
        let line = match vplanet::show::parse::parse(b.text, b.name) {
            Ok(f) => {
                let length = f.keys.last().map_or(0.0, |k| k.t_s);
                format!("{length:>5.0} s  {}", f.title.unwrap_or_default())
            }
            Err(e) => format!("(invalid: {e})"),
        };
        println!("  {:<12} {line}", b.name);
    }
}
