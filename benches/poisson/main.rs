//! Poisson solver bench (issue 16): the solvers of `src/sim/poisson.rs` against a copy
//! of the pre-issue-16 ones (`old.rs`), interleaved in the same run (old, new, old, new,
//! ...) so that a loaded machine slows both alike; medians of `POISSON_REPS` (default
//! 11) solves each. Plain std timing, no Criterion.
//!
//! `cargo bench --bench poisson` prints, per grid: the median pair (forward + inverse
//! transform, with the Green multiply) old and new, the new phases (fft / green /
//! inverse_fft of `PoissonTimes`), the cost per N^3 log2 N relative to 128^3, the
//! isolated-over-periodic ratio, and how far the new potential is from the old one.
//! `POISSON_SIZES=64,128` restricts the periodic grids, `POISSON_ISOLATED=0` skips the
//! isolated solve. The CPU column (process CPU time, all threads) is the one to trust on
//! a loaded machine; the wall times are what a quiet machine's run should be quoted by.

mod old;

use std::time::{Duration, Instant};

use vplanet::sim::config::GreenKind;
use vplanet::sim::poisson::Fft3;
use vplanet::sim::{GridShape, IsolatedFftSolver, PeriodicFftSolver, PoissonSolver};

/// A smooth clump plus a deterministic small-scale hash noise, so that every mode is
/// populated (a density of zeros would let round-off hide).
fn density(n: usize) -> Vec<f32> {
    let mut rho = Vec::with_capacity(n * n * n);
    let c = n as f64 * 0.45;
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let noise = (state >> 40) as f64 / (1u64 << 24) as f64;
                let r2 = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2) + (k as f64 - c).powi(2))
                    / (n as f64 * 0.15).powi(2);
                rho.push((10.0 * (-r2).exp() + 0.1 * noise) as f32);
            }
        }
    }
    rho
}

/// CPU time of the whole process (all threads), in ms: on a loaded machine it shows
/// the work done, where the wall time also counts the waits for a core.
fn cpu_ms() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid, exclusive `ts`.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

struct Row {
    old: f64,
    new: f64,
    old_cpu: f64,
    new_cpu: f64,
    phases: [f64; 3],
    max_rel: f64,
    identical: bool,
}

/// Interleaved medians of `reps` solves of `old` and `new` on `rho`.
fn compare(
    old: &mut dyn PoissonSolver,
    new: &mut dyn PoissonSolver,
    rho: &[f32],
    reps: usize,
) -> Row {
    let mut phi_old = vec![0.0f32; rho.len()];
    let mut phi_new = vec![0.0f32; rho.len()];
    // Warm-up: the first solve allocates the work buffers and faults the pages in.
    old.solve(rho, &mut phi_old);
    new.solve(rho, &mut phi_new);
    let (mut t_old, mut t_new) = (vec![], vec![]);
    let (mut c_old, mut c_new) = (vec![], vec![]);
    let mut phases = [vec![], vec![], vec![]];
    for _ in 0..reps {
        let (t, c) = (Instant::now(), cpu_ms());
        old.solve(rho, &mut phi_old);
        t_old.push(ms(t.elapsed()));
        c_old.push(cpu_ms() - c);
        let (t, c) = (Instant::now(), cpu_ms());
        new.solve(rho, &mut phi_new);
        t_new.push(ms(t.elapsed()));
        c_new.push(cpu_ms() - c);
        let p = new.times();
        phases[0].push(ms(p.fft));
        phases[1].push(ms(p.green));
        phases[2].push(ms(p.inverse_fft));
    }
    let scale = phi_old.iter().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
    let max_rel = phi_old
        .iter()
        .zip(&phi_new)
        .fold(0.0f64, |m, (a, b)| m.max((*a as f64 - *b as f64).abs()))
        / scale;
    Row {
        old: median(&mut t_old),
        new: median(&mut t_new),
        old_cpu: median(&mut c_old),
        new_cpu: median(&mut c_new),
        phases: phases.map(|mut p| median(&mut p)),
        max_rel,
        identical: phi_old
            .iter()
            .zip(&phi_new)
            .all(|(a, b)| a.to_bits() == b.to_bits()),
    }
}

fn main() {
    let reps: usize = std::env::var("POISSON_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(11);
    let sizes: Vec<usize> = std::env::var("POISSON_SIZES")
        .ok()
        .map(|v| v.split(',').filter_map(|s| s.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![64, 128, 256]);
    println!(
        "poisson bench: {reps} interleaved reps, {} rayon threads, rustfft AVX planner: {}",
        rayon::current_num_threads(),
        Fft3::uses_avx()
    );
    if let Ok(load) = std::fs::read_to_string("/proc/loadavg") {
        println!("load average at start: {}", load.trim());
    }
    println!(
        "| grid | old pair ms | new pair ms | old / new CPU ms (all threads) | new fft / green / inverse ms | new ms per N^3 log2 N (x 128^3 log2 128) | max |dPhi|/max|Phi| | bits |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- |");
    let unit = |n: usize| (n * n * n) as f64 * (n as f64).log2();
    let mut periodic_128 = None;
    for &n in &sizes {
        let shape = GridShape {
            cells: [n; 3],
            cell_size: 1.0 / n as f32,
        };
        let rho = density(n);
        let mut o = old::PeriodicFftSolver::new(shape, GreenKind::Paper27, 1.0);
        let mut w = PeriodicFftSolver::new(shape, GreenKind::Paper27, 1.0);
        let r = compare(&mut o, &mut w, &rho, reps);
        if n == 128 {
            periodic_128 = Some((r.old, r.new));
        }
        print_row(&format!("periodic {n}^3"), &r, r.new / unit(n) * unit(128));
    }
    if std::env::var("POISSON_ISOLATED").is_ok_and(|v| v == "0") {
        return;
    }
    let n = 128;
    let shape = GridShape {
        cells: [n; 3],
        cell_size: 1.0 / n as f32,
    };
    let rho = density(n);
    let mut o = old::IsolatedFftSolver::new(shape, 1.0);
    let mut w = IsolatedFftSolver::new(shape, 1.0);
    let r = compare(&mut o, &mut w, &rho, reps);
    print_row("isolated 128^3 (256^3 padded)", &r, f64::NAN);
    if let Some((po, pn)) = periodic_128 {
        println!(
            "isolated / periodic 128^3: old {:.2}x, new {:.2}x",
            r.old / po,
            r.new / pn
        );
    }
    if let Ok(load) = std::fs::read_to_string("/proc/loadavg") {
        println!("load average at end: {}", load.trim());
    }
}

fn print_row(name: &str, r: &Row, per_unit: f64) {
    println!(
        "| {name} | {:.2} | {:.2} | {:.1} / {:.1} | {:.2} / {:.2} / {:.2} | {:.2} | {:.1e} | {} |",
        r.old,
        r.new,
        r.old_cpu,
        r.new_cpu,
        r.phases[0],
        r.phases[1],
        r.phases[2],
        per_unit,
        r.max_rel,
        if r.identical { "identical" } else { "differ" }
    );
}
