//! `vplanet bench`: median wall time per step and per phase.

use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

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

pub fn run(a: &BenchArgs) -> Result<()> {
    if !(1..=100_000).contains(&a.steps) {
        bail!("--steps {}: allowed 1 ..= 100000", a.steps);
    }
    let preset = a.sim.preset()?;
    let pool = a.sim.pool()?;
    pool.install(|| -> Result<()> {
        let mut sim = Simulation::new(&preset)?;
        println!(
            "{}: model {:?}, kernel {:?}, {} particles, grid {:?}, {} threads",
            preset.source_name,
            preset.simulation.model,
            preset.simulation.kernel,
            sim.particles().len(),
            sim.shape().cells,
            rayon::current_num_threads()
        );
        for _ in 0..2 {
            sim.step()?;
        }
        let mut times: Vec<PhaseTimes> = Vec::with_capacity(a.steps);
        for _ in 0..a.steps {
            sim.step()?;
            times.push(sim.phase_times());
        }
        let ms = |f: fn(&PhaseTimes) -> Duration| {
            median(times.iter().map(|t| f(t).as_secs_f64() * 1e3).collect())
        };
        let sorted: Vec<f64> = times
            .iter()
            .filter(|t| !t.sort.is_zero())
            .map(|t| t.sort.as_secs_f64() * 1e3)
            .collect();
        let rows: [(&str, f64); 7] = [
            ("interp+kick+drift", ms(|t| t.kick_drift)),
            ("deposit", ms(|t| t.deposit)),
            ("fft", ms(|t| t.fft)),
            ("green", ms(|t| t.green)),
            ("inverse fft", ms(|t| t.inverse_fft)),
            ("gradient+pressure", ms(|t| t.field)),
            ("sort (when run)", median(sorted.clone())),
        ];
        println!("median over {} steps (ms):", a.steps);
        for (name, v) in rows {
            println!("  {name:<18} {v:8.2}");
        }
        println!("  {:<18} {:8.2}", "step total", ms(|t| t.total));
        let mean = times
            .iter()
            .map(|t| t.total.as_secs_f64() * 1e3)
            .sum::<f64>()
            / times.len() as f64;
        println!(
            "  {:<18} {:8.2}   (mean over all steps: the sort ran on {} of {} steps)",
            "step, sorts incl.",
            mean,
            sorted.len(),
            times.len()
        );
        Ok(())
    })
}
