//! The FFT Poisson solvers against the sums they stand for, computed directly in f64, on
//! small grids whose sizes are not multiples of the transposes' 8x8 tiles, with odd and
//! even z lengths; and the same bits on 1, 2, 3 and 8 threads.

use crate::common;

use std::f64::consts::PI;

use vplanet::sim::config::GreenKind;
use vplanet::sim::poisson::CUBE_SELF_POTENTIAL;
use vplanet::sim::{GridShape, IsolatedFftSolver, PeriodicFftSolver, PoissonSolver};

/// A deterministic density with structure on every scale: a clump plus hash noise.
fn density(shape: &GridShape) -> Vec<f32> {
    let [nx, ny, nz] = shape.cells;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rho = Vec::with_capacity(shape.len());
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let noise = (state >> 40) as f64 / (1u64 << 24) as f64;
                let r2 = (i as f64 - 0.3 * nx as f64).powi(2)
                    + (j as f64 - 0.6 * ny as f64).powi(2)
                    + (k as f64 - 0.5 * nz as f64).powi(2);
                rho.push((5.0 * (-r2 / 6.0).exp() + noise) as f32);
            }
        }
    }
    rho
}

/// max |a - b| / max |b|.
fn max_relative(a: &[f32], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((*x as f64 - y).abs()))
        / scale
}

#[test]
fn isolated_solve_is_the_direct_sum_over_cells_of_minus_g_m_over_r() {
    for cells in [[16, 12, 10], [9, 7, 5], [8, 8, 8]] {
        let h = 0.05f64;
        let g = 1.3f64;
        let shape = GridShape {
            cells,
            cell_size: h as f32,
        };
        let rho = density(&shape);
        let mut phi = vec![0.0f32; shape.len()];
        IsolatedFftSolver::new(shape, g).solve(&rho, &mut phi);
        let [_, ny, nz] = cells;
        let pos = |c: usize| [c / (ny * nz), c / nz % ny, c % nz];
        let direct: Vec<f64> = (0..shape.len())
            .map(|a| {
                let pa = pos(a);
                (0..shape.len())
                    .map(|b| {
                        let pb = pos(b);
                        let r = (0..3)
                            .map(|d| (pa[d] as f64 - pb[d] as f64).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        let inv = if r == 0.0 {
                            CUBE_SELF_POTENTIAL
                        } else {
                            1.0 / r
                        };
                        -g * rho[b] as f64 * h * h * h * inv / h
                    })
                    .sum()
            })
            .collect();
        let err = max_relative(&phi, &direct);
        println!("isolated {cells:?}: max |Phi - direct| / max |Phi| = {err:.2e}");
        // f32 transforms of at most 32x24x20 points: each of the six 1D passes adds
        // about log2(n) * 6e-8 relative round-off (~3e-7), a few 1e-7 in all; 1e-5 is a
        // margin of ~10x, and a wrong image, extent or transpose gives errors of 1e-2
        // or more (one cell's neighbour at distance 1 instead of 2 is a factor 2).
        assert!(err < 1e-5, "{cells:?}: {err:e}");
    }
}

#[test]
fn periodic_solve_is_the_green_function_applied_to_the_direct_dft() {
    for (cells, green) in [
        ([5, 6, 7], GreenKind::Paper27),
        ([12, 9, 10], GreenKind::Continuous),
        ([8, 16, 9], GreenKind::Paper27),
    ] {
        let shape = GridShape {
            cells,
            cell_size: 0.1,
        };
        let rho = density(&shape);
        let mut solver = PeriodicFftSolver::new(shape, green, 1.0);
        let mut phi = vec![0.0f32; shape.len()];
        solver.solve(&rho, &mut phi);
        let [nx, ny, nz] = cells;
        let n = shape.len();
        let pos = |c: usize| [c / (ny * nz), c / nz % ny, c % nz];
        let phase = |a: [usize; 3], k: [usize; 3]| {
            2.0 * PI * (a[0] * k[0]) as f64 / nx as f64
                + 2.0 * PI * (a[1] * k[1]) as f64 / ny as f64
                + 2.0 * PI * (a[2] * k[2]) as f64 / nz as f64
        };
        // Every mode's multiplier, from the Laplacian's definition (tests/common), not
        // from the solver's table.
        let multiplier = |k: [usize; 3]| common::green_multiplier(green, &shape, 1.0, k);
        let spectrum: Vec<(f64, f64)> = (0..n)
            .map(|m| {
                let k = pos(m);
                let (mut re, mut im) = (0.0, 0.0);
                for (c, &r) in rho.iter().enumerate() {
                    let p = phase(pos(c), k);
                    re += r as f64 * p.cos();
                    im -= r as f64 * p.sin();
                }
                let g = multiplier(k);
                (re * g, im * g)
            })
            .collect();
        let direct: Vec<f64> = (0..n)
            .map(|c| {
                let a = pos(c);
                spectrum
                    .iter()
                    .enumerate()
                    .map(|(m, &(re, im))| {
                        let p = phase(a, pos(m));
                        re * p.cos() - im * p.sin()
                    })
                    .sum()
            })
            .collect();
        let err = max_relative(&phi, &direct);
        println!("periodic {cells:?} {green:?}: max |Phi - direct| / max |Phi| = {err:.2e}");
        // As above: f32 round-off of a few 1e-7 on grids this small, 1e-5 is a 10x
        // margin; a mode on the wrong multiplier or a misplaced line is O(1).
        assert!(err < 1e-5, "{cells:?}: {err:e}");
    }
}

#[test]
fn solves_are_bit_identical_on_one_two_three_and_eight_threads() {
    let shape = GridShape {
        cells: [24, 20, 18],
        cell_size: 0.1,
    };
    let rho = density(&shape);
    let run = |threads: usize, isolated: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut solver: Box<dyn PoissonSolver> = if isolated {
                Box::new(IsolatedFftSolver::new(shape, 1.0))
            } else {
                Box::new(PeriodicFftSolver::new(shape, GreenKind::Paper27, 1.0))
            };
            let mut phi = vec![0.0f32; shape.len()];
            solver.solve(&rho, &mut phi);
            phi.iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
        })
    };
    for isolated in [false, true] {
        let one = run(1, isolated);
        assert!(one.iter().any(|&b| b != 0), "the potential is not all zero");
        // Three and eight threads oversubscribe two cores and split the lines differently.
        for threads in [2, 3, 8] {
            assert_eq!(
                one,
                run(threads, isolated),
                "isolated: {isolated}, {threads} threads"
            );
        }
    }
}
