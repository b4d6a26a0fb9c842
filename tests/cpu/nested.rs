//! Nested grids (`simulation.levels`): the coarse levels around the isolated grid give
//! particles that leave it the gravity of the whole mass. Against references outside the
//! code: direct summation of G m / r^2 over every particle, and Kepler's third law for a
//! test particle whose orbit reaches three times the fine box's half-width (run in
//! release: `cargo test --release --test cpu nested::`).

use crate::common;

use std::f64::consts::PI;

use crate::common::preset;
use vplanet::sim::{Particles, Preset, Simulation};

/// A small deterministic generator (xorshift64*), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn unit_vector(&mut self) -> [f64; 3] {
        let z = 2.0 * self.next() - 1.0;
        let phi = 2.0 * PI * self.next();
        let s = (1.0 - z * z).sqrt();
        [s * phi.cos(), s * phi.sin(), z]
    }
}

/// A Plummer sphere of scale `a` and unit mass (G = 1) at `centre`, truncated at
/// `r_max`, with velocities from its distribution function (Aarseth, Henon & Wielen
/// 1974) limited to energies below the potential at `r_max`, so that no orbit of the
/// static model leaves the sphere: the mass stays inside `r_max` to within the grid's
/// softening of the potential.
fn plummer(n: usize, a: f64, r_max: f64, centre: [f64; 3], rng: &mut Rng) -> Vec<[f64; 6]> {
    let phi = |r: f64| -1.0 / (r * r + a * a).sqrt();
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let x = rng.next().max(1e-12);
        let r = a / (x.powf(-2.0 / 3.0) - 1.0).sqrt();
        if r >= r_max {
            continue;
        }
        let v_esc = (-2.0 * phi(r)).sqrt();
        let v = loop {
            let q = rng.next();
            let g = q * q * (1.0 - q * q).powf(3.5);
            if 0.1 * rng.next() < g && 0.5 * (q * v_esc).powi(2) + phi(r) < phi(r_max) {
                break q * v_esc;
            }
        };
        let (p, u) = (rng.unit_vector(), rng.unit_vector());
        out.push([
            centre[0] + r * p[0],
            centre[1] + r * p[1],
            centre[2] + r * p[2],
            v * u[0],
            v * u[1],
            v * u[2],
        ]);
    }
    // At rest at `centre`: the sample's own mean position and velocity (of order
    // r / sqrt(n) and v / sqrt(n)) removed, or the sphere drifts away from the orbit's
    // focus.
    for k in 0..6 {
        let mean = out.iter().map(|b| b[k]).sum::<f64>() / n as f64;
        let target = if k < 3 { centre[k] } else { 0.0 };
        out.iter_mut().for_each(|b| b[k] += target - mean);
    }
    out
}

/// A kinetic (pressureless), isolated preset on a 32^3 grid of h = 0.1 with `levels`
/// coarse levels of 32 cells (twice the side each: cells 0.2, 0.4, 0.8).
fn nested_preset(levels: u32) -> Preset {
    preset(
        "cold-collapse",
        &[
            "simulation.boundary=isolated",
            "simulation.grid=32",
            "simulation.model=kinetic",
            "simulation.kernel=cic",
            "simulation.cfl=0.5",
            &format!("simulation.levels={levels}"),
            "simulation.level_grid=32",
        ],
    )
}

fn particles(bodies: &[[f64; 6]]) -> Particles {
    let col = |k: usize| bodies.iter().map(|b| b[k] as f32).collect::<Vec<f32>>();
    Particles::from_arrays(
        [col(0), col(1), col(2)],
        [col(3), col(4), col(5)],
        1.0 / bodies.len() as f32,
    )
}

#[test]
fn forces_off_the_grid_match_direct_summation_on_every_level() {
    let centre = [1.6; 3];
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut bodies = plummer(20_000, 0.25, 0.8, centre, &mut rng);
    // Test particles at rest at radii from 1 (inside the fine box, beyond the sphere) to
    // 20 (six times the box's side, beyond the outermost level), logarithmically.
    let tracers = 240;
    for k in 0..tracers {
        let r = 1.0 * 20f64.powf(k as f64 / (tracers - 1) as f64);
        let u = rng.unit_vector();
        bodies.push([
            centre[0] + r * u[0],
            centre[1] + r * u[1],
            centre[2] + r * u[2],
            0.0,
            0.0,
            0.0,
        ]);
    }
    let p = nested_preset(3);
    let mut sim = Simulation::from_particles(&p, particles(&bodies), 0.0).unwrap();
    sim.step().unwrap();
    // The first kick is half the first step: a = v / (dt / 2) for a particle at rest.
    let half = 0.5 * sim.last_time_step();
    let q = sim.particles();
    let m = q.particle_mass as f64;
    let first = bodies.len() - tracers;
    // Errors by where the particle is: fine grid (|x - c| < 1.4 on every axis), levels 1-3
    // (half-widths less their two-cell margins: 2.8, 5.6, 11.2), beyond.
    let bounds = [1.4, 2.8, 5.6, 11.2, f64::INFINITY];
    let names = [
        "fine grid",
        "level 1",
        "level 2",
        "level 3",
        "beyond (multipole)",
    ];
    let mut sums = [(0.0f64, 0usize, 0.0f64); 5];
    for i in 0..q.len() {
        let id = q.id[i] as usize;
        if id < first {
            continue;
        }
        let x = bodies[id];
        let mut direct = [0.0f64; 3];
        for (j, b) in bodies.iter().enumerate() {
            if j == id {
                continue;
            }
            let d = [b[0] - x[0], b[1] - x[1], b[2] - x[2]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let s = m / (r2 * r2.sqrt());
            for a in 0..3 {
                direct[a] += s * d[a];
            }
        }
        let got = [
            q.vx[i] as f64 / half,
            q.vy[i] as f64 / half,
            q.vz[i] as f64 / half,
        ];
        let err = (0..3)
            .map(|a| (got[a] - direct[a]).powi(2))
            .sum::<f64>()
            .sqrt()
            / (0..3).map(|a| direct[a].powi(2)).sum::<f64>().sqrt();
        let reach = (0..3).map(|a| (x[a] - centre[a]).abs()).fold(0.0, f64::max);
        let level = bounds.iter().position(|&b| reach < b).unwrap();
        sums[level].0 += err * err;
        sums[level].1 += 1;
        sums[level].2 = sums[level].2.max(err);
    }
    for (k, (sq, n, worst)) in sums.iter().enumerate() {
        let rms = (sq / *n.max(&1) as f64).sqrt();
        println!(
            "{:>20}: {n:>3} test particles, rms error {rms:.2e}, worst {worst:.2e}",
            names[k]
        );
        assert!(*n >= 10, "{}: too few test particles ({n})", names[k]);
        // Measured rms 4.2e-3 (fine), 5.3e-3, 5.7e-3, 6.0e-3 (levels 1-3), 1.2e-3
        // (multipole). 1 %: the bound for particles beyond two fine cells of the mass. Every
        // test particle is at least 2 fine cells beyond the sphere's edge (r >= 1 > 0.8 +
        // 0.2); the coarse levels' cells are 2-8 fine cells, so their CIC softening stays
        // below 1 % at the 4+ coarse cells from the sphere that each level starts at.
        assert!(rms < 0.01, "{}: rms force error {rms:e}", names[k]);
    }
}

#[test]
fn an_orbit_reaching_three_box_half_widths_returns_with_the_kepler_period() {
    // A test particle on a Kepler ellipse about a unit mass at the box centre: pericentre
    // 1.5 (inside the fine box, whose half-width is 1.6), apocentre 4.8 (three times it,
    // on level 2). Without levels it leaves the grid and never returns.
    let centre = [1.6; 3];
    let (r_peri, r_apo) = (1.5f64, 4.8f64);
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut bodies = plummer(10_000, 0.25, 0.8, centre, &mut rng);
    let v_peri = (2.0 * r_apo / (r_peri * (r_apo + r_peri))).sqrt();
    bodies.push([centre[0] + r_peri, centre[1], centre[2], 0.0, v_peri, 0.0]);
    let tracer = bodies.len() - 1;
    let semi_major = 0.5 * (r_peri + r_apo);
    // The sphere's mass is everything but the tracer (1 / 10001 of the total).
    let mass = 1.0 - 1.0 / bodies.len() as f64;
    let period = 2.0 * PI * (semi_major.powi(3) / mass).sqrt();

    let run = |levels: u32| -> Vec<(f64, f64)> {
        let p = nested_preset(levels);
        let mut sim = Simulation::from_particles(&p, particles(&bodies), 0.0).unwrap();
        let mut track = vec![];
        while sim.time() < 1.1 * period {
            sim.step().unwrap();
            let q = sim.particles();
            let i = q.id.iter().position(|&id| id as usize == tracer).unwrap();
            let r = ((q.x[i] as f64 - centre[0]).powi(2)
                + (q.y[i] as f64 - centre[1]).powi(2)
                + (q.z[i] as f64 - centre[2]).powi(2))
            .sqrt();
            track.push((sim.time(), r));
        }
        track
    };
    let track = run(2);
    // Apocentre: the largest radius; the return: the smallest radius after it (each to
    // within a step, refined by a parabola through the three samples around it).
    let extremum = |range: &[(f64, f64)], largest: bool| -> (f64, f64) {
        let k = (1..range.len() - 1)
            .max_by(|&a, &b| {
                let (x, y) = (range[a].1, range[b].1);
                if largest {
                    x.total_cmp(&y)
                } else {
                    y.total_cmp(&x)
                }
            })
            .unwrap();
        let ((t0, r0), (t1, r1), (t2, r2)) = (range[k - 1], range[k], range[k + 1]);
        let denom = r0 - 2.0 * r1 + r2;
        let shift = if denom != 0.0 {
            0.5 * (r0 - r2) / denom
        } else {
            0.0
        };
        let dt = 0.5 * (t2 - t0);
        (t1 + shift * dt, r1 - 0.25 * (r0 - r2) * shift)
    };
    let (t_apo, apo) = extremum(&track, true);
    let after: Vec<(f64, f64)> = track.iter().copied().filter(|&(t, _)| t > t_apo).collect();
    let (t_return, peri) = extremum(&after, false);
    println!(
        "apocentre {apo:.4} at t = {t_apo:.3} (Kepler {r_apo}, {:.3}); back at {peri:.4} at t = {t_return:.3} (period {period:.3})",
        0.5 * period
    );
    // Measured: apocentre 4.807 (+0.15 %), period 35.06 (-0.2 %), back at 1.5003. The
    // bound is 1 %: the sphere's grid-softened field and the levels' CIC forces are
    // well inside it at these distances (the force test above measures them).
    assert!(
        (apo / r_apo - 1.0).abs() < 0.01,
        "apocentre {apo} vs {r_apo}"
    );
    assert!(
        (t_return / period - 1.0).abs() < 0.01,
        "period {t_return} vs Kepler {period}"
    );
    assert!(
        (peri / r_peri - 1.0).abs() < 0.01,
        "pericentre {peri} vs {r_peri}"
    );

    // Without levels the tracer leaves the grid at r ~ 1.4 and coasts for ever.
    let free = run(0);
    let last = free.last().unwrap().1;
    assert!(
        last > 2.0 * r_apo,
        "without levels the particle coasts away: r = {last}"
    );
}

#[test]
fn levels_are_refused_where_they_cannot_apply() {
    for (sets, needle) in [
        (
            vec![
                "simulation.levels=1",
                "simulation.boundary=isolated",
                "simulation.grid=[32, 32, 16]",
            ],
            "cubic",
        ),
        (
            vec!["simulation.levels=6", "simulation.boundary=isolated"],
            "0 ..= 5",
        ),
        (
            vec![
                "simulation.levels=1",
                "simulation.boundary=isolated",
                "simulation.level_grid=24",
            ],
            "level_grid",
        ),
        (vec!["simulation.level_floor=-1"], "0 ..= 1000"),
        (vec!["simulation.level_floor=nan"], "0 ..= 1000"),
        (vec!["simulation.level_pressure=\"some\""], "level_pressure"),
    ] {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let e = Preset::load("paper-delta-0.5", &sets)
            .map(|_| ())
            .expect_err("refused");
        let msg = e.to_string();
        assert!(
            msg.contains(needle) && msg.contains("simulation.level"),
            "{msg}"
        );
    }
}

#[test]
fn nested_runs_are_bit_identical_on_any_thread_count_and_across_a_restart() {
    // The flagship at 32^3 and 20k particles: by t = 1.5 part of its halo is off the fine
    // grid, on the levels.
    for pressure in ["none", "flux"] {
        bit_identical_with(&preset(
            "two-arms",
            &[
                "simulation.grid=32",
                "simulation.particles=20000",
                "simulation.levels=2",
                "simulation.level_grid=16",
                &format!("simulation.level_pressure={pressure}"),
            ],
        ));
    }
}

fn bit_identical_with(p: &Preset) {
    let run = |threads: usize| {
        common::on_threads(threads, || {
            let mut sim = Simulation::new(p).unwrap();
            sim.advance_past(1.5).unwrap();
            let d = sim.diagnostics();
            (common::state_hash(&mut sim), d.off_grid, sim.checkpoint())
        })
    };
    let (one, off_grid, checkpoint) = run(1);
    assert!(
        off_grid > 100,
        "the test needs particles off the grid ({off_grid})"
    );
    // Three and eight threads oversubscribe a 2-core machine: the split of the work
    // changes, the bits must not.
    for threads in [2, 3, 8] {
        assert_eq!(run(threads).0, one, "{threads} threads");
    }
    // A restore of the checkpoint continues as the uninterrupted run.
    let mut restored = Simulation::restore(p, checkpoint).unwrap();
    let mut reference = Simulation::new(p).unwrap();
    reference.advance_past(1.5).unwrap();
    for _ in 0..5 {
        restored.step().unwrap();
        reference.step().unwrap();
    }
    assert_eq!(restored.checkpoint(), reference.checkpoint());
}

/// A hot isothermal sphere (c = 1, mass 1e-3: gravity a 1e-3 correction) expanding
/// into vacuum, centred on a 32^3 fine grid of h = 0.1 with `levels` of 32 cells
/// (`level_pressure` as given), or (`None`) alone on a 128^3 grid of the same h and four
/// times the side, without gravity: the reference, whose gas never meets a box face.
/// Returns the mass-weighted rms radius and the kinetic energy per unit mass at `t`,
/// and the share of the particles off the fine grid then.
fn hot_sphere_expansion(levels: Option<(u32, &str)>, t: f64) -> (f64, f64, f64) {
    let mut sets = vec![
        "simulation.model=isothermal".to_string(),
        "simulation.temperature=1".into(),
        "simulation.kernel=cic".into(),
        "simulation.particles=20000".into(),
        "simulation.cfl=0.5".into(),
        "initial.kind=rotating_sphere".into(),
        "initial.rotation=none".into(),
        "initial.dispersion=0".into(),
        "initial.radius=0.8".into(),
        "initial.mass=1e-3".into(),
    ];
    match levels {
        Some((levels, pressure)) => sets.extend([
            "simulation.boundary=isolated".into(),
            "simulation.grid=32".into(),
            "simulation.box_size=3.2".into(),
            format!("simulation.levels={levels}"),
            "simulation.level_grid=32".into(),
            format!("simulation.level_pressure={pressure}"),
        ]),
        None => sets.extend([
            "simulation.boundary=periodic".into(),
            "simulation.gravity=false".into(),
            "simulation.grid=128".into(),
            "simulation.box_size=12.8".into(),
        ]),
    }
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let p = preset("two-arms", &sets);
    let mut sim = Simulation::new(&p).unwrap();
    sim.advance_past(t).unwrap();
    let state = sim.predict(t).unwrap();
    let q = &state.particles;
    let h = sim.shape().cell_size;
    let n_fine = 32.0 * h;
    let centre = 0.5 * sim.box_size()[0] as f64;
    let n = q.len() as f64;
    let (mut r2, mut v2, mut off) = (0.0f64, 0.0f64, 0usize);
    for i in 0..q.len() {
        let x = [q.x[i], q.y[i], q.z[i]];
        let d = x.map(|x| x as f64 - centre);
        r2 += d.iter().map(|x| x * x).sum::<f64>();
        let v = [q.vx[i], q.vy[i], q.vz[i]].map(f64::from);
        v2 += v.iter().map(|x| x * x).sum::<f64>();
        // Off a 32-cell fine grid centred here: within two of its cells of a face.
        let half = 0.5 * n_fine as f64 - 2.0 * h as f64;
        off += usize::from(d.iter().any(|x| x.abs() > half));
    }
    ((r2 / n).sqrt(), 0.5 * v2 / n, off as f64 / n)
}

/// Gas that crosses the fine box's face keeps being pushed by its pressure: the
/// expansion of a hot sphere, most of whose gas is off the fine grid by the time it is
/// measured, follows the reference that has no box face. Measured (t = 1, 58 % of the
/// particles off the fine grid): rms radius 2.2658 with the level flux, 2.2341 without
/// (pressureless off the grid), against the reference's 2.2636; kinetic energy 3.365,
/// 3.014 and 3.279. The flux's kinetic energy is 2.6 % high: the levels' cells are two
/// and four times the reference's, with the same first-order flux, whose numerical
/// viscosity scales with h. Bounds: the radius to 0.5 % (measured 0.1 %, five times),
/// the kinetic energy to 5 % (measured 2.6 %), and the flux at least twice as close to
/// the reference as the pressureless levels on both (measured 13x and 3.1x), so the test
/// fails if the levels' pressure stops acting.
#[test]
fn gas_leaving_the_fine_grid_keeps_its_pressure_on_the_levels() {
    let t = 1.0;
    let (r_ref, k_ref, _) = hot_sphere_expansion(None, t);
    let (r_flux, k_flux, off) = hot_sphere_expansion(Some((2, "flux")), t);
    let (r_none, k_none, _) = hot_sphere_expansion(Some((2, "none")), t);
    eprintln!(
        "reference r_rms {r_ref:.4} K {k_ref:.4}; flux {r_flux:.4} {k_flux:.4}; \
         none {r_none:.4} {k_none:.4}; off the fine grid {off:.3}"
    );
    assert!(
        off > 0.4,
        "the test needs most gas off the fine grid ({off})"
    );
    assert!(
        (r_flux / r_ref - 1.0).abs() < 5e-3,
        "rms radius {r_flux} against {r_ref}"
    );
    assert!(
        (k_flux / k_ref - 1.0).abs() < 0.05,
        "kinetic energy {k_flux} against {k_ref}"
    );
    assert!(
        2.0 * (r_flux - r_ref).abs() < (r_none - r_ref).abs(),
        "radius: flux {r_flux}, none {r_none}, reference {r_ref}"
    );
    assert!(
        2.0 * (k_flux - k_ref).abs() < (k_none - k_ref).abs(),
        "kinetic energy: flux {k_flux}, none {k_none}, reference {k_ref}"
    );
}

/// The renderer draws a particle whose cell density is positive (the column look leaves
/// out the zero-density particles of an empty cell). With nested grids every particle
/// has one: the fine grid's cell, its level's cell, or beyond every level that of one
/// particle in an outermost cell; without them the particles off the grid have none.
#[test]
fn with_levels_every_particle_has_a_density_to_be_drawn_with() {
    let run = |levels: &str| {
        let p = preset(
            "two-arms",
            &[
                "simulation.grid=32",
                "simulation.particles=20000",
                &format!("simulation.levels={levels}"),
                "simulation.level_grid=16",
            ],
        );
        let mut sim = Simulation::new(&p).unwrap();
        sim.advance_past(1.5).unwrap();
        let mut density = Vec::new();
        sim.particle_cell_density(&mut density);
        let off = sim.diagnostics().off_grid;
        let drawn = density.iter().filter(|&&d| d > 0.0).count();
        (density.len() - drawn, off)
    };
    let (undrawn, off) = run("2");
    assert!(off > 100, "the test needs particles off the grid ({off})");
    assert_eq!(
        undrawn, 0,
        "{undrawn} particles without a density, {off} off the grid"
    );
    let (undrawn, off) = run("0");
    assert_eq!(
        undrawn, off as usize,
        "without levels the off-grid particles have none"
    );
}
