//! Conservation and convergence: the angular momentum of the rotating cloud in vacuum
//! over the flagship's run, and the leapfrog's second order in time on the cold
//! collapse, the finest run against the exact homologous solution and the coarser runs'
//! time error against the finest (run in release:
//! `cargo test --release --test cpu conservation::`).

use crate::common::preset;
use vplanet::sim::Simulation;

#[test]
fn the_rotating_cloud_in_vacuum_keeps_its_angular_momentum_to_t_6() {
    // The flagship as its preset runs it (isolated gravity with four coarse levels
    // around the grid, vacuum surface, NGP, relative delta = 0.5) at 64^3 cells and
    // 100k particles (so 16 cells per level), to t = 6, when the two arms have formed.
    // Gravity by the zero-padded FFT on the grid and on each level, and the vacuum
    // surface's pressure, act along grid axes, so L_z is not conserved to round-off:
    // the torques of the grids' anisotropy make it drift, and this bounds that drift. A
    // particle that leaves the grid is kicked by its level's field (beyond the levels,
    // by their monopole and quadrupole), which torques it too.
    let p = preset(
        "two-arms",
        &["simulation.grid=64", "simulation.particles=100000"],
    );
    let mut sim = Simulation::new(&p).unwrap();
    let l0 = sim.diagnostics().angular_momentum_z;
    assert!(l0 > 0.1, "the cloud rotates: L_z {l0}");
    let mut worst = 0.0f64;
    let mut at_worst = 0.0;
    while sim.time() < 6.0 {
        sim.step().unwrap();
        let dl = (sim.diagnostics().angular_momentum_z - l0).abs() / l0;
        if dl > worst {
            worst = dl;
            at_worst = sim.time();
        }
    }
    println!(
        "L_z {l0:.5}: max |dL_z| / L_z = {worst:.2e} at t = {at_worst:.2} ({} steps)",
        sim.step_count()
    );
    // Measured 5.04e-3 (at t = 6.01, the last of 612 steps: the drift accumulates);
    // 5.59e-3 with `levels = 0`. 1e-2 is a 2x margin. A torque from a sign error in one
    // axis of the flux or of the gradient gives percents within a rotation (t ~ 6 is
    // one turn of the cloud).
    assert!(worst < 1e-2, "L_z drifted by {worst:e} of its start");
}

/// The cold uniform sphere (unit mass and radius, G = 1) in vacuum collapses
/// homologously: every particle's radius is r0 R(t), with R'' = -1 / R^2, R(0) = 1, whose
/// parametric solution is R = cos^2(eta), t = (eta + sin(eta) cos(eta)) / sqrt(2).
fn homologous_radius(t: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..100 {
        let eta = 0.5 * (lo + hi);
        if (eta + eta.sin() * eta.cos()) / 2f64.sqrt() < t {
            lo = eta;
        } else {
            hi = eta;
        }
    }
    (0.5 * (lo + hi)).cos().powi(2)
}

/// The cold collapse in vacuum to `t_end` in `steps` equal steps (the Courant limit lies
/// above the step, so `max_time_step` sets every step); the particle positions at
/// `t_end`, relative to the box centre, by particle id (the sort by cell reorders the
/// arrays).
fn cold_collapse(t_end: f64, steps: u32) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let step = t_end / steps as f64;
    let p = preset(
        "cold-collapse",
        &[
            "simulation.boundary=isolated",
            "simulation.grid=32",
            "simulation.particles=20000",
            "simulation.cfl=0.99",
            &format!("simulation.max_time_step={step}"),
        ],
    );
    let mut sim = Simulation::new(&p).unwrap();
    let centre = sim.box_size().map(|l| l as f64 / 2.0);
    let positions = |sim: &Simulation| -> Vec<[f64; 3]> {
        let q = sim.particles();
        let mut by_id = vec![[f64::NAN; 3]; q.len()];
        for i in 0..q.len() {
            by_id[q.id[i] as usize] = [
                q.x[i] as f64 - centre[0],
                q.y[i] as f64 - centre[1],
                q.z[i] as f64 - centre[2],
            ];
        }
        by_id
    };
    let start = positions(&sim);
    for _ in 0..steps {
        let info = sim.step().unwrap();
        assert_eq!(info.time_step, step, "every step is the fixed step");
    }
    assert!(
        (sim.time() - t_end).abs() < 1e-12,
        "{steps} steps end at {}",
        sim.time()
    );
    (start, positions(&sim))
}

#[test]
fn the_leapfrog_is_second_order_in_time_on_the_cold_collapse() {
    let t_end = 0.6;
    // The reference: 320 steps, whose time error is 1/1024 of the 10-step run's.
    let (start, reference) = cold_collapse(t_end, 320);
    // The reference against the exact collapse: the mean of r / r0 over the particles
    // inside 0.8 of the radius (the smeared surface is left out) is R(t) up to the grid's
    // softening of the force and the particle noise.
    let ratios: Vec<f64> = start
        .iter()
        .zip(&reference)
        .filter(|(s, _)| norm(s) < 0.8)
        .map(|(s, e)| norm(e) / norm(s))
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let exact = homologous_radius(t_end);
    println!(
        "t = {t_end}: mean r / r0 {mean:.5}, exact R {exact:.5} ({} particles)",
        ratios.len()
    );
    // Measured 0.3 % (10 cells per radius, CIC, 20k particles). 1 % is a 3x margin, and a
    // wrong G, mass or time step is off by tens of percent at t = 0.6.
    assert!(
        (mean / exact - 1.0).abs() < 0.01,
        "mean r / r0 {mean} vs exact {exact}"
    );
    // The time error alone: the same run at fewer steps against the reference (same
    // particles, same grid, so the spatial error cancels; against an exact answer, with
    // the Courant rule's own steps, in `sim::integrator`'s unit test on a Kepler
    // orbit). Second order: halving the step
    // divides it by 4, i.e. by (1 - 1/1024) / (1/4 - 1/1024) = 4.01 and
    // (1/4 - 1/1024) / (1/16 - 1/1024) = 4.05 given the reference's own time error.
    let errors: Vec<f64> = [10u32, 20, 40]
        .iter()
        .map(|&n| {
            let (_, end) = cold_collapse(t_end, n);
            rms_distance(&end, &reference)
        })
        .collect();
    let ratios = [errors[0] / errors[1], errors[1] / errors[2]];
    println!("time error (rms, box units) at 10, 20, 40 steps: {errors:?}, ratios {ratios:?}");
    for r in ratios {
        // 4 +- 0.6: the ratios' higher-order terms at these steps (the 10-step run takes
        // 0.06 per step, 1/20 of the collapse time) are a few percent; a first-order
        // start (a full first kick instead of a half kick) gives 2.
        assert!(
            (r - 4.0).abs() < 0.6,
            "error ratios {ratios:?} (errors {errors:?})"
        );
    }
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn rms_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|d| (p[d] - q[d]).powi(2)).sum::<f64>())
        .sum();
    (sum / a.len() as f64).sqrt()
}
