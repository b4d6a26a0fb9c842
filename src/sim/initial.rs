//! Initial conditions: the paper's rotating sphere, a cold sphere, a plane wave.
//!
//! Random numbers come from one seeded PCG stream drawn serially, so the same preset
//! and seed give bit-identical particles on any number of threads.

use std::f64::consts::PI;

use rand::Rng;
use rand::SeedableRng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;

use super::config::{DispersionMode, InitialKind, Model, Preset, Rotation, WaveMode};
use super::error::{ConfigError, SimError};
use super::initial_ideal;
use super::particles::Particles;

/// Gravitational constant in code units.
pub const G: f64 = 1.0;

/// Builds the particles of `preset` (positions wrapped into the box).
pub fn generate(preset: &Preset) -> Result<Particles, SimError> {
    let mut p = match preset.initial.kind {
        InitialKind::RotatingSphere => sphere(preset, true),
        InitialKind::ColdSphere => sphere(preset, false),
        InitialKind::PlaneWave => plane_wave(preset)?,
        InitialKind::ShockTube => initial_ideal::shock_tube(preset),
        InitialKind::Sedov => initial_ideal::uniform_lattice(preset),
    };
    initial_ideal::set_thermal(preset, &mut p);
    let l = preset.box_lengths().map(|v| v as f32);
    for (axis, len) in [&mut p.x, &mut p.y, &mut p.z].into_iter().zip(l) {
        for v in axis.iter_mut() {
            *v = wrap_position(*v, len);
        }
    }
    Ok(p)
}

/// Wraps a coordinate into `[0, len)`.
#[inline(always)]
pub fn wrap_position(v: f32, len: f32) -> f32 {
    // The common cases (inside, or one box length out after a drift) without a division.
    if (0.0..len).contains(&v) {
        return v;
    }
    let mut w = if v < 0.0 && v >= -len {
        v + len
    } else if v >= len && v < 2.0 * len {
        v - len
    } else {
        // Far outside (a damaged input, never a drift): the exact remainder, so the
        // result is inside the box whatever |v| is.
        v.rem_euclid(len)
    };
    if w >= len {
        w -= len;
    }
    if w < 0.0 {
        w = 0.0;
    }
    w
}

/// Angular velocity of the sphere's rigid rotation: `sqrt(G M / R^3)` for Keplerian
/// rotation (the Keplerian speed at the edge), 0 without rotation.
pub fn rotation_omega(preset: &Preset) -> f64 {
    let ic = &preset.initial;
    let r = ic.radius;
    match ic.rotation {
        Rotation::Keplerian => (G * ic.mass / (r * r * r)).sqrt(),
        Rotation::None => 0.0,
    }
}

/// The velocity dispersion sigma at the sphere's edge (cylindrical radius R), both ways:
/// in code velocity units, and relative to the rotation speed there (`Omega R`; `None`
/// without rotation). The absolute reading is the same everywhere; the relative one
/// (`sigma = delta Omega r`) is largest at the edge.
pub fn edge_dispersion(preset: &Preset) -> (f64, Option<f64>) {
    let ic = &preset.initial;
    let v_edge = rotation_omega(preset) * ic.radius;
    let absolute = match ic.dispersion_mode {
        DispersionMode::Absolute => ic.dispersion,
        DispersionMode::Relative => ic.dispersion * v_edge,
    };
    let relative = (v_edge > 0.0).then(|| absolute / v_edge);
    (absolute, relative)
}

fn sphere(preset: &Preset, moving: bool) -> Particles {
    let ic = &preset.initial;
    let n = preset.simulation.particles as usize;
    let r = ic.radius;
    let centre = preset.box_lengths().map(|l| l / 2.0);
    let mut rng = Pcg64::seed_from_u64(preset.simulation.seed as u64);
    let omega = if moving { rotation_omega(preset) } else { 0.0 };
    let delta = if moving { ic.dispersion } else { 0.0 };
    let mut pos = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    let mut vel: [Vec<f64>; 3] = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    while pos[0].len() < n {
        let d: [f64; 3] = std::array::from_fn(|_| rng.random::<f64>() * 2.0 - 1.0);
        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > 1.0 {
            continue;
        }
        let (dx, dy, dz) = (d[0] * r, d[1] * r, d[2] * r);
        let mut v = [-omega * dy, omega * dx, 0.0];
        if delta > 0.0 {
            let sigma = match ic.dispersion_mode {
                DispersionMode::Absolute => delta,
                DispersionMode::Relative => delta * omega * (dx * dx + dy * dy).sqrt(),
            };
            for c in &mut v {
                let g: f64 = rng.sample(StandardNormal);
                *c += sigma * g;
            }
        }
        for a in 0..3 {
            pos[a].push([dx, dy, dz][a] + centre[a]);
            vel[a].push(v[a]);
        }
    }
    // The centre of mass is put at rest: a finite sample carries a net momentum of
    // order sigma / sqrt(N) that would make the cloud drift.
    for v in &mut vel {
        let mean = v.iter().sum::<f64>() / n.max(1) as f64;
        for c in v.iter_mut() {
            *c -= mean;
        }
    }
    let f32s = |v: &Vec<f64>| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    Particles::from_arrays(
        [f32s(&pos[0]), f32s(&pos[1]), f32s(&pos[2])],
        [f32s(&vel[0]), f32s(&vel[1]), f32s(&vel[2])],
        (ic.mass / n as f64) as f32,
    )
}

/// Linear-theory angular frequency squared of a plane wave of wavenumber k:
/// omega^2 = c^2 k^2 - 4 pi G rho_0 (gravity on).
pub fn wave_omega_squared(preset: &Preset) -> f64 {
    let s = &preset.simulation;
    let rho0 = preset.initial.density;
    let c2 = match s.model {
        Model::Kinetic => 0.0,
        Model::Isothermal => s.temperature,
        Model::Adiabatic | Model::Ideal => s.gamma * s.entropy * rho0.powf(s.gamma - 1.0),
    };
    let k = 2.0 * PI / preset.wavelength();
    let grav = if s.gravity { 4.0 * PI * G * rho0 } else { 0.0 };
    c2 * k * k - grav
}

fn plane_wave(preset: &Preset) -> Result<Particles, SimError> {
    let ic = &preset.initial;
    let cells = preset.grid_cells();
    let n = preset.simulation.particles as usize;
    let per_cell = n / (cells[0] * cells[1] * cells[2]);
    let m = (per_cell as f64).cbrt().round() as usize;
    let h = preset.cell_size();
    let lattice = cells.map(|c| c * m);
    let spacing = h / m as f64;
    let k = 2.0 * PI / preset.wavelength();
    let a = ic.amplitude;
    let w2 = wave_omega_squared(preset);
    let bad = |why: String| {
        SimError::Config(ConfigError::Range {
            source_name: preset.source_name.clone(),
            key: "initial.wave_mode".into(),
            value: format!("{:?}", ic.wave_mode).to_lowercase(),
            allowed: why,
        })
    };
    // Velocity amplitude per unit of cos / sin: v = vc cos(kq) + vs sin(kq).
    let (vc, vs) = match ic.wave_mode {
        WaveMode::Standing => (0.0, 0.0),
        WaveMode::Traveling => {
            if w2 <= 0.0 {
                return Err(bad(format!(
                    "standing or growing: omega^2 = {w2:.4} <= 0, the wave is Jeans unstable or pressureless"
                )));
            }
            (a * w2.sqrt() / k, 0.0)
        }
        WaveMode::Growing => {
            if w2 >= 0.0 {
                return Err(bad(format!(
                    "traveling or standing: omega^2 = {w2:.4} >= 0, there is no growing mode (lambda < lambda_J)"
                )));
            }
            (0.0, -a * (-w2).sqrt() / k)
        }
    };
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut z = Vec::with_capacity(n);
    let mut vx = Vec::with_capacity(n);
    for i in 0..lattice[0] {
        let q = (i as f64 + 0.5) * spacing;
        let (s, c) = (k * q).sin_cos();
        // rho = rho_0 (1 + A cos kx) to first order: displacement xi = -(A/k) sin(kq).
        let px = q - a / k * s;
        let v = vc * c + vs * s;
        for j in 0..lattice[1] {
            for l in 0..lattice[2] {
                x.push(px as f32);
                y.push(((j as f64 + 0.5) * spacing) as f32);
                z.push(((l as f64 + 0.5) * spacing) as f32);
                vx.push(v as f32);
            }
        }
    }
    let volume: f64 = preset.box_lengths().iter().product();
    let mass = ic.density * volume;
    Ok(Particles::from_arrays(
        [x, y, z],
        [vx, vec![0.0; n], vec![0.0; n]],
        (mass / n as f64) as f32,
    ))
}
