//! Physics checks of the simulation core (run in release: `cargo test --release`).
//!
//! Each tolerance is stated next to its assertion with the reason for it.

use crate::common;

use std::f64::consts::PI;

use crate::common::{linear_fit, preset, track_mode};
use vplanet::sim::config::{GreenKind, KernelKind};
use vplanet::sim::{GridShape, PeriodicFftSolver, PoissonSolver, Simulation};

fn cos_mode_density(shape: &GridShape, mode: [usize; 3], rho0: f64, amp: f64) -> Vec<f32> {
    let [nx, ny, nz] = shape.cells;
    let mut rho = Vec::with_capacity(shape.len());
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let phase = 2.0
                    * PI
                    * (mode[0] as f64 * i as f64 / nx as f64
                        + mode[1] as f64 * j as f64 / ny as f64
                        + mode[2] as f64 * k as f64 / nz as f64);
                rho.push((rho0 + amp * phase.cos()) as f32);
            }
        }
    }
    rho
}

/// Largest |Phi - expected cos mode| relative to the mode's amplitude.
fn mode_error(shape: &GridShape, phi: &[f32], mode: [usize; 3], expected_amp: f64) -> f64 {
    let unit = cos_mode_density(shape, mode, 0.0, 1.0);
    phi.iter()
        .zip(&unit)
        .map(|(&p, &u)| (p as f64 - expected_amp * u as f64).abs())
        .fold(0.0, f64::max)
        / expected_amp.abs()
}

#[test]
fn poisson_single_mode_is_exactly_the_discrete_green_function() {
    for (cells, mode) in [
        ([32, 32, 32], [1, 0, 0]),
        ([32, 32, 32], [0, 2, 0]),
        ([32, 32, 32], [1, 2, 3]),
        ([16, 8, 32], [3, 1, 5]),
    ] {
        let shape = GridShape {
            cells,
            cell_size: 0.1,
        };
        let rho = cos_mode_density(&shape, mode, 0.7, 0.05);
        let mut solver = PeriodicFftSolver::new(shape, GreenKind::Paper27, 1.0);
        let mut phi = vec![0.0; shape.len()];
        solver.solve(&rho, &mut phi);
        // The multiplier of eq. (27) for this mode, from the stencil's definition (not the
        // solver's table), times Ntot (the forward DFT of a cosine of amplitude A is
        // A Ntot / 2 at +k and -k).
        let expected = 0.05
            * common::green_multiplier(GreenKind::Paper27, &shape, 1.0, mode)
            * shape.len() as f64;
        let err = mode_error(&shape, &phi, mode, expected);
        // f32 transforms of 32^3 points: round-off about log2(N) * 6e-8 relative per pass,
        // and the mean density 0.7 (14x the amplitude) is removed exactly; 1e-5 leaves a
        // margin of ~10x over what f32 achieves and is far below any formula error (a
        // wrong sign or factor gives O(1)).
        assert!(
            err < 1e-5,
            "{cells:?} mode {mode:?}: relative error {err:e}"
        );
        assert!(
            expected < 0.0,
            "an overdensity must sit in a potential well"
        );
    }
}

#[test]
fn the_paper_stencil_applied_to_the_solved_potential_returns_four_pi_g_rho() {
    // Eq. (27) is the inverse of the 27-point Laplacian (1/36h^2)[-152 centre, 16 per
    // face, 4 per edge, 1 per corner]. Applied here in real space, in f64, to the
    // solver's potential of a density with structure on every scale, it must give back
    // 4 pi G (rho - mean rho): an oracle that shares nothing with the solver but the grid.
    let shape = GridShape {
        cells: [16, 12, 20],
        cell_size: 0.1,
    };
    let [nx, ny, nz] = shape.cells;
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let rho: Vec<f32> = (0..shape.len())
        .map(|c| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let (i, j) = (c / (ny * nz), c / nz % ny);
            let clump = (-((i as f64 - 5.0).powi(2) + (j as f64 - 7.0).powi(2)) / 4.0).exp();
            (2.0 * clump + (state >> 40) as f64 / (1u64 << 24) as f64) as f32
        })
        .collect();
    let g = 1.7;
    let mut solver = PeriodicFftSolver::new(shape, GreenKind::Paper27, g);
    let mut phi = vec![0.0f32; shape.len()];
    solver.solve(&rho, &mut phi);
    let mean = rho.iter().map(|&r| r as f64).sum::<f64>() / shape.len() as f64;
    let h = shape.cell_size as f64;
    let at = |i: isize, j: isize, k: isize| {
        let w = |a: isize, n: usize| a.rem_euclid(n as isize) as usize;
        phi[shape.index(w(i, nx), w(j, ny), w(k, nz))] as f64
    };
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for i in 0..nx as isize {
        for j in 0..ny as isize {
            for k in 0..nz as isize {
                let mut lap = 0.0;
                for a in -1..=1isize {
                    for b in -1..=1isize {
                        for c in -1..=1isize {
                            let weight = match a.abs() + b.abs() + c.abs() {
                                0 => -152.0,
                                1 => 16.0,
                                2 => 4.0,
                                _ => 1.0,
                            };
                            lap += weight * at(i + a, j + b, k + c);
                        }
                    }
                }
                lap /= 36.0 * h * h;
                let want = 4.0
                    * PI
                    * g
                    * (rho[shape.index(i as usize, j as usize, k as usize)] as f64 - mean);
                worst = worst.max((lap - want).abs());
                scale = scale.max(want.abs());
            }
        }
    }
    let err = worst / scale;
    println!("27-point Laplacian of Phi vs 4 pi G (rho - mean): {err:.2e} of max");
    // Measured 9.2e-7: the potential's f32 round-off, amplified by the stencil's
    // cancellation (weights up to 152/36 over h^2). 1e-5 is a 10x margin; a wrong stencil
    // weight or Green's factor is O(1e-2) or more.
    assert!(err < 1e-5, "{err:e}");
}

#[test]
fn poisson_error_against_the_continuum_falls_as_h_squared() {
    let box_size = 3.2;
    let mut errors = vec![];
    for n in [32usize, 64] {
        let shape = GridShape {
            cells: [n; 3],
            cell_size: (box_size / n as f64) as f32,
        };
        let rho = cos_mode_density(&shape, [2, 0, 0], 1.0, 0.1);
        let mut solver = PeriodicFftSolver::new(shape, GreenKind::Paper27, 1.0);
        let mut phi = vec![0.0; shape.len()];
        solver.solve(&rho, &mut phi);
        let k = 2.0 * PI * 2.0 / box_size;
        let continuum = -4.0 * PI * 0.1 / (k * k);
        errors.push(mode_error(&shape, &phi, [2, 0, 0], continuum));
    }
    let ratio = errors[0] / errors[1];
    println!(
        "continuum error: 32^3 {:.3e}, 64^3 {:.3e}, ratio {ratio:.3}",
        errors[0], errors[1]
    );
    // Second order: halving h divides the error by 4. The leading term is
    // (k h)^2 / 12 with corrections of relative size (k h)^2 ~ 0.2 at 32 cells per
    // half-box wavelength; 4 +- 0.4 accepts those and rejects first order (2) and exact (inf).
    assert!((ratio - 4.0).abs() < 0.4, "ratio {ratio}");
    // The continuous Green's function reproduces the continuum to round-off.
    let shape = GridShape {
        cells: [32; 3],
        cell_size: 0.1,
    };
    let rho = cos_mode_density(&shape, [1, 0, 0], 1.0, 0.1);
    let mut solver = PeriodicFftSolver::new(shape, GreenKind::Continuous, 1.0);
    let mut phi = vec![0.0; shape.len()];
    solver.solve(&rho, &mut phi);
    let k = 2.0 * PI / 3.2;
    let err = mode_error(&shape, &phi, [1, 0, 0], -4.0 * PI * 0.1 / (k * k));
    assert!(err < 1e-5, "continuous Green: {err:e}");
}

#[test]
fn momentum_is_conserved_to_round_off_for_every_kernel_and_model() {
    for model in ["kinetic", "isothermal", "adiabatic"] {
        for kernel in ["ngp", "cic", "tsc"] {
            let p = preset(
                "paper-delta-0.5",
                &[
                    &format!("simulation.model={model}"),
                    &format!("simulation.kernel={kernel}"),
                    "simulation.grid=32",
                    "simulation.particles=20000",
                    "simulation.sort_every=3",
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
            println!("{model} {kernel}: max |P| / sum m|v| = {worst:.2e}");
            // f32 round-off gives ~1e-8 here; a flux that leaks at empty cells or a kernel
            // mismatch between deposit and interpolation gives ~1e-3 (docs/method.md).
            assert!(worst < 1e-5, "{model} {kernel}: {worst:e}");
        }
    }
}

#[test]
fn grid_mass_equals_total_mass_for_every_kernel() {
    for kernel in [KernelKind::Ngp, KernelKind::Cic, KernelKind::Tsc] {
        let name = format!("{kernel:?}").to_lowercase();
        let p = preset(
            "paper-delta-0.5",
            &[
                &format!("simulation.kernel={name}"),
                "simulation.grid=32",
                "simulation.particles=50000",
            ],
        );
        let mut sim = Simulation::new(&p).unwrap();
        for _ in 0..5 {
            sim.step().unwrap();
        }
        let h3 = sim.shape().cell_volume() as f64;
        let grid_mass: f64 = sim.density_grid().iter().map(|&r| r as f64 * h3).sum();
        let total = sim.particles().particle_mass as f64 * sim.particles().len() as f64;
        let err = (grid_mass / total - 1.0).abs();
        // The weights sum to 1 for each particle (to f32 epsilon, 6e-8) and cells accumulate
        // at most a few hundred particles in f32: 1e-6 is 10x that round-off.
        assert!(
            err < 1e-6,
            "{name}: grid mass {grid_mass} vs {total}: {err:e}"
        );
    }
}

/// r50(t) / r50(0) of a uniform sphere in a periodic box: the half-mass shell obeys
/// r'' = -G M(<r) / r^2 + (4 pi / 3) G rho_bar r (the periodic solver removes rho_bar).
fn shell_radius(r0: f64, m_inside: f64, rho_bar: f64, t: f64) -> f64 {
    let acc = |r: f64| -m_inside / (r * r) + 4.0 * PI / 3.0 * rho_bar * r;
    let steps = ((t / 1e-4).ceil() as usize).max(1);
    let dt = t / steps as f64;
    let (mut r, mut v) = (r0, 0.0);
    for _ in 0..steps {
        let (k1r, k1v) = (v, acc(r));
        let (k2r, k2v) = (v + 0.5 * dt * k1v, acc(r + 0.5 * dt * k1r));
        let (k3r, k3v) = (v + 0.5 * dt * k2v, acc(r + 0.5 * dt * k2r));
        let (k4r, k4v) = (v + dt * k3v, acc(r + dt * k3r));
        r += dt / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    r / r0
}

#[test]
fn cold_collapse_follows_the_shell_equation_with_periodic_background() {
    let p = preset("cold-collapse", &[]);
    assert!(p.simulation.particles >= 1 << 18);
    assert_eq!(p.simulation.kernel, KernelKind::Cic);
    let rho0 = 3.0 / (4.0 * PI);
    let t_ff = (3.0 * PI / (32.0 * rho0)).sqrt();
    let rho_bar = 1.0 / 3.2f64.powi(3);
    let mut sim = Simulation::new(&p).unwrap();
    let r0 = sim.diagnostics().r50;
    let mut worst = 0.0f64;
    println!("  t/t_ff   r50/r50(0)  shell      diff");
    for f in 1..=9 {
        let t = 0.1 * f as f64 * t_ff;
        sim.advance_past(t).unwrap();
        let d = sim.diagnostics_at(t).unwrap();
        let expected = shell_radius(r0, 0.5, rho_bar, d.time);
        let diff = d.r50 / r0 - expected;
        println!(
            "  {:.1}      {:.5}     {:.5}    {diff:+.2e}",
            0.1 * f as f64,
            d.r50 / r0,
            expected
        );
        worst = worst.max(diff.abs());
    }
    // The tolerance: 2e-3 of r50(0) up to 0.9 t_ff. Measured ~5e-4: the residue
    // is the grid's softening of the edge and the sampling noise of 2^18 particles.
    assert!(worst < 2e-3, "worst deviation {worst:e}");
}

#[test]
fn isothermal_sound_wave_travels_at_c() {
    // CIC: NGP cannot carry a small wave (its density does not change until a particle
    // crosses a cell face). Lattice start, 8 particles per cell, 64 cells per wavelength.
    let p = preset("sound-wave", &[]);
    let c = p.simulation.temperature.sqrt();
    let k = 2.0 * PI / p.wavelength();
    let mut sim = Simulation::new(&p).unwrap();
    let (t, amp, phase) = track_mode(&mut sim, k, p.simulation.t_end);
    let (slope, _) = linear_fit(&t, &phase);
    let speed = -slope / k;
    let log_amp: Vec<f64> = amp.iter().map(|a| a.ln()).collect();
    let (decay, _) = linear_fit(&t, &log_amp);
    let h = p.cell_size();
    println!(
        "speed {:.5} c, amplitude rate {decay:.4} per unit time (c h k^2 / 4 = {:.4})",
        speed / c,
        c * h * k * k / 4.0
    );
    // The tolerance: 1%. The scheme's dispersion error at 64 cells per wavelength
    // is about 8 (h / lambda)^2 = 0.2% (docs/method.md).
    assert!((speed / c - 1.0).abs() < 0.01, "speed {speed} vs c {c}");
    // The flux's velocity term damps the wave (numerical viscosity) at the leading-order
    // rate c h k^2 / 4 (docs/method.md). Measured 1.016 of it at 64 cells per
    // wavelength; 10 % leaves room for the higher-order terms, and a factor 2 in the
    // viscous term (the tau/(2h) of eq. 15) fails.
    let estimate = c * h * k * k / 4.0;
    assert!(
        (-decay / estimate - 1.0).abs() < 0.1,
        "decay rate {decay} vs c h k^2 / 4 = {estimate}"
    );
}

#[test]
fn jeans_unstable_mode_grows_at_the_linear_rate() {
    // CIC for the same reason as the sound wave.
    let p = preset("jeans-unstable", &[]);
    let c2 = p.simulation.temperature;
    let k = 2.0 * PI / p.wavelength();
    let rho0 = p.initial.density;
    let expected = (4.0 * PI * rho0 - c2 * k * k).sqrt();
    let mut sim = Simulation::new(&p).unwrap();
    let (t, amp, _) = track_mode(&mut sim, k, 0.4);
    let (tf, lf): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(&amp)
        .filter(|(t, _)| **t >= 0.05)
        .map(|(t, a)| (*t, a.ln()))
        .unzip();
    let (rate, _) = linear_fit(&tf, &lf);
    println!(
        "growth rate {rate:.4} vs linear theory {expected:.4}: {:.4}",
        rate / expected
    );
    // The tolerance: 3% at 64 cells per wavelength (a reference implementation
    // measured 0.985; the deficit is the flux's numerical viscosity).
    assert!(
        (rate / expected - 1.0).abs() < 0.03,
        "rate {rate} vs {expected}"
    );
}

#[test]
fn jeans_stable_mode_oscillates_at_the_reduced_frequency() {
    let p = preset("jeans-stable", &[]);
    let c = p.simulation.temperature.sqrt();
    let k = 2.0 * PI / p.wavelength();
    let rho0 = p.initial.density;
    let n_j = (4.0 * PI * rho0).sqrt() / (c * k);
    assert!(
        (n_j - 0.5).abs() < 1e-9,
        "preset must have n_J = 0.5, has {n_j}"
    );
    let expected = c * k * (1.0 - n_j * n_j).sqrt();
    let mut sim = Simulation::new(&p).unwrap();
    let (t, _, phase) = track_mode(&mut sim, k, p.simulation.t_end);
    let (slope, _) = linear_fit(&t, &phase);
    println!(
        "omega {:.4} vs {expected:.4}: {:.4}",
        -slope,
        -slope / expected
    );
    // The tolerance: 1% (dispersion error ~0.2% at 64 cells per wavelength).
    assert!(
        (-slope / expected - 1.0).abs() < 0.01,
        "omega {} vs {expected}",
        -slope
    );
}

#[test]
fn same_seed_gives_identical_runs_on_one_two_three_and_eight_threads() {
    let p = preset(
        "paper-delta-0.5",
        &[
            "simulation.grid=32",
            "simulation.particles=30000",
            "simulation.kernel=cic",
            "simulation.sort_every=2",
        ],
    );
    let run = |threads: usize| {
        common::on_threads(threads, || {
            let mut sim = Simulation::new(&p).unwrap();
            let mut rows = vec![sim.diagnostics()];
            for _ in 0..30 {
                sim.step().unwrap();
                rows.push(sim.diagnostics());
            }
            (rows, sim.checkpoint())
        })
    };
    let one = run(1);
    // Bit-identical, not close: every reduction uses fixed chunks summed in order. Three
    // and eight threads oversubscribe this 2-core machine: the split of work between
    // threads changes, the bits must not. The checkpoint is the whole state a run
    // continues from (every particle field in its order, time, step, last step, sort
    // state, the Courant maxima); the grids are computed from it.
    for threads in [2, 3, 8] {
        let other = run(threads);
        assert!(
            one.0 == other.0,
            "diagnostics differ between 1 and {threads} threads"
        );
        assert!(
            one.1 == other.1,
            "the state (checkpoint) differs between 1 and {threads} threads"
        );
    }
}

#[test]
fn a_nan_stops_the_run_naming_the_step_and_quantity() {
    let p = preset(
        "paper-delta-0.5",
        &["simulation.grid=16", "simulation.particles=1000"],
    );
    let mut sim = Simulation::new(&p).unwrap();
    sim.step().unwrap();
    let mut particles = sim.particles().clone();
    particles.vx[17] = f32::NAN;
    let err = Simulation::from_particles(&p, particles, sim.time())
        .err()
        .expect("must fail");
    let msg = err.to_string();
    assert!(
        msg.contains("non-finite") && msg.contains("step 1"),
        "{msg}"
    );
}

#[test]
fn a_run_restored_from_a_checkpoint_continues_bit_identically() {
    for sets in [
        &[
            "simulation.grid=32",
            "simulation.particles=20000",
            "simulation.kernel=cic",
        ][..],
        &[
            "simulation.grid=32",
            "simulation.particles=20000",
            "simulation.boundary=isolated",
            "simulation.model=kinetic",
        ][..],
    ] {
        let p = preset("paper-delta-0.5", sets);
        let mut sim = Simulation::new(&p).unwrap();
        for _ in 0..17 {
            sim.step().unwrap();
        }
        let checkpoint = sim.checkpoint();
        // The preset travels as text (as in a snapshot file).
        let text = p.to_toml();
        let reread = vplanet::sim::Preset::from_toml(&text, "checkpoint", &[]).unwrap();
        assert_eq!(reread.simulation, p.simulation);
        assert_eq!(reread.initial, p.initial);
        let mut restored = Simulation::restore(&reread, checkpoint).unwrap();
        for _ in 0..23 {
            sim.step().unwrap();
            restored.step().unwrap();
            // Bit-identical: same time steps, same diagnostics, same particles.
            assert_eq!(sim.diagnostics(), restored.diagnostics(), "{sets:?}");
        }
        assert!(
            sim.particles() == restored.particles(),
            "{sets:?}: particles differ"
        );
    }
}

/// Largest |P| / sum m|v| over `steps` steps, the time reached and the last sum m|v|.
fn worst_momentum(p: &vplanet::sim::Preset, steps: usize) -> (f64, f64, f64) {
    let mut sim = Simulation::new(p).unwrap();
    let mut worst = 0.0f64;
    let mut scale = 0.0;
    for _ in 0..steps {
        sim.step().unwrap();
        let d = sim.diagnostics();
        let m = (d.momentum[0].powi(2) + d.momentum[1].powi(2) + d.momentum[2].powi(2)).sqrt();
        worst = worst.max(m / d.momentum_scale);
        scale = d.momentum_scale;
    }
    (worst, sim.time(), scale)
}

#[test]
fn literal_surface_leaks_momentum_at_a_bounded_rate() {
    // `surface = "literal"`: eq. (14) with the empty side at rho = u = p = 0. A surface
    // face pushes only its massive cell (p_L / 2 plus the drag term), with no partner to
    // push back, so the face forces no longer telescope: the net force on the gas is the
    // sum of the surface-face forces, which cancels only as far as the noisy, jagged
    // surface is symmetric. This is a property of the rule, not a bug; it is measured here
    // against that estimate.
    for (model, kernel, boundary, reading) in [
        ("isothermal", "ngp", "periodic", "absolute"),
        ("isothermal", "ngp", "periodic", "relative"),
        ("isothermal", "cic", "periodic", "absolute"),
        ("isothermal", "tsc", "periodic", "absolute"),
        ("adiabatic", "ngp", "periodic", "absolute"),
        ("adiabatic", "cic", "periodic", "absolute"),
        ("isothermal", "ngp", "isolated", "relative"),
        ("isothermal", "cic", "isolated", "relative"),
    ] {
        let sets = |surface: &str| {
            preset(
                "paper-delta-0.5",
                &[
                    &format!("simulation.model={model}"),
                    &format!("simulation.kernel={kernel}"),
                    &format!("simulation.boundary={boundary}"),
                    &format!("simulation.surface={surface}"),
                    &format!("initial.dispersion_mode={reading}"),
                    "simulation.grid=32",
                    "simulation.particles=20000",
                    "simulation.sort_every=3",
                ],
            )
        };
        let p = sets("literal");
        let (literal, time, scale) = worst_momentum(&p, 100);
        let (vacuum, _, _) = worst_momentum(&sets("vacuum"), 100);
        // Estimate of the leak: a surface face carries about half the edge pressure,
        // p0 h^2 / 2 with p0 the initial pressure (T rho0, or S rho0^gamma), and a sphere
        // of radius R on the grid exposes 6 pi R^2 / h^2 faces; their forces cancel up to
        // shot noise, sqrt(faces) face forces, applied for the time of the run.
        let h = p.cell_size();
        let rho0 = 3.0 / (4.0 * PI * p.initial.radius.powi(3));
        let p0 = match model {
            "isothermal" => p.simulation.temperature * rho0,
            _ => p.simulation.entropy * rho0.powf(p.simulation.gamma),
        };
        let faces = 6.0 * PI * (p.initial.radius / h).powi(2);
        let estimate = faces.sqrt() * 0.5 * p0 * h * h * time / scale;
        println!(
            "{model} {kernel} {boundary} {reading}: max |P| / sum m|v| over 100 steps (t = {time:.2}): literal {literal:.2e} (estimate {estimate:.2e}, ratio {:.2}), vacuum {vacuum:.2e}",
            literal / estimate
        );
        // The same run with the vacuum rule stays at f32 round-off (~1e-8, the momentum
        // test); the literal leak must be far above that: it is real, and the option is
        // wired through.
        assert!(
            vacuum < 1e-5,
            "{model} {kernel} {boundary}: vacuum {vacuum:e}"
        );
        assert!(
            literal > 100.0 * vacuum.max(1e-8),
            "{model} {kernel} {boundary}: literal {literal:e} is not above round-off"
        );
        // The estimate is an upper bound: it takes the full initial pressure at every
        // surface face and a force pattern that stays the same for the whole run. Measured
        // (32^3, 20k particles, 100 steps): NGP 0.11-0.41 of it (|P| / sum m|v| = 3.5e-3 to
        // 2.1e-2), CIC 0.01-0.06 and TSC 0.002 (their density tapers over one or two cells,
        // so the surface cells carry a fraction of p0 and the surface is smoother). A leak
        // above the estimate means an interior face that is not antisymmetric.
        assert!(
            literal < estimate,
            "{model} {kernel} {boundary} {reading}: literal {literal:e} above the estimate {estimate:e}"
        );
    }
}
