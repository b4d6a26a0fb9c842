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
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let sorted: Vec<f64> = times
            .iter()
            .filter(|t| !t.sort.is_zero())
            .map(|t| ms(t.sort))
            .collect();
        println!("median over {} steps (ms):", a.steps);
        // The phase names are the console's ([`PhaseTimes::named`]); the sort only
        // counts the steps that ran it.
        for (k, (name, _)) in PhaseTimes::default().named().into_iter().enumerate() {
            let v = if name == "sort" {
                median(sorted.clone())
            } else {
                median(times.iter().map(|t| ms(t.named()[k].1)).collect())
            };
            let label = if name == "sort" {
                "sort (when run)"
            } else {
                name
            };
            println!("  {label:<18} {v:8.2}");
        }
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
