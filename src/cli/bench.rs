//! `vplanet bench`: median wall time per step and per phase, as text or JSON
//! (`--json`), over one or several independent runs (`--repeat`: the median of the
//! runs' medians), with the process CPU time per step (robust on a loaded machine).

use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;
use serde::Serialize;

use vplanet::sim::{PhaseTimes, Simulation};

use super::SimArgs;

/// Arguments of `vplanet bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    sim: SimArgs,
    /// Timed steps (after two warm-up steps).
    #[arg(long, default_value_t = 20)]
    steps: usize,
    /// Independent runs (each builds the simulation anew); the figures are the medians
    /// of the runs' medians.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Print one JSON object (medians per phase, configuration, threads, machine)
    /// instead of the table.
    #[arg(long)]
    json: bool,
    /// Run the simulation (untimed) to this simulation time first: the cost of a step
    /// depends on the state (the collapsed disk, the gas off the grid).
    #[arg(long, value_name = "T", default_value_t = 0.0)]
    after: f64,
    /// The explorer's cost: these runs of `--preset` (δ values, comma separated, 2 ..= 6)
    /// each timed alone, then stepped together in turn on the one pool (a round: every
    /// run one step); prints the median round against one run's median step and
    /// against the sum of the runs' medians alone.
    #[arg(long, value_name = "D1,D2,...", allow_hyphen_values = true)]
    explore: Option<String>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The medians of one run (or, in [`Report::phases_ms`], of the runs' medians).
#[derive(Debug, Clone, Serialize)]
struct RunMedians {
    /// Median per phase, ms, in step order (`PhaseTimes::named`); "sort" is the median
    /// over the steps that sorted (0 when none did).
    #[serde(skip)]
    phases: Vec<(String, f64)>,
    /// The same by name, for JSON.
    phases_ms: serde_json::Map<String, serde_json::Value>,
    /// Mean wall time of all timed steps, sorts included, ms.
    step_mean_ms: f64,
    /// Median CPU time of the whole process per step (all threads, user + system), ms.
    /// Unlike wall time it does not grow when other processes take the cores.
    cpu_ms_per_step: f64,
    /// Steps that ran the sort.
    sorted_steps: usize,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct Report {
    preset: String,
    model: String,
    kernel: String,
    boundary: String,
    particles: usize,
    grid: [usize; 3],
    threads: usize,
    steps: usize,
    repeat: usize,
    /// Simulation time reached before the timed steps.
    after: f64,
    machine: Machine,
    /// Medians of the runs' medians, ms, by phase name ("total" is the whole step).
    phases_ms: serde_json::Map<String, serde_json::Value>,
    step_mean_ms: f64,
    cpu_ms_per_step: f64,
    runs: Vec<RunMedians>,
}

#[derive(Debug, Serialize)]
struct Machine {
    /// Logical cores the OS offers this process.
    cores: usize,
    /// The 1, 5 and 15 minute load averages at the end (`/proc/loadavg`; empty where
    /// there is none).
    load_average: Vec<f64>,
}

fn load_average() -> Vec<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| {
            s.split_whitespace()
                .take(3)
                .filter_map(|v| v.parse().ok())
                .collect()
        })
        .unwrap_or_default()
}

/// CPU time of this process so far (user + system, all threads).
fn process_cpu_time() -> Duration {
    // SAFETY: getrusage writes one `rusage` struct, which we own, and reads nothing.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    if rc != 0 {
        return Duration::ZERO;
    }
    let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    tv(u.ru_utime) + tv(u.ru_stime)
}

fn one_run(sim: &mut Simulation, steps: usize) -> Result<RunMedians> {
    for _ in 0..2 {
        sim.step()?;
    }
    let mut times: Vec<PhaseTimes> = Vec::with_capacity(steps);
    let mut cpu: Vec<f64> = Vec::with_capacity(steps);
    for _ in 0..steps {
        let c0 = process_cpu_time();
        sim.step()?;
        cpu.push((process_cpu_time().saturating_sub(c0)).as_secs_f64() * 1e3);
        times.push(sim.phase_times());
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let sorted: Vec<f64> = times
        .iter()
        .filter(|t| !t.sort.is_zero())
        .map(|t| ms(t.sort))
        .collect();
    let phases: Vec<(String, f64)> = PhaseTimes::default()
        .named()
        .into_iter()
        .enumerate()
        .map(|(k, (name, _))| {
            let v = if name == "sort" {
                median(sorted.clone())
            } else {
                median(times.iter().map(|t| ms(t.named()[k].1)).collect())
            };
            (name.to_string(), v)
        })
        .collect();
    let step_mean_ms = times.iter().map(|t| ms(t.total)).sum::<f64>() / times.len() as f64;
    Ok(RunMedians {
        phases_ms: phases
            .iter()
            .map(|(n, v)| (n.clone(), (*v).into()))
            .collect(),
        phases,
        step_mean_ms,
        cpu_ms_per_step: median(cpu),
        sorted_steps: sorted.len(),
    })
}

pub fn run(a: &BenchArgs) -> Result<()> {
    if !(1..=100_000).contains(&a.steps) {
        bail!("--steps {}: allowed 1 ..= 100000", a.steps);
    }
    if !(1..=1000).contains(&a.repeat) {
        bail!("--repeat {}: allowed 1 ..= 1000", a.repeat);
    }
    if !(a.after.is_finite() && (0.0..=1e6).contains(&a.after)) {
        bail!("--after {}: allowed 0 ..= 1e6 (simulation time)", a.after);
    }
    if let Some(deltas) = &a.explore {
        return explore(a, deltas);
    }
    let preset = a.sim.preset()?;
    let pool = a.sim.pool()?;
    pool.install(|| -> Result<()> {
        let mut runs = Vec::with_capacity(a.repeat);
        let mut particles = 0;
        let mut grid = [0; 3];
        for r in 0..a.repeat {
            let mut sim = Simulation::new(&preset)?;
            sim.advance_past(a.after)?;
            particles = sim.particles().len();
            grid = sim.shape().cells;
            if r == 0 && !a.json {
                println!(
                    "{}: model {:?}, kernel {:?}, {} particles, grid {:?}, {} threads",
                    preset.source_name,
                    preset.simulation.model,
                    preset.simulation.kernel,
                    particles,
                    grid,
                    rayon::current_num_threads()
                );
            }
            runs.push(one_run(&mut sim, a.steps)?);
        }
        let names: Vec<String> = runs[0].phases.iter().map(|(n, _)| n.clone()).collect();
        let phase = |k: usize| median(runs.iter().map(|r| r.phases[k].1).collect());
        let step_mean_ms = median(runs.iter().map(|r| r.step_mean_ms).collect());
        let cpu_ms_per_step = median(runs.iter().map(|r| r.cpu_ms_per_step).collect());
        let sorted_steps = runs[0].sorted_steps;
        if a.json {
            let lower = |s: String| s.to_lowercase();
            let report = Report {
                preset: preset.source_name.clone(),
                model: lower(format!("{:?}", preset.simulation.model)),
                kernel: lower(format!("{:?}", preset.simulation.kernel)),
                boundary: lower(format!("{:?}", preset.simulation.boundary)),
                particles,
                grid,
                threads: rayon::current_num_threads(),
                steps: a.steps,
                repeat: a.repeat,
                after: a.after,
                machine: Machine {
                    cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
                    load_average: load_average(),
                },
                phases_ms: names
                    .iter()
                    .enumerate()
                    .map(|(k, n)| (n.clone(), phase(k).into()))
                    .collect(),
                step_mean_ms,
                cpu_ms_per_step,
                runs,
            };
            println!("{}", serde_json::to_string_pretty(&report)?);
            return Ok(());
        }
        if a.repeat == 1 {
            println!("median over {} steps (ms):", a.steps);
        } else {
            println!(
                "median over {} runs of the medians over {} steps (ms):",
                a.repeat, a.steps
            );
        }
        // The phase names are the console's ([`PhaseTimes::named`]); the sort only
        // counts the steps that ran it.
        for (k, name) in names.iter().enumerate() {
            let label = if name == "sort" {
                "sort (when run)"
            } else {
                name
            };
            println!("  {label:<18} {:8.2}", phase(k));
        }
        println!(
            "  {:<18} {:8.2}   (mean over all steps: the sort ran on {} of {} steps)",
            "step, sorts incl.", step_mean_ms, sorted_steps, a.steps
        );
        println!(
            "  {:<18} {:8.2}   (process CPU time, all threads: load-independent)",
            "CPU per step", cpu_ms_per_step
        );
        Ok(())
    })
}

/// Wall and process CPU time of `step`, ms.
fn timed(step: impl FnOnce() -> Result<()>) -> Result<(f64, f64)> {
    let (t0, c0) = (std::time::Instant::now(), process_cpu_time());
    step()?;
    Ok((
        t0.elapsed().as_secs_f64() * 1e3,
        process_cpu_time().saturating_sub(c0).as_secs_f64() * 1e3,
    ))
}

/// `vplanet bench --explore D1,D2,...`: `--steps` repetitions of two measurements taken
/// one after the other, so that a change of load on the machine meets both: each run
/// alone (two consecutive steps of it, the second timed: its arrays warm in the
/// caches, as in a single run), then one round of all runs in turn (each one step, as
/// `Ensemble::advance_past` steps them when they are level). Wall times and process
/// CPU times (all threads; unlike wall time, other processes do not inflate them).
fn explore(a: &BenchArgs, deltas: &str) -> Result<()> {
    use vplanet::sim::ensemble::{Ensemble, RunSpec};
    let flags = super::explore::ExploreFlags {
        explore: true,
        deltas: Some(deltas.to_string()),
        presets: None,
        elevation: 35.0,
    };
    let mut overrides = a.sim.set.clone();
    if let Some(n) = &a.sim.particles {
        overrides.push(format!("simulation.particles={n}"));
    }
    let specs: Vec<RunSpec> = flags
        .runs(&a.sim.preset, &overrides)
        .map_err(|e| anyhow::anyhow!("--explore: {e:#}"))?;
    let pool = a.sim.pool()?;
    pool.install(|| -> Result<()> {
        let mut ensemble = Ensemble::from_runs(specs)?;
        ensemble.advance_past(a.after)?;
        let n = ensemble.len();
        println!(
            "{n} runs of {} ({} particles each), {} threads, {} repetitions",
            a.sim.preset,
            ensemble.runs()[0].simulation().particles().len(),
            rayon::current_num_threads(),
            a.steps
        );
        let mut alone = vec![(Vec::new(), Vec::new()); n];
        let (mut round_wall, mut round_cpu) = (Vec::new(), Vec::new());
        for _ in 0..a.steps {
            for (k, (wall, cpu)) in alone.iter_mut().enumerate() {
                let sim = ensemble.run_mut(k)?.simulation_mut();
                sim.step()?;
                let (w, c) = timed(|| Ok(sim.step().map(|_| ())?))?;
                wall.push(w);
                cpu.push(c);
            }
            let (w, c) = timed(|| {
                for k in 0..n {
                    ensemble.run_mut(k)?.simulation_mut().step()?;
                }
                Ok(())
            })?;
            round_wall.push(w);
            round_cpu.push(c);
        }
        let medians = |v: &[(Vec<f64>, Vec<f64>)], cpu: bool| -> Vec<f64> {
            v.iter()
                .map(|(w, c)| median(if cpu { c.clone() } else { w.clone() }))
                .collect()
        };
        let (alone_wall, alone_cpu) = (medians(&alone, false), medians(&alone, true));
        for k in 0..n {
            println!(
                "  run {k} alone: median step {:8.2} ms wall, {:8.2} ms CPU",
                alone_wall[k], alone_cpu[k]
            );
        }
        let (rw, rc) = (median(round_wall), median(round_cpu));
        println!("  all {n} in turn: median round {rw:8.2} ms wall, {rc:8.2} ms CPU");
        for (what, round, single) in [("wall", rw, &alone_wall), ("CPU", rc, &alone_cpu)] {
            println!(
                "  {what}: round / one run's step (median of the runs alone) {:.2} x; round / sum of the runs alone {:.3}",
                round / median(single.clone()),
                round / single.iter().sum::<f64>()
            );
        }
        println!("  load average at the end: {:?}", load_average());
        Ok(())
    })
}
