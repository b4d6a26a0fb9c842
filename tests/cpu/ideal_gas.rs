//! The ideal gas with an energy equation, run in release:
//! `cargo test --release --test cpu ideal_gas::`.
//!
//! Sod's shock tube against the exact Riemann solution, total energy, per-particle
//! entropy, the Sedov-Taylor blast radius and the ideal-gas collapse halted by its own
//! pressure. Each tolerance is stated next to its assertion with the reason for it.
//!
//! The measurements of other settings in docs/method.md come from the same tests with
//! extra overrides: `SOD_SET="simulation.kernel=cic simulation.reconstruction=linear"`
//! (likewise `SEDOV_SET`), `SOD_TRACE=1` / `SEDOV_TRACE=1` print the energy per step /
//! the radial profiles; with `--nocapture`.

use std::path::Path;

use crate::common::preset;
use vplanet::analysis::plot::{LinePlot, Series, line_plot_grid, palette};
use vplanet::sim::Simulation;
use vplanet::sim::config::IdealVariable;

/// A gas state (density, velocity, pressure).
#[derive(Clone, Copy, Debug)]
struct Gas {
    rho: f64,
    u: f64,
    p: f64,
}

/// The exact solution of the Riemann problem for an ideal gas (Toro, "Riemann Solvers
/// and Numerical Methods for Fluid Dynamics", 3rd ed., ch. 4: the pressure function,
/// Newton iteration for p*, and the sampling of section 4.5).
struct ExactRiemann {
    l: Gas,
    r: Gas,
    g: f64,
    p_star: f64,
    u_star: f64,
}

impl ExactRiemann {
    fn new(l: Gas, r: Gas, g: f64) -> Self {
        let f = |p: f64, s: Gas| -> (f64, f64) {
            let a = (g * s.p / s.rho).sqrt();
            if p > s.p {
                let aa = 2.0 / ((g + 1.0) * s.rho);
                let bb = (g - 1.0) / (g + 1.0) * s.p;
                let q = (aa / (p + bb)).sqrt();
                ((p - s.p) * q, q * (1.0 - 0.5 * (p - s.p) / (bb + p)))
            } else {
                let e = (g - 1.0) / (2.0 * g);
                (
                    2.0 * a / (g - 1.0) * ((p / s.p).powf(e) - 1.0),
                    (p / s.p).powf(-(g + 1.0) / (2.0 * g)) / (s.rho * a),
                )
            }
        };
        let mut p = (0.5 * (l.p + r.p)).max(1e-8);
        for _ in 0..100 {
            let (fl, dl) = f(p, l);
            let (fr, dr) = f(p, r);
            let next = (p - (fl + fr + r.u - l.u) / (dl + dr)).max(1e-10);
            let done = (next - p).abs() < 1e-14 * (next + p);
            p = next;
            if done {
                break;
            }
        }
        let u_star = 0.5 * (l.u + r.u) + 0.5 * (f(p, r).0 - f(p, l).0);
        Self {
            l,
            r,
            g,
            p_star: p,
            u_star,
        }
    }

    /// The state at `s = x / t`.
    fn sample(&self, s: f64) -> Gas {
        let (g, ps, us) = (self.g, self.p_star, self.u_star);
        let gm = (g - 1.0) / (g + 1.0);
        // Work on the left side; the right is the mirror image (x -> -x, u -> -u).
        let (w, s, sign) = if s <= us {
            (self.l, s, 1.0)
        } else {
            (
                Gas {
                    u: -self.r.u,
                    ..self.r
                },
                -s,
                -1.0,
            )
        };
        let us = sign * us;
        let a = (g * w.p / w.rho).sqrt();
        let out = if ps > w.p {
            let shock = w.u - a * ((g + 1.0) / (2.0 * g) * ps / w.p + (g - 1.0) / (2.0 * g)).sqrt();
            if s <= shock {
                w
            } else {
                let rho = w.rho * (ps / w.p + gm) / (gm * ps / w.p + 1.0);
                Gas { rho, u: us, p: ps }
            }
        } else {
            let head = w.u - a;
            let a_star = a * (ps / w.p).powf((g - 1.0) / (2.0 * g));
            let tail = us - a_star;
            if s <= head {
                w
            } else if s > tail {
                Gas {
                    rho: w.rho * (ps / w.p).powf(1.0 / g),
                    u: us,
                    p: ps,
                }
            } else {
                let u = 2.0 / (g + 1.0) * (a + 0.5 * (g - 1.0) * w.u + s);
                let c = 2.0 / (g + 1.0) * (a + 0.5 * (g - 1.0) * (w.u - s));
                Gas {
                    rho: w.rho * (c / a).powf(2.0 / (g - 1.0)),
                    u,
                    p: w.p * (c / a).powf(2.0 * g / (g - 1.0)),
                }
            }
        };
        Gas {
            u: sign * out.u,
            ..out
        }
    }

    /// Speed of the right-moving shock (the right wave, `p* > p_R`).
    fn right_shock_speed(&self) -> f64 {
        let (g, r) = (self.g, self.r);
        let a = (g * r.p / r.rho).sqrt();
        r.u + a * ((g + 1.0) / (2.0 * g) * self.p_star / r.p + (g - 1.0) / (2.0 * g)).sqrt()
    }
}

const SOD_LEFT: Gas = Gas {
    rho: 1.0,
    u: 0.0,
    p: 1.0,
};
const SOD_RIGHT: Gas = Gas {
    rho: 0.125,
    u: 0.0,
    p: 0.1,
};

#[test]
fn the_exact_riemann_solver_gives_toros_sod_star_state() {
    // Toro, table 4.3 (test 1): p* = 0.30313, u* = 0.92745, rho*L = 0.42632,
    // rho*R = 0.26557 (5 digits printed: tolerance half a unit in the last digit).
    let e = ExactRiemann::new(SOD_LEFT, SOD_RIGHT, 1.4);
    assert!((e.p_star - 0.30313).abs() < 5e-6, "{}", e.p_star);
    assert!((e.u_star - 0.92745).abs() < 5e-6, "{}", e.u_star);
    let l = e.sample(e.u_star - 1e-9);
    let r = e.sample(e.u_star + 1e-9);
    assert!((l.rho - 0.42632).abs() < 5e-6, "{}", l.rho);
    assert!((r.rho - 0.26557).abs() < 5e-6, "{}", r.rho);
}

/// The exact double-Sod state at `x` (unit periodic tube): the preset's left state on
/// `[1/4, 3/4)`; the problem at 3/4 is Sod's, the one at 1/4 its mirror image.
fn double_sod(e: &ExactRiemann, x: f64, t: f64) -> Gas {
    if x >= 0.5 {
        e.sample((x - 0.75) / t)
    } else {
        let g = e.sample((0.25 - x) / t);
        Gas { u: -g.u, ..g }
    }
}

/// Per x-cell profiles of the run: grid density (mean over y, z), particle velocity
/// and pressure (`mean(A) rho^gamma` or `(gamma - 1) rho mean(u)`) of the particles in
/// the cell.
fn tube_profiles(sim: &Simulation, gamma: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let [nx, ny, nz] = sim.shape().cells;
    let h = sim.shape().cell_size as f64;
    let d = sim.density_grid();
    let slab = ny * nz;
    let rho: Vec<f64> = (0..nx)
        .map(|i| {
            d[i * slab..(i + 1) * slab]
                .iter()
                .map(|&v| v as f64)
                .sum::<f64>()
                / slab as f64
        })
        .collect();
    let p = sim.particles();
    let (mut n, mut u, mut a) = (vec![0.0f64; nx], vec![0.0f64; nx], vec![0.0f64; nx]);
    for k in 0..p.len() {
        let i = ((p.x[k] as f64 / h) as usize).min(nx - 1);
        n[i] += 1.0;
        u[i] += p.vx[k] as f64;
        a[i] += p.thermal[k] as f64;
    }
    let x = (0..nx).map(|i| (i as f64 + 0.5) * h).collect();
    let vel = (0..nx).map(|i| u[i] / n[i].max(1.0)).collect();
    // The particles carry u (`energy`: p = (gamma - 1) rho u) or A (p = A rho^gamma).
    let energy = sim.preset().simulation.ideal_variable == IdealVariable::Energy;
    let pre = (0..nx)
        .map(|i| {
            let mean = a[i] / n[i].max(1.0);
            if energy {
                (gamma - 1.0) * rho[i] * mean
            } else {
                mean * rho[i].powf(gamma)
            }
        })
        .collect();
    (x, rho, vel, pre)
}

/// The shock: the last point of `[from, 1)` where the profile is at or above `level`,
/// interpolated linearly to the crossing with the next cell.
fn shock_crossing(x: &[f64], y: &[f64], from: f64, level: f64) -> f64 {
    let start = x.iter().position(|&v| v >= from).unwrap();
    for i in (start..x.len() - 1).rev() {
        if y[i] >= level && y[i + 1] < level {
            return x[i] + (x[i + 1] - x[i]) * (y[i] - level) / (y[i] - y[i + 1]);
        }
    }
    f64::NAN
}

/// One Sod run and what the tests measure of it.
struct SodRun {
    sim: Simulation,
    gamma: f64,
    steps: usize,
    /// max |E(t) / E(0) - 1| over the steps.
    max_de: f64,
    /// Particles whose thermal state (A) decreased in a step, and the first of them.
    decreases: usize,
    first_decrease: String,
    /// The internal energy the floor `u >= u/2` added over the run (`energy` only).
    floor_energy: f64,
}

/// Runs the `sod-shock` preset with the overrides `sets` (and `SOD_SET`) to `t_end`.
fn run_sod(sets: &[&str]) -> SodRun {
    let env = std::env::var("SOD_SET").unwrap_or_default();
    let mut sets: Vec<&str> = sets.to_vec();
    sets.extend(env.split_whitespace());
    let p = preset("sod-shock", &sets);
    let gamma = p.simulation.gamma;
    assert_eq!(gamma, 1.4);
    let t_end = p.simulation.t_end;
    let mut sim = Simulation::new(&p).unwrap();
    let e0 = sim.diagnostics().total_energy;
    let n = sim.particles().len();
    let mut entropy = vec![0.0f32; n];
    let q = sim.particles();
    for k in 0..n {
        entropy[q.id[k] as usize] = q.thermal[k];
    }
    let (mut max_de, mut decreases, mut steps) = (0.0f64, 0usize, 0usize);
    let mut first_decrease = String::new();
    let mut floor_energy = 0.0f64;
    while sim.time() < t_end {
        sim.step().unwrap();
        floor_energy += sim.ideal_floor_energy();
        steps += 1;
        let q = sim.particles();
        for k in 0..n {
            let id = q.id[k] as usize;
            if q.thermal[k] < entropy[id] {
                if decreases == 0 {
                    first_decrease = format!(
                        "particle {id} at step {steps}: {} -> {}",
                        entropy[id], q.thermal[k]
                    );
                }
                decreases += 1;
            }
            entropy[id] = q.thermal[k];
        }
        let d = sim.diagnostics();
        let e = d.total_energy;
        if std::env::var("SOD_TRACE").is_ok() {
            println!(
                "{steps} t={:.5} dE/E={:.3e} K={:.5} U={:.5}",
                d.time,
                (e - e0) / e0,
                d.kinetic,
                d.thermal
            );
        }
        max_de = max_de.max(((e - e0) / e0).abs());
    }
    SodRun {
        sim,
        gamma,
        steps,
        max_de,
        decreases,
        first_decrease,
        floor_energy,
    }
}

/// The profiles of a Sod run against the exact solution at the run's time: L1 of the
/// density, both shock positions, and the issue's thresholds asserted.
fn check_sod(run: &SodRun, label: &str, figure: Option<&str>) {
    let (sim, gamma) = (&run.sim, run.gamma);
    let steps = run.steps;
    let max_de = run.max_de;
    let decreases = run.decreases;
    // The run ends at the first step at or past t_end (the integrator takes only its
    // own Courant steps): compare with the exact solution at the run's time.
    let t_run = sim.time();
    let exact = ExactRiemann::new(SOD_LEFT, SOD_RIGHT, gamma);
    let (x, rho, vel, pre) = tube_profiles(sim, gamma);
    let h = sim.shape().cell_size as f64;
    let ex: Vec<Gas> = x.iter().map(|&x| double_sod(&exact, x, t_run)).collect();
    let l1 = rho
        .iter()
        .zip(&ex)
        .map(|(r, e)| (r - e.rho).abs())
        .sum::<f64>()
        / x.len() as f64;

    // The shock: where the density falls through the middle of the post-shock and the
    // right state, right of the contact; the mirror problem's shock by symmetry.
    let post = exact.sample(exact.u_star + 1e-9).rho;
    let level = 0.5 * (post + SOD_RIGHT.rho);
    let shock_exact = 0.75 + exact.right_shock_speed() * t_run;
    let shock = shock_crossing(&x, &rho, 0.75, level);
    let mirror_rho: Vec<f64> = rho.iter().rev().copied().collect();
    let mirror_x: Vec<f64> = x.iter().map(|v| 1.0 - v).rev().collect();
    let shock_mirror = shock_crossing(&mirror_x, &mirror_rho, 0.75, level);
    println!(
        "sod ({label}): {steps} steps, L1(rho) = {l1:.5}, shock at {shock:.5} / mirror {shock_mirror:.5} \
         (exact {shock_exact:.5}, h = {h:.5}), max |dE/E| = {max_de:.3e}, A decreases: {decreases}"
    );

    if let Some(figure) = figure {
        let plot = |title: &str, y: &[f64], exact: &dyn Fn(&Gas) -> f64| LinePlot {
            title: title.into(),
            x_label: "x".into(),
            y_label: title.into(),
            log_y: false,
            series: vec![
                Series {
                    label: "vplanet (ideal, 256 cells)".into(),
                    colour: palette(0),
                    dashed: false,
                    points: x.iter().copied().zip(y.iter().copied()).collect(),
                },
                Series {
                    label: "exact".into(),
                    colour: palette(7),
                    dashed: true,
                    points: x.iter().copied().zip(ex.iter().map(exact)).collect(),
                },
            ],
        };
        // Written under target/ (a test never edits the source tree); docs/img/sod.png is a
        // copy of it.
        let out =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("target/test-images/{figure}"));
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        line_plot_grid(
            &[
                plot("density", &rho, &|g| g.rho),
                plot("velocity", &vel, &|g| g.u),
                plot("pressure", &pre, &|g| g.p),
            ],
            1,
            3,
            &format!(
                "Sod shock tube (two mirror problems, {label}), t = {t_run:.4}, L1(rho) = {l1:.4}"
            ),
            &out,
        )
        .unwrap();
    }

    // The issue's threshold: L1 of the density <= 0.02 on the preset's grid.
    assert!(l1 <= 0.02, "L1(rho) = {l1}");
    // The shock within one cell of the exact position, both problems.
    assert!(
        (shock - shock_exact).abs() <= h,
        "shock at {shock}, exact {shock_exact}"
    );
    assert!(
        (shock_mirror - shock_exact).abs() <= h,
        "mirror shock at {shock_mirror}, exact {shock_exact}"
    );
    // The issue's threshold: |dE/E| <= 1e-3 over the run.
    assert!(max_de <= 1e-3, "max |dE/E| = {max_de}");
}

#[test]
fn sod_shock_tube_matches_the_exact_solution_conserves_energy_and_never_loses_entropy() {
    // The preset: TSC, first-order flux, `ideal_variable = "entropy"`.
    let run = run_sod(&[]);
    check_sod(&run, "entropy", Some("sod.png"));
    // Entropy never decreases: each particle's A only ever has non-negative heat added
    // (f32 round-to-nearest: a + b >= a for b >= 0), so not even round-off may lower it.
    assert_eq!(
        run.decreases, 0,
        "entropy decreased: {}",
        run.first_decrease
    );
}

#[test]
fn sod_with_the_energy_variable_conserves_energy_to_the_issues_threshold() {
    // The same tube with each particle carrying u: the face work at the time-centred
    // velocities makes kinetic + internal energy exact to round-off (gravity is off);
    // measured |dE/E| in docs/method.md. (A particle's entropy is not followed exactly by
    // this variable, so it is not asserted here.)
    let run = run_sod(&["simulation.ideal_variable=energy"]);
    check_sod(&run, "energy", Some("sod-energy.png"));
    // The floor `u >= u/2` never acts in a Courant step of this run.
    assert_eq!(
        run.floor_energy, 0.0,
        "the floor added {}",
        run.floor_energy
    );
    // Beyond the issue's 1e-3 (checked above): round-off only, measured 1.8e-6 (f32
    // states, ~120 steps; before the time-centred work, 2.1e-3); 10x margin for the order
    // of the parallel sums.
    assert!(run.max_de <= 2e-5, "max |dE/E| = {}", run.max_de);
}

/// Spherically averaged grid density about the box centre in bins of half a cell:
/// (bin centre radius, mean density).
fn radial_profile(sim: &Simulation) -> Vec<(f64, f64)> {
    let [nx, ny, nz] = sim.shape().cells;
    let h = sim.shape().cell_size as f64;
    let centre = [nx, ny, nz].map(|n| n as f64 * h / 2.0);
    let d = sim.density_grid();
    let bins = nx;
    let (mut sum, mut count) = (vec![0.0; bins], vec![0.0; bins]);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let r2: f64 = [i, j, k]
                    .iter()
                    .zip(centre)
                    .map(|(&q, c)| ((q as f64 + 0.5) * h - c).powi(2))
                    .sum();
                let b = (r2.sqrt() / (0.5 * h)) as usize;
                if b < bins {
                    sum[b] += d[(i * ny + j) * nz + k] as f64;
                    count[b] += 1.0;
                }
            }
        }
    }
    (0..bins)
        .filter(|&b| count[b] > 0.0)
        .map(|b| ((b as f64 + 0.5) * 0.5 * h, sum[b] / count[b]))
        .collect()
}

/// The shock radius: outside the density peak, where the profile falls through the
/// middle of the peak and the ambient density.
fn shock_radius(profile: &[(f64, f64)], ambient: f64) -> f64 {
    let peak = (0..profile.len())
        .max_by(|&a, &b| profile[a].1.total_cmp(&profile[b].1))
        .unwrap();
    let level = 0.5 * (profile[peak].1 + ambient);
    for i in peak..profile.len() - 1 {
        let ((r0, d0), (r1, d1)) = (profile[i], profile[i + 1]);
        if d0 >= level && d1 < level {
            return r0 + (r1 - r0) * (d0 - level) / (d0 - d1);
        }
    }
    f64::NAN
}

#[test]
fn sedov_blast_radius_follows_the_self_similar_solution() {
    // xi = 1.1517 for gamma = 5/3 in 3D: Kamm & Timmes (2007), "On efficient generation
    // of numerically robust Sedov solutions", LA-UR-07-2849, alpha = 0.4936 (spherical,
    // gamma = 5/3), xi = alpha^(-1/5). (For gamma = 1.4 the value is 1.033, Landau &
    // Lifshitz section 106; the 1.15 often quoted is the gamma = 5/3 value.)
    const XI: f64 = 1.1517;
    let sets = std::env::var("SEDOV_SET").unwrap_or_default();
    let sets: Vec<&str> = sets.split_whitespace().collect();
    let p = preset("sedov-blast", &sets);
    assert!((p.simulation.gamma - 5.0 / 3.0).abs() < 1e-12);
    let (e, rho) = (p.initial.energy, p.initial.density);
    let mut sim = Simulation::new(&p).unwrap();
    let h = sim.shape().cell_size as f64;
    // From R = 10 cells on (the issue: "once it spans about 10 cells") to R = 14 cells,
    // short of the periodic images at 16 cells.
    let times: Vec<f64> = [10.0f64, 11.0, 12.0, 13.0, 14.0]
        .iter()
        .map(|cells| ((cells * h / XI).powi(5) * rho / e).sqrt())
        .collect();
    let e0 = sim.diagnostics().total_energy;
    let (mut worst, mut worst_de, mut floor) = (0.0f64, 0.0f64, 0.0f64);
    for &t in &times {
        while sim.time() < t {
            sim.step().unwrap();
            floor += sim.ideal_floor_energy();
        }
        let t = sim.time();
        let de = sim.diagnostics().total_energy / e0 - 1.0;
        worst_de = worst_de.max(de.abs());
        let prof = radial_profile(&sim);
        let r = shock_radius(&prof, rho);
        if std::env::var("SEDOV_TRACE").is_ok() {
            let d = sim.diagnostics();
            println!(
                "E = {:.5} K = {:.5} U = {:.5}",
                d.total_energy, d.kinetic, d.thermal
            );
            for (r, v) in &prof {
                print!("{:.3}:{:.2} ", r / h, v);
            }
            println!();
        }
        let exact = XI * (e * t * t / rho).powf(0.2);
        let err = r / exact - 1.0;
        println!(
            "sedov t = {t:.4}: R = {r:.4} ({:.2} cells), exact {exact:.4}, {:+.2}%, dE/E = {de:+.3e}, floor {floor:.3e}",
            r / h,
            100.0 * err
        );
        worst = worst.max(err.abs());
    }
    // The issue's threshold: within 5% once the shock spans ~10 cells (measured with the
    // preset, 32^3 CIC, relaxation 1: +4.0% to +4.2%). The measure is sound to that
    // level: the exact Sedov profile (integrated from the self-similar equations, which
    // also give xi = 1.1517) smeared by a Gaussian of 0.5-0.75 cells, the width that
    // leaves the measured peak compression of 1.7-2 out of 4, has its half-way crossing
    // 2.9-5.3% outside R; smearing moves this measure outwards, never inwards.
    assert!(worst <= 0.05, "worst |R / R_exact - 1| = {worst}");
    // The floor `u >= u/2` never acts: it is the one term that could create energy.
    assert_eq!(floor, 0.0, "the floor added {floor}");
    // Total energy to round-off: the heat is the face work at the kick's time-centred
    // velocities and the relaxation's freed energy, both exactly what the kinetic energy
    // loses (gravity is off, so no time-step error is left). Measured |dE/E| <= 1.2e-7
    // over the ~120 f32 steps (before the fix: +12% by R = 10 cells, +21% by 14.5);
    // the cap allows 100x that for the order of the parallel f32 sums.
    assert!(worst_de <= 1e-5, "max |dE/E| = {worst_de}");
}

#[test]
fn ideal_collapse_is_halted_by_its_own_heating() {
    // The preset at reduced size (32^3, 30k particles: a few seconds in release).
    let p = preset(
        "ideal-collapse",
        &["simulation.grid=32", "simulation.particles=30000"],
    );
    let mut sim = Simulation::new(&p).unwrap();
    let d0 = sim.diagnostics();
    let t_end = p.simulation.t_end;
    let mut rows = vec![];
    let mut next = 0.0f64;
    while sim.time() < t_end {
        next += 0.1;
        sim.advance_past(next.min(t_end)).unwrap();
        let d = sim.diagnostics();
        println!(
            "collapse t = {:.2}: r50 = {:.4}, max rho = {:.3}, U = {:.4}, K = {:.4}, W = {:.4}, E = {:.4}",
            d.time, d.r50, d.max_density, d.thermal, d.kinetic, d.potential, d.total_energy
        );
        rows.push(d);
    }
    let (k_min, min) = rows
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.r50.total_cmp(&b.1.r50))
        .map(|(k, d)| (k, *d))
        .unwrap();
    let last = rows.last().unwrap();
    let peak_rho = rows.iter().map(|d| d.max_density).fold(0.0, f64::max);
    let peak_u = rows.iter().map(|d| d.thermal).fold(0.0, f64::max);
    let max_de = rows
        .iter()
        .map(|d| ((d.total_energy - d0.total_energy) / d0.total_energy).abs())
        .fold(0.0, f64::max);
    // Measured (32^3, 30k): r50 0.79 -> 0.505 at t = 2.0, 0.57 at t = 3; peak density
    // 2.6 (5.9 x the start); U 0.012 -> 0.120 (up to 10x); |dE/E| <= 2.0% (1.7% before
    // the time-centred heat; the self-gravity leapfrog's error in the collapse).
    // The collapse halts: r50 has its minimum at least 0.5 before the end and has grown
    // again by 5% at the end (a bounce, not a slow approach to a point; measured 15%).
    assert!(min.time <= t_end - 0.5, "r50 still falling at {}", min.time);
    assert!(
        last.r50 >= 1.05 * min.r50,
        "no bounce: r50 {} at the end, min {}",
        last.r50,
        min.r50
    );
    assert!(
        k_min > 0 && min.r50 < 0.8 * d0.r50,
        "it did collapse first: min r50 {}",
        min.r50
    );
    // The density stays bounded: at most 20x the start (a pressureless collapse of this
    // sphere at this resolution reaches a cell's worth of particles, orders more).
    assert!(peak_rho <= 20.0 * d0.max_density, "peak density {peak_rho}");
    // Heating: the thermal energy rises at least 5x (adiabatic compression plus shocks).
    assert!(peak_u >= 5.0 * d0.thermal, "U {} -> {peak_u}", d0.thermal);
    // Energy with gravity and the energy variable at this coarse resolution: measured
    // 2.0 % (above); 3 % is a 1.5x margin, and heating that is not paid for by gravity's
    // work (a missing or doubled p dV term) gives tens of percent over the collapse.
    println!("max |dE/E| = {max_de:.4}");
    assert!(max_de <= 0.03, "max |dE/E| = {max_de}");
}

#[test]
fn a_hot_sphere_expanding_into_vacuum_conserves_energy_with_either_surface_rule() {
    // The ideal-collapse sphere at rest and without gravity (so no time-step error is
    // left), in a box twice as large: it expands into the empty cells around it, where
    // the surface rule sets the face pressure. `vacuum`: zero, no work; `literal`: the
    // edge cell's own pressure pushes it, and its work must come back as heat. 20 steps
    // keep every particle on the grid.
    for surface in ["vacuum", "literal"] {
        let sets = [
            "simulation.grid=32",
            "simulation.box_size=6.4",
            "simulation.particles=3000",
            "simulation.gravity=false",
            "simulation.entropy=0.2",
            "initial.kind=cold_sphere",
        ];
        let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        sets.push(format!("simulation.surface={surface}"));
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let p = preset("ideal-collapse", &sets);
        let mut sim = Simulation::new(&p).unwrap();
        let d0 = sim.diagnostics();
        let (mut max_de, mut floor) = (0.0f64, 0.0f64);
        for _ in 0..20 {
            sim.step().unwrap();
            floor += sim.ideal_floor_energy();
            let d = sim.diagnostics();
            assert_eq!(d.off_grid, 0, "{surface}: a particle left the grid");
            max_de = max_de.max((d.total_energy / d0.total_energy - 1.0).abs());
        }
        let d = sim.diagnostics();
        println!(
            "vacuum expansion ({surface}): U {:.4} -> {:.4}, K {:.4} -> {:.4}, max |dE/E| = {max_de:.3e}",
            d0.thermal, d.thermal, d0.kinetic, d.kinetic
        );
        // It does expand: thermal energy turns into kinetic energy.
        assert!(
            d.thermal < 0.9 * d0.thermal,
            "{surface}: U {} -> {}",
            d0.thermal,
            d.thermal
        );
        assert_eq!(floor, 0.0, "{surface}: the floor added {floor}");
        // Round-off only (f32 states; the Sod and Sedov runs measure ~1e-7 to 2e-6).
        assert!(max_de <= 2e-5, "{surface}: max |dE/E| = {max_de}");
    }
}
