//! `vplanet run`: a headless run with a progress bar and a diagnostics CSV.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use vplanet::sim::config::{Boundary, DEFAULT_PRESET};
use vplanet::sim::{CSV_HEADER, CSV_HEADER_ISOLATED, CSV_HEADER_NESTED, Diagnostics, Simulation};

use super::SimArgs;
use super::snapshots::{Restart, SnapshotPlan};

/// Arguments of `vplanet run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    sim: SimArgs,
    /// Run until the simulation time reaches or passes this time (default: the preset's
    /// t_end); the last step is not shortened.
    #[arg(
        long,
        value_name = "TIME",
        conflicts_with = "steps",
        allow_hyphen_values = true
    )]
    until: Option<f64>,
    /// Run this many steps instead of to a time.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    steps: Option<i64>,
    /// Write one diagnostics row per step to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    diagnostics: Option<PathBuf>,
    /// Write a snapshot (GADGET-4 HDF5 layout, a complete restart file) every SIM_TIME
    /// into --snapshots DIR: snap_000.hdf5 at time 0, snap_001.hdf5, ...; each at its
    /// time exactly, predicted from the step that reaches it (the steps do not change).
    #[arg(long, value_name = "SIM_TIME", allow_hyphen_values = true)]
    snapshot_every: Option<f64>,
    /// Directory for --snapshot-every (created when missing).
    #[arg(long, value_name = "DIR")]
    snapshots: Option<PathBuf>,
    /// Continue a run from a snapshot file: its stored preset and state; the run
    /// continues bit-identically (whatever --snapshot-every is).
    #[arg(long, value_name = "FILE.hdf5")]
    restart: Option<PathBuf>,
}

/// The CSV is written next to its destination and renamed into place when the run ends
/// (normally or at a non-finite value), so an interrupted run never tears an existing file.
struct CsvOut {
    partial: PathBuf,
    target: PathBuf,
    writer: BufWriter<File>,
    columns: Columns,
}

/// The diagnostics columns of a run: the isolated boundary adds `off_grid`, coarse
/// levels also `off_levels`.
#[derive(Clone, Copy)]
enum Columns {
    Periodic,
    Isolated,
    Nested,
}

impl CsvOut {
    fn create(target: &Path, columns: Columns) -> Result<Self> {
        let mut partial = target.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = File::create(&partial).with_context(|| {
            format!(
                "--diagnostics {}: cannot create {}",
                target.display(),
                partial.display()
            )
        })?;
        let mut writer = BufWriter::new(file);
        writeln!(
            writer,
            "{}",
            match columns {
                Columns::Periodic => CSV_HEADER,
                Columns::Isolated => CSV_HEADER_ISOLATED,
                Columns::Nested => CSV_HEADER_NESTED,
            }
        )?;
        Ok(Self {
            partial,
            target: target.to_path_buf(),
            writer,
            columns,
        })
    }

    fn row(&mut self, d: &Diagnostics) -> Result<()> {
        let row = match self.columns {
            Columns::Periodic => d.csv_row(),
            Columns::Isolated => d.csv_row_isolated(),
            Columns::Nested => d.csv_row_nested(),
        };
        writeln!(self.writer, "{row}")?;
        Ok(())
    }

    fn finish(mut self) -> Result<()> {
        self.writer.flush()?;
        self.writer.get_ref().sync_all()?;
        std::fs::rename(&self.partial, &self.target).with_context(|| {
            format!(
                "renaming {} to {}",
                self.partial.display(),
                self.target.display()
            )
        })
    }
}

pub fn run(a: &RunArgs) -> Result<()> {
    let restart = restart_of(a)?;
    let preset = match &restart {
        Some(r) => r.preset().clone(),
        None => a.sim.preset()?,
    };
    let until = a.until.unwrap_or(preset.simulation.t_end);
    if !(until > 0.0 && until <= 1e6) {
        bail!("--until {until}: allowed 0 < TIME <= 1e6");
    }
    if let Some(s) = a.steps
        && !(1..=100_000_000).contains(&s)
    {
        bail!("--steps {s}: allowed 1 ..= 100000000");
    }
    let mut plan = SnapshotPlan::from_args(a.snapshot_every, a.snapshots.as_deref())?;
    let pool = a.sim.pool()?;
    let columns = match preset.simulation.boundary {
        Boundary::Periodic => Columns::Periodic,
        Boundary::Isolated if preset.uses_levels() => Columns::Nested,
        Boundary::Isolated => Columns::Isolated,
    };
    let mut csv = a
        .diagnostics
        .as_deref()
        .map(|p| CsvOut::create(p, columns))
        .transpose()?;

    pool.install(|| -> Result<()> {
        let started = std::time::Instant::now();
        let fresh = restart.is_none();
        // The last output time of the run so far: a restart file's snapshot time (its
        // integrator may be up to one step later).
        let output_time = restart.as_ref().map_or(0.0, |r| r.output_time());
        let mut sim = match restart {
            Some(r) => r.into_simulation()?,
            None => Simulation::new(&preset)?,
        };
        let mut stepper = Stepper {
            steps: a.steps,
            until,
            // No snapshot after --until (the last step may pass it); --steps: all reached.
            last_output: if a.steps.is_some() { f64::INFINITY } else { until },
            plan: plan.as_mut(),
            csv: csv.as_mut(),
        };
        if let Some(p) = &mut stepper.plan {
            p.prepare(output_time, fresh)?;
            p.write_due(&sim, stepper.last_output)?;
        }
        eprintln!(
            "{}: {} particles, grid {:?}, set up in {:.2} s",
            preset.source_name,
            sim.particles().len(),
            sim.shape().cells,
            started.elapsed().as_secs_f64()
        );
        let result = stepper.run(&mut sim)?;
        if let Some(c) = csv.take() {
            c.finish()?;
        }
        result?;
        if let Some(p) = &plan {
            eprintln!("wrote {}", p.summary());
        }
        let d = sim.diagnostics();
        eprintln!(
            "done: t = {:.4} after {} steps in {:.1} s; E = {:.6} (K {:.4}, W {:.4}, U {:.4}), r50 = {:.4}, A2 = {:.4}",
            d.time,
            d.step,
            started.elapsed().as_secs_f64(),
            d.total_energy,
            d.kinetic,
            d.potential,
            d.thermal,
            d.r50,
            d.a2
        );
        Ok(())
    })
}

/// `--restart FILE` read, refusing the preset flags that would contradict it.
fn restart_of(a: &RunArgs) -> Result<Option<Restart>> {
    let Some(path) = &a.restart else {
        return Ok(None);
    };
    if !a.sim.set.is_empty() || a.sim.particles.is_some() || a.sim.preset != DEFAULT_PRESET {
        bail!(
            "--restart {}: the preset comes from the snapshot; --preset, --set and \
             --particles are not allowed with it",
            path.display()
        );
    }
    Ok(Some(Restart::read(path)?))
}

/// The run's own steps to `--until` or `--steps`, with its snapshots, diagnostics rows
/// and progress bar.
struct Stepper<'a> {
    steps: Option<i64>,
    until: f64,
    last_output: f64,
    plan: Option<&'a mut SnapshotPlan>,
    csv: Option<&'a mut CsvOut>,
}

impl Stepper<'_> {
    /// Steps `sim` to the end. The outer error is a failed diagnostics row (the CSV is
    /// then left unfinished, never renamed into place); the inner one a failed step or
    /// snapshot (the rows so far are complete: the CSV is finished).
    fn run(&mut self, sim: &mut Simulation) -> Result<Result<()>> {
        let bar = match self.steps {
            Some(n) => ProgressBar::new(n as u64),
            None => ProgressBar::new(1000),
        };
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {msg} [{elapsed_precise}, eta {eta}]")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        if let Some(c) = &mut self.csv {
            c.row(&sim.diagnostics())?;
        }
        let result = loop {
            let done = match self.steps {
                Some(n) => sim.step_count() >= n as u64,
                None => sim.time() >= self.until,
            };
            if done {
                break Ok(());
            }
            // The run takes its own Courant steps only; snapshots due within the step
            // are predicted at their times (SnapshotPlan::write_due), so writing them
            // never changes the trajectory.
            if let Err(e) = sim.step() {
                break Err(e.into());
            }
            if let Some(p) = &mut self.plan
                && let Err(e) = p.write_due(sim, self.last_output)
            {
                break Err(e);
            }
            if let Some(c) = &mut self.csv {
                c.row(&sim.diagnostics())?;
            }
            bar.set_position(match self.steps {
                Some(_) => sim.step_count(),
                None => (sim.time() / self.until * 1000.0) as u64,
            });
            bar.set_message(format!(
                "t = {:.4} step {} dt = {:.2e}",
                sim.time(),
                sim.step_count(),
                sim.last_time_step()
            ));
        };
        bar.finish_and_clear();
        Ok(result)
    }
}
