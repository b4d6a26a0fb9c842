//! Helpers shared by the tests: physics set-ups, and the virtual display for the
//! window tests.
#![allow(dead_code)]

pub mod web;

use vplanet::sim::{Particles, Preset, Simulation};

/// Loads a built-in preset with overrides, panicking with the error on failure.
pub fn preset(name: &str, sets: &[&str]) -> Preset {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Preset::load(name, &sets).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Small runs of the flagship family for the explorer's tests: 3000 particles, a 32³
/// grid, one coarse level.
pub fn small_two_arms() -> Vec<String> {
    [
        "simulation.particles=3000",
        "simulation.grid=32",
        "simulation.levels=1",
    ]
    .map(String::from)
    .to_vec()
}

/// FNV-1a over the bits of a run's state: positions, velocities, ids, time, steps
/// (nothing computed from them, so it does not change the run).
pub fn state_bits(sim: &Simulation) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let q = sim.particles();
    for a in [&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz] {
        a.iter().for_each(|v| eat(u64::from(v.to_bits())));
    }
    q.id.iter().for_each(|&id| eat(u64::from(id)));
    eat(sim.time().to_bits());
    eat(sim.step_count());
    h
}

/// The single run of `run`'s preset advanced past `t`.
pub fn single_run(run: &vplanet::sim::ensemble::RunSpec, t: f64) -> Simulation {
    let mut sim = Simulation::new(&run.preset).unwrap();
    sim.advance_past(t).unwrap();
    sim
}

/// FNV-1a over the bits of the particle state (positions, velocities, ids), the time
/// and the diagnostics: a fingerprint of the exact bits a run produced.
pub fn state_hash(sim: &mut Simulation) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    let q = sim.particles();
    for a in [&q.x, &q.y, &q.z, &q.vx, &q.vy, &q.vz] {
        for v in a.iter() {
            eat(v.to_bits() as u64);
        }
    }
    for &id in &q.id {
        eat(id as u64);
    }
    eat(sim.time().to_bits());
    let d = sim.diagnostics();
    for v in [
        d.kinetic,
        d.potential,
        d.thermal,
        d.total_energy,
        d.max_density,
    ] {
        eat(v.to_bits());
    }
    h
}

/// The complex Fourier amplitude (1/N) sum exp(-i k x) of the particle positions along x.
pub fn mode_amplitude(sim: &Simulation, k: f64) -> (f64, f64) {
    mode_amplitude_of(sim.particles(), k)
}

/// [`mode_amplitude`] of given particles (e.g. those predicted at an output time).
pub fn mode_amplitude_of(p: &Particles, k: f64) -> (f64, f64) {
    let (mut re, mut im) = (0.0f64, 0.0f64);
    for &x in &p.x {
        let (s, c) = (k * x as f64).sin_cos();
        re += c;
        im -= s;
    }
    let n = p.len() as f64;
    (re / n, im / n)
}

/// Least-squares slope and intercept of y against x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

/// Records the mode amplitude at every step of a run until it reaches or passes `t_end`
/// (the run's own steps); returns (t, |a|, unwrapped phase).
pub fn track_mode(sim: &mut Simulation, k: f64, t_end: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut t, mut amp, mut phase) = (vec![], vec![], vec![]);
    let mut last = f64::NAN;
    let mut offset = 0.0;
    loop {
        let (re, im) = mode_amplitude(sim, k);
        let mut ph = im.atan2(re) + offset;
        if last.is_finite() {
            while ph - last > std::f64::consts::PI {
                ph -= 2.0 * std::f64::consts::PI;
                offset -= 2.0 * std::f64::consts::PI;
            }
            while ph - last < -std::f64::consts::PI {
                ph += 2.0 * std::f64::consts::PI;
                offset += 2.0 * std::f64::consts::PI;
            }
        }
        last = ph;
        t.push(sim.time());
        amp.push((re * re + im * im).sqrt());
        phase.push(ph);
        if sim.time() >= t_end {
            break;
        }
        sim.step().expect("step");
    }
    (t, amp, phase)
}

/// `xvfb-run` with one screen of `screen` (e.g. `1024x768x24`) for the window tests;
/// fails (never skips) when it is not installed.
pub fn xvfb_run(screen: &str) -> std::process::Command {
    let found = std::process::Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        found,
        "xvfb-run is needed for the window tests: apt-get install xvfb xauth (.ci/run does)"
    );
    let mut c = std::process::Command::new("xvfb-run");
    c.args(["-a", "-s", &format!("-screen 0 {screen}")]);
    c
}

/// The Green's function multiplier of discrete mode `k` (including the 1/Ntot of an
/// unnormalised inverse DFT), computed here from its definition and not from the solver:
/// 4 pi G / lambda(k), with lambda(k) the eigenvalue of the Laplacian the solver inverts.
/// `Paper27`: the paper's 27-point stencil (1/36h^2)[-152 centre, 16 per face, 4 per edge,
/// 1 per corner] (eq. 27), summed over its 27 offsets; `Continuous`: -|k|^2 with the
/// signed wavenumbers 2 pi k_d / L_d. Zero for the mean (k = 0).
pub fn green_multiplier(
    green: vplanet::sim::config::GreenKind,
    shape: &vplanet::sim::GridShape,
    g: f64,
    k: [usize; 3],
) -> f64 {
    use std::f64::consts::PI;
    if k == [0, 0, 0] {
        return 0.0;
    }
    let h = shape.cell_size as f64;
    let n = shape.cells;
    let theta: [f64; 3] = std::array::from_fn(|d| 2.0 * PI * k[d] as f64 / n[d] as f64);
    let lambda = match green {
        vplanet::sim::config::GreenKind::Paper27 => {
            let mut sum = 0.0;
            for a in -1i32..=1 {
                for b in -1i32..=1 {
                    for c in -1i32..=1 {
                        let weight = match a.abs() + b.abs() + c.abs() {
                            0 => -152.0,
                            1 => 16.0,
                            2 => 4.0,
                            _ => 1.0,
                        };
                        let phase = theta[0] * a as f64 + theta[1] * b as f64 + theta[2] * c as f64;
                        sum += weight * phase.cos();
                    }
                }
            }
            sum / (36.0 * h * h)
        }
        vplanet::sim::config::GreenKind::Continuous => {
            let k2: f64 = (0..3)
                .map(|d| {
                    let signed = if 2 * k[d] <= n[d] {
                        k[d] as f64
                    } else {
                        k[d] as f64 - n[d] as f64
                    };
                    let kd = 2.0 * PI * signed / (n[d] as f64 * h);
                    kd * kd
                })
                .sum();
            -k2
        }
    };
    let ntot = (n[0] * n[1] * n[2]) as f64;
    4.0 * PI * g / lambda / ntot
}

/// Runs `f` in a pool of `threads` worker threads (the determinism tests: the bits of a
/// run must not depend on how many threads share it).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

/// A fresh directory for one test's files, `vplanet-<area>-<name>-<pid>` under the
/// system's temp dir (emptied if a previous run left it). Every test module passes its
/// own `area`: they share one process, so the pid alone does not keep them apart.
pub fn scratch(area: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("vplanet-{area}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The arguments of a small, fast live show (paper-delta-0.5, 2000 particles on a 32³
/// grid, an 800x600 console) with a dome of `dome_size` and its settings file `config`.
pub fn small_show_args(cmd: &mut std::process::Command, config: &std::path::Path, dome_size: &str) {
    cmd.args([
        "show",
        "--windowed",
        "--preset",
        "paper-delta-0.5",
        "--set",
        "simulation.grid=32",
        "--particles",
        "2000",
        "--dome-size",
        dome_size,
        "--console-size",
        "800x600",
        "--config",
    ]);
    cmd.arg(config);
}

/// Kills the process group of a child started with `process_group(0)` (xvfb-run, its
/// X server and the show under it) when a failing test unwinds past it: a panicking
/// test must not leave a show running beside the tests after it. On the way out of a
/// passing test it does nothing (the test has ended the show itself).
pub struct KillGroupOnPanic(i32);

impl KillGroupOnPanic {
    /// The guard of `child`'s group (its id: `child` leads it).
    pub fn of(child: &std::process::Child) -> Self {
        Self(child.id() as i32)
    }
}

impl Drop for KillGroupOnPanic {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // SAFETY: kill(2) on the process group this test started.
            unsafe { libc::kill(-self.0, libc::SIGKILL) };
        }
    }
}
