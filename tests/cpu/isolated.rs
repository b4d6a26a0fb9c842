//! Isolated (vacuum) boundaries: the zero-padded Poisson solver against analytic
//! potentials, a cold collapse against the free-fall solution, momentum conservation.

use std::f64::consts::PI;

use crate::common::preset;
use vplanet::sim::{GridShape, IsolatedFftSolver, PoissonSolver, Simulation};

/// Solves for `density` and returns, per cell, (distance from `centre` in cells, Phi).
fn solve(shape: &GridShape, density: &[f32], centre: [f64; 3]) -> Vec<(f64, f64)> {
    let mut solver = IsolatedFftSolver::new(*shape, 1.0);
    let mut phi = vec![0.0f32; shape.len()];
    solver.solve(density, &mut phi);
    let [nx, ny, nz] = shape.cells;
    let mut out = Vec::with_capacity(shape.len());
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let d = [i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5];
                let r = ((d[0] - centre[0]).powi(2)
                    + (d[1] - centre[1]).powi(2)
                    + (d[2] - centre[2]).powi(2))
                .sqrt();
                out.push((r, phi[shape.index(i, j, k)] as f64));
            }
        }
    }
    out
}

/// Prints a table of the largest relative error per radial bin and returns the worst one
/// beyond `r_min` cells.
fn error_table(name: &str, cells: &[(f64, f64)], analytic: impl Fn(f64) -> f64, r_min: f64) -> f64 {
    let mut bins = [0.0f64; 32];
    for &(r, phi) in cells {
        if r < r_min {
            continue;
        }
        let b = ((r / 2.0) as usize).min(31);
        let want = analytic(r);
        bins[b] = bins[b].max(((phi - want) / want).abs());
    }
    println!("{name}: max |Phi - analytic| / |analytic| by radius (cells)");
    for (b, e) in bins.iter().enumerate() {
        if *e > 0.0 {
            println!("  r in [{:>2}, {:>2}): {e:.2e}", 2 * b, 2 * b + 2);
        }
    }
    bins.iter().cloned().fold(0.0, f64::max)
}

#[test]
fn point_mass_potential_is_minus_gm_over_r() {
    let h = 0.1f64;
    let shape = GridShape {
        cells: [32, 32, 32],
        cell_size: h as f32,
    };
    let mut rho = vec![0.0f32; shape.len()];
    let mass = 2.0;
    rho[shape.index(13, 16, 19)] = (mass / (h * h * h)) as f32;
    let cells = solve(&shape, &rho, [13.5, 16.5, 19.5]);
    let worst = error_table("point mass", &cells, |r| -mass / (r * h), 3.0);
    // The sampled Green's function is exactly -G/r at cell separations; what is left is
    // f32 FFT round-off on a 64^3 transform: measured 1.1e-6 (at 8-10 cells). 1e-5 is a
    // 10x margin; a wrong image or a misplaced padding gives 1e-2 or more.
    assert!(worst < 1e-5, "worst relative error {worst:e}");
}

#[test]
fn uniform_sphere_potential_matches_the_analytic_one() {
    let h = 0.1f64;
    let n = 48;
    let shape = GridShape {
        cells: [n, n, n],
        cell_size: h as f32,
    };
    let radius_cells = 10.0;
    let c = n as f64 / 2.0;
    let mut rho = vec![0.0f32; shape.len()];
    let mut count = 0usize;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let d = [i as f64 + 0.5 - c, j as f64 + 0.5 - c, k as f64 + 0.5 - c];
                if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < radius_cells {
                    rho[shape.index(i, j, k)] = 1.0;
                    count += 1;
                }
            }
        }
    }
    // The analytic sphere of the same mass and density (radius from the cell count).
    let mass = count as f64 * h.powi(3);
    let r_eff = (3.0 * count as f64 / (4.0 * PI)).cbrt() * h;
    let analytic = |r_cells: f64| {
        let r = r_cells * h;
        if r >= r_eff {
            -mass / r
        } else {
            -mass * (3.0 * r_eff * r_eff - r * r) / (2.0 * r_eff.powi(3))
        }
    };
    let cells = solve(&shape, &rho, [c, c, c]);
    let worst = error_table("uniform sphere", &cells, analytic, 3.0);
    // The tolerance: 1% beyond 3 cells from the centre. The staircase surface of
    // a 10-cell sphere perturbs the potential near it by about (h / R)^2 ~ 1e-3..1e-2.
    assert!(worst < 0.01, "worst relative error {worst:e}");
}

/// x = r / r0 of a pressureless uniform sphere at t / t_ff (free fall from rest):
/// t / t_ff = (2/pi) (acos(sqrt x) + sqrt(x (1 - x))), solved by bisection.
fn free_fall_x(t_over_tff: f64) -> f64 {
    let f = |x: f64| 2.0 / PI * (x.sqrt().acos() + (x * (1.0 - x)).sqrt());
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > t_over_tff {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn isolated_cold_collapse_follows_free_fall_and_starts_at_minus_three_fifths() {
    let p = preset("cold-collapse", &["simulation.boundary=isolated"]);
    let rho0 = 3.0 * p.initial.mass / (4.0 * PI * p.initial.radius.powi(3));
    let t_ff = (3.0 * PI / (32.0 * rho0)).sqrt();
    let mut sim = Simulation::new(&p).unwrap();
    let d0 = sim.diagnostics();
    let w_analytic = -0.6 * p.initial.mass.powi(2) / p.initial.radius;
    println!(
        "E(0) = {:.5} (W = {:.5}), analytic -3/5 GM^2/R = {w_analytic:.5}",
        d0.total_energy, d0.potential
    );
    // Sampling noise of 2^18 particles (~1/sqrt(N) = 2e-3) and the grid's softening of
    // the surface (a few 1e-3 at 40 cells per radius): 1% is several times both.
    assert!(
        (d0.total_energy / w_analytic - 1.0).abs() < 0.01,
        "E(0) = {}",
        d0.total_energy
    );
    let r0 = d0.r50;
    let mut worst = 0.0f64;
    println!("  t/t_ff   r50/r50(0)  free fall  diff");
    for f in 1..=9 {
        let frac = 0.1 * f as f64;
        sim.advance_past(frac * t_ff).unwrap();
        let d = sim.diagnostics_at(frac * t_ff).unwrap();
        let expected = free_fall_x(frac);
        let diff = d.r50 / r0 - expected;
        println!(
            "  {frac:.1}      {:.5}     {expected:.5}    {diff:+.2e}",
            d.r50 / r0
        );
        worst = worst.max(diff.abs());
        assert_eq!(
            d.off_grid, 0,
            "no particle should leave the grid in a collapse"
        );
    }
    // The tolerance: 2e-3 up to 0.9 t_ff.
    assert!(worst < 2e-3, "worst deviation {worst:e}");
}

#[test]
fn isolated_momentum_is_conserved_to_round_off() {
    for model in ["kinetic", "isothermal"] {
        for kernel in ["ngp", "cic", "tsc"] {
            let p = preset(
                "paper-delta-0.5",
                &[
                    "simulation.boundary=isolated",
                    &format!("simulation.model={model}"),
                    &format!("simulation.kernel={kernel}"),
                    "simulation.grid=32",
                    "simulation.particles=20000",
                ],
            );
            let mut sim = Simulation::new(&p).unwrap();
            let mut worst = 0.0f64;
            for _ in 0..100 {
                sim.step().unwrap();
                let d = sim.diagnostics();
                let p =
                    (d.momentum[0].powi(2) + d.momentum[1].powi(2) + d.momentum[2].powi(2)).sqrt();
                worst = worst.max(p / d.momentum_scale);
            }
            println!("isolated {model} {kernel}: max |P| / sum m|v| = {worst:.2e}");
            // f32 round-off: measured 2.7e-9 (isothermal CIC) to 7.9e-9 (kinetic TSC) over
            // the 100 steps. 1e-7 is 13x the largest; a self-force leak gives ~1e-3.
            assert!(worst < 1e-7, "{model} {kernel}: {worst:e}");
        }
    }
}
