//! Initial conditions of the ideal gas: the shock tube and the Sedov blast,
//! and the particles' entropy function `A = p / rho^gamma` for every kind.

use super::config::{IdealVariable, InitialKind, Model, Preset};
use super::particles::Particles;

/// Particles across a cell in y and in z in the shock tube (a 2 x 2 cross-section).
pub const TUBE_CROSS: usize = 2;

/// True for `x / L` in the tube's left (`density`, `pressure`) state, `[1/4, 3/4)`; the
/// rest of the periodic tube holds the right state: two mirror-image Sod problems.
pub fn in_left_state(x_over_l: f64) -> bool {
    (0.25..0.75).contains(&x_over_l)
}

/// The shock tube: layers of `TUBE_CROSS^2` particles per cell cross-section, placed
/// along x at equal steps of the mass coordinate, so the density is `density` for
/// `1/4 <= x/L < 3/4` and `density_right` elsewhere, at rest (a quiet, 1D start).
/// The particle count is validated to be `ny nz TUBE_CROSS^2` times the layer count.
pub fn shock_tube(preset: &Preset) -> Particles {
    let ic = &preset.initial;
    let [lx, ly, lz] = preset.box_lengths();
    let cells = preset.grid_cells();
    let h = preset.cell_size();
    let n = preset.simulation.particles as usize;
    let (cy, cz) = (cells[1] * TUBE_CROSS, cells[2] * TUBE_CROSS);
    let layers = n / (cy * cz);
    let (rl, rr) = (ic.density, ic.density_right);
    // Mass per unit cross-section up to x: right state on [0, L/4), left on [L/4, 3L/4).
    let (x1, x2) = (0.25 * lx, 0.75 * lx);
    let (m1, m2) = (rr * x1, rr * x1 + rl * (x2 - x1));
    let total = m2 + rr * (lx - x2);
    let dm = total / layers as f64;
    let spacing = h / TUBE_CROSS as f64;
    let mut pos = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for l in 0..layers {
        let m = (l as f64 + 0.5) * dm;
        let x = if m < m1 {
            m / rr
        } else if m < m2 {
            x1 + (m - m1) / rl
        } else {
            x2 + (m - m2) / rr
        };
        for j in 0..cy {
            for k in 0..cz {
                pos[0].push(x as f32);
                pos[1].push(((j as f64 + 0.5) * spacing) as f32);
                pos[2].push(((k as f64 + 0.5) * spacing) as f32);
            }
        }
    }
    let mass = total * ly * lz;
    let [x, y, z] = pos;
    Particles::from_arrays(
        [x, y, z],
        [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        (mass / n as f64) as f32,
    )
}

/// The Sedov blast: a uniform lattice of m^3 particles per cell (validated as for the
/// plane wave) of density `density`, at rest.
pub fn uniform_lattice(preset: &Preset) -> Particles {
    let cells = preset.grid_cells();
    let n = preset.simulation.particles as usize;
    let per_cell = n / (cells[0] * cells[1] * cells[2]);
    let m = (per_cell as f64).cbrt().round() as usize;
    let spacing = preset.cell_size() / m as f64;
    let mut pos = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for i in 0..cells[0] * m {
        for j in 0..cells[1] * m {
            for k in 0..cells[2] * m {
                for (a, q) in [i, j, k].into_iter().enumerate() {
                    pos[a].push(((q as f64 + 0.5) * spacing) as f32);
                }
            }
        }
    }
    let volume: f64 = preset.box_lengths().iter().product();
    let mass = preset.initial.density * volume;
    let [x, y, z] = pos;
    Particles::from_arrays(
        [x, y, z],
        [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        (mass / n as f64) as f32,
    )
}

/// The thermal state of every particle for `model = "ideal"` (left empty for the other
/// models): the entropy function `A = p / rho^gamma` or the specific internal energy
/// `u = p / ((gamma - 1) rho)`, by `ideal_variable`. Spheres and plane waves:
/// `p = S rho^gamma` with `S = simulation.entropy` and rho the set-up's mean density (so
/// `model = "ideal"` starts where `"adiabatic"` does). Shock tube: each state's. Sedov:
/// the background's, and the particles within `radius` of the box centre share `energy`
/// equally by mass (added to the background's u; A from u at `density`).
pub fn set_thermal(preset: &Preset, p: &mut Particles) {
    let s = &preset.simulation;
    if s.model != Model::Ideal {
        return;
    }
    let ic = &preset.initial;
    let g = s.gamma;
    let n = p.len();
    // The particle's state from its specific internal energy u at density rho.
    let state = |u: f64, rho: f64| -> f32 {
        match s.ideal_variable {
            IdealVariable::Energy => u as f32,
            IdealVariable::Entropy => ((g - 1.0) * u / rho.powf(g - 1.0)) as f32,
        }
    };
    let u_of = |pressure: f64, rho: f64| pressure / ((g - 1.0) * rho);
    p.thermal = match ic.kind {
        InitialKind::RotatingSphere | InitialKind::ColdSphere => {
            let rho = ic.mass / (4.0 / 3.0 * std::f64::consts::PI * ic.radius.powi(3));
            vec![state(u_of(s.entropy * rho.powf(g), rho), rho); n]
        }
        InitialKind::PlaneWave => {
            let rho = ic.density;
            vec![state(u_of(s.entropy * rho.powf(g), rho), rho); n]
        }
        InitialKind::ShockTube => {
            let lx = preset.box_lengths()[0];
            let left = state(u_of(ic.pressure, ic.density), ic.density);
            let right = state(u_of(ic.pressure_right, ic.density_right), ic.density_right);
            p.x.iter()
                .map(|&x| {
                    if in_left_state(x as f64 / lx) {
                        left
                    } else {
                        right
                    }
                })
                .collect()
        }
        InitialKind::Sedov => {
            let centre = preset.box_lengths().map(|l| l / 2.0);
            let r2 = ic.radius * ic.radius;
            let inside = |i: usize| {
                let d = [p.x[i], p.y[i], p.z[i]];
                (0..3)
                    .map(|a| (d[a] as f64 - centre[a]).powi(2))
                    .sum::<f64>()
                    <= r2
            };
            let hot = (0..n).filter(|&i| inside(i)).count().max(1);
            let u0 = u_of(ic.pressure, ic.density);
            let blast = u0 + ic.energy / (hot as f64 * p.particle_mass as f64);
            let (b, c) = (state(u0, ic.density), state(blast, ic.density));
            (0..n).map(|i| if inside(i) { c } else { b }).collect()
        }
    };
}
