//! The second-order pressure flux (`simulation.reconstruction = "linear"`):
//! properties of the scheme measured on plane waves, the Jeans mode, momentum and the
//! cold collapse (run in release: `cargo test --release --test cpu flux_order::`).
//!
//! Plane waves run on thin slabs `[n, 4, 4]`: a wave along x sees no y or z structure, so
//! the slab behaves as n^3 at 1/(n^2/16) of the cost.

use std::f64::consts::PI;

use crate::common::{linear_fit, mode_amplitude, mode_amplitude_of, preset, track_mode};
use vplanet::sim::Simulation;

/// A sound wave (c = 1, lambda = box = 1, gravity off) at `cells` per wavelength, CIC,
/// `per_cell` particles per cell on a lattice, with the given extra overrides.
fn wave(cells: usize, per_cell: usize, extra: &[&str]) -> vplanet::sim::Preset {
    let grid = format!("simulation.grid=[{cells}, 4, 4]");
    let particles = format!("simulation.particles={}", cells * 16 * per_cell);
    let mut sets: Vec<&str> = vec![&grid, &particles];
    sets.extend_from_slice(extra);
    preset("sound-wave", &sets)
}

/// Speed (in units of c) and -ln(A(t_end)/A(0)) of the fitted wave over `periods`.
fn speed_and_decay(p: &vplanet::sim::Preset, periods: f64) -> (f64, f64) {
    let c = p.simulation.temperature.sqrt();
    let k = 2.0 * PI / p.wavelength();
    let mut sim = Simulation::new(p).unwrap();
    let t_end = periods * p.wavelength() / c;
    let (t, amp, phase) = track_mode(&mut sim, k, t_end);
    let (slope, _) = linear_fit(&t, &phase);
    let log_amp: Vec<f64> = amp.iter().map(|a| a.ln()).collect();
    let (rate, _) = linear_fit(&t, &log_amp);
    (-slope / k / c, -rate * t_end)
}

#[test]
fn linear_reconstruction_cuts_the_sound_wave_damping_by_8x_at_32_cells() {
    let periods = 2.0;
    let (v0, d0) = speed_and_decay(&wave(32, 8, &[]), periods);
    println!("constant: speed {v0:.5} c, -ln A over two periods {d0:.4}");
    // The first-order flux damps at c h k^2 / 4: -ln A = 2 pi^2 h / lambda * periods
    // = 0.617 at 32 cells over two periods (measured 0.62); 10% for the fit.
    let theory = PI * PI / 32.0 * 2.0;
    assert!(
        (d0 / theory - 1.0).abs() < 0.1,
        "constant decay {d0} vs {theory}"
    );
    for limiter in ["minmod", "van_leer", "mc"] {
        let lim = format!("simulation.limiter={limiter}");
        let (v, d) = speed_and_decay(
            &wave(32, 8, &["simulation.reconstruction=linear", &lim]),
            periods,
        );
        println!(
            "linear {limiter}: speed {v:.5} c, -ln A over two periods {d:.4} ({:.3} of constant)",
            d / d0
        );
        // The tolerances: the decay at most 1/8 of first order, the speed within
        // 0.5% (the dispersion error is ~8 (h/lambda)^2 = 0.8% for the first-order flux at
        // 32 cells, METHOD.md). Measured: minmod 0.099 of first order, van Leer 0.025,
        // MC 0.011; speeds 0.998-0.999 c. All three pass; minmod with little margin.
        {
            assert!(d <= d0 / 8.0, "{limiter}: decay {d} vs first order {d0}");
            assert!(d > -0.01, "{limiter}: the wave must not grow ({d})");
            assert!((v - 1.0).abs() < 0.005, "{limiter}: speed {v} c");
        }
    }
}

/// Relative error of the wave's complex Fourier amplitude after `periods` against the
/// exact travelling wave a(0) exp(-i c k t). For a single mode (A = 1e-3, so harmonics are
/// O(A^2)), the error field is itself one sinusoid and this is exactly the L1 error of the
/// density perturbation divided by its own L1 norm.
fn wave_error(p: &vplanet::sim::Preset, periods: f64) -> f64 {
    let c = p.simulation.temperature.sqrt();
    let k = 2.0 * PI / p.wavelength();
    let mut sim = Simulation::new(p).unwrap();
    let (re0, im0) = mode_amplitude(&sim, k);
    let t_end = periods * p.wavelength() / c;
    sim.advance_past(t_end).unwrap();
    let at = sim.predict(t_end).unwrap();
    let (re, im) = mode_amplitude_of(&at.particles, k);
    let (s, co) = (c * k * t_end).sin_cos();
    // a(0) exp(-i w t)
    let (ere, eim) = (re0 * co + im0 * s, im0 * co - re0 * s);
    ((re - ere).powi(2) + (im - eim).powi(2)).sqrt() / (re0 * re0 + im0 * im0).sqrt()
}

/// The lattice has 4 particles per cell along x (64 per cell) and A = 3e-3. Measured: with
/// 2 per cell along x (the presets' 8 per cell) the error stalls at ~1.6e-3 at 128 cells,
/// a particle-discreteness floor that the first-order flux shows too (its phase error
/// stays at 2.2e-3 rad per period from 128 to 256 cells); with an odd number per cell
/// along x (27 per cell) the CIC density of the moving lattice carries a grid-scale
/// wiggle that the limiter reads as extrema, and the scheme is first order (slope 0.8).
/// A = 3e-3 keeps f32 position rounding (which grows as 1/A) below the error at 128 cells.
#[test]
fn linear_reconstruction_converges_at_second_order() {
    let resolutions = [16usize, 32, 64, 128];
    let slope_of = |extra: &[&str]| {
        let mut sets = vec!["initial.amplitude=3e-3"];
        sets.extend_from_slice(extra);
        let errors: Vec<f64> = resolutions
            .iter()
            .map(|&n| wave_error(&wave(n, 64, &sets), 1.0))
            .collect();
        let lx: Vec<f64> = resolutions.iter().map(|&n| (n as f64).ln()).collect();
        let ly: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
        (-linear_fit(&lx, &ly).0, errors)
    };
    let (s0, e0) = slope_of(&[]);
    println!("constant: L1 errors {e0:?}, slope {s0:.3}");
    // First order: the damping error 2 pi^2 h / lambda per period dominates.
    assert!(
        (0.8..1.3).contains(&s0),
        "constant: slope {s0} (first order)"
    );
    for limiter in ["minmod", "van_leer", "mc"] {
        let lim = format!("simulation.limiter={limiter}");
        let (s, e) = slope_of(&["simulation.reconstruction=linear", &lim]);
        println!("linear {limiter}: L1 errors {e:?}, slope {s:.3}");
        // The tolerance: slope >= 1.8 over 16..128 cells per wavelength.
        // Measured: minmod 1.99, van Leer 2.18, MC 2.10 (MC has the smallest errors,
        // 5.7e-4 at 128 cells against 6.6e-4 and 2.0e-3).
        assert!(s >= 1.8, "{limiter}: slope {s}");
    }
}

#[test]
fn linear_reconstruction_jeans_growth_is_within_half_a_percent() {
    let run = |extra: &[&str]| {
        let p = preset("jeans-unstable", extra);
        let c2 = p.simulation.temperature;
        let k = 2.0 * PI / p.wavelength();
        let expected = (4.0 * PI * p.initial.density - c2 * k * k).sqrt();
        let mut sim = Simulation::new(&p).unwrap();
        let (t, amp, _) = track_mode(&mut sim, k, 0.4);
        let (tf, lf): (Vec<f64>, Vec<f64>) = t
            .iter()
            .zip(&amp)
            .filter(|(t, _)| **t >= 0.05)
            .map(|(t, a)| (*t, a.ln()))
            .unzip();
        linear_fit(&tf, &lf).0 / expected
    };
    let first = run(&[]);
    println!("Jeans n_J = 2, 64 cells: growth / theory: constant {first:.4}");
    for limiter in ["minmod", "van_leer", "mc"] {
        let lim = format!("simulation.limiter={limiter}");
        let second = run(&["simulation.reconstruction=linear", &lim]);
        println!("Jeans n_J = 2, 64 cells: growth / theory: linear {limiter} {second:.4}");
        // The tolerance: >= 0.995 of linear theory (first order: 0.9855); the
        // fit of ln A over t in [0.05, 0.4] (4 e-foldings) is good to ~1e-3.
        assert!(second >= 0.995, "linear {limiter}: {second}");
        assert!(
            second < 1.005,
            "linear {limiter}: {second} faster than theory"
        );
        assert!(
            first < second,
            "constant {first} vs linear {limiter} {second}"
        );
    }
}

#[test]
fn linear_reconstruction_conserves_momentum_to_round_off() {
    for model in ["isothermal", "adiabatic"] {
        for kernel in ["ngp", "cic", "tsc"] {
            for boundary in ["periodic", "isolated"] {
                let p = preset(
                    "paper-delta-0.5",
                    &[
                        &format!("simulation.model={model}"),
                        &format!("simulation.kernel={kernel}"),
                        &format!("simulation.boundary={boundary}"),
                        "simulation.reconstruction=linear",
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
                    let m = (d.momentum[0].powi(2) + d.momentum[1].powi(2) + d.momentum[2].powi(2))
                        .sqrt();
                    worst = worst.max(m / d.momentum_scale);
                }
                println!("linear {model} {kernel} {boundary}: max |P| / sum m|v| = {worst:.2e}");
                // As for the first-order flux: f32 round-off is ~1e-8; a face computed
                // differently by its two cells, or a slope reaching across an empty cell
                // into a pressure, leaks at ~1e-3 or more.
                assert!(worst < 1e-5, "{model} {kernel} {boundary}: {worst:e}");
            }
        }
    }
}

#[test]
fn gravity_only_runs_do_not_depend_on_the_flux_options() {
    // The kinetic cold collapse, and an isothermal one at T = 0 (zero pressure and sound
    // speed: every face carries zero), are bit-identical under every flux option.
    for model in ["kinetic", "isothermal"] {
        let run = |extra: &[&str]| {
            let model = format!("simulation.model={model}");
            let mut sets = vec![
                "simulation.grid=32",
                "simulation.particles=20000",
                "simulation.temperature=0",
                model.as_str(),
            ];
            sets.extend_from_slice(extra);
            let mut sim = Simulation::new(&preset("cold-collapse", &sets)).unwrap();
            let mut rows = vec![];
            for _ in 0..30 {
                sim.step().unwrap();
                rows.push(sim.diagnostics());
            }
            (rows, sim.particles().clone())
        };
        let base = run(&[]);
        for extra in [
            &["simulation.reconstruction=linear"][..],
            &["simulation.surface=literal"][..],
            &[
                "simulation.reconstruction=linear",
                "simulation.surface=literal",
            ][..],
        ] {
            let other = run(extra);
            assert!(base.0 == other.0, "{model} {extra:?}: diagnostics differ");
            assert!(base.1 == other.1, "{model} {extra:?}: particles differ");
        }
    }
}

#[test]
fn bad_flux_options_are_refused_naming_the_key_and_the_allowed_values() {
    for (set, key, allowed) in [
        (
            "simulation.surface=soft",
            "simulation.surface",
            "`vacuum` or `literal`",
        ),
        (
            "simulation.reconstruction=cubic",
            "simulation.reconstruction",
            "`constant` or `linear`",
        ),
        (
            "simulation.limiter=superbee",
            "simulation.limiter",
            "`minmod`, `van_leer`, `mc`",
        ),
    ] {
        let err = vplanet::sim::Preset::load("paper-delta-0.5", &[set.to_string()])
            .expect_err(set)
            .to_string();
        assert!(
            err.contains(key) && err.contains(allowed) && err.contains("paper-delta-0.5"),
            "{set}: {err}"
        );
    }
    // The defaults are the paper's flux with the momentum-conserving surface.
    let p = preset("paper-delta-0.5", &[]);
    let s = &p.simulation;
    assert_eq!(format!("{:?}", s.surface), "Vacuum");
    assert_eq!(format!("{:?}", s.reconstruction), "Constant");
}
