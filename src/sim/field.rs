//! Grid accelerations: the gravity gradient by central differences (eq. 12) and the
//! pressure force from the acoustic Godunov flux between cells (eqs. 13-16 corrected).
//!
//! The field is stored as `[a_x, a_y, a_z, Phi]` per cell so that one interpolation
//! gives a particle both its acceleration and its potential.

use rayon::prelude::*;

use super::grid::{GridShape, wrap};

/// Equation of state of the gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Eos {
    /// p = T rho, c^2 = T.
    Isothermal {
        /// Temperature T (= c^2).
        temperature: f32,
    },
    /// p = S rho^gamma, c^2 = gamma p / rho.
    Adiabatic {
        /// Entropy constant S.
        entropy: f32,
        /// Adiabatic index gamma.
        gamma: f32,
    },
}

impl Eos {
    /// Pressure at density `rho`.
    #[inline(always)]
    pub fn pressure(&self, rho: f32) -> f32 {
        match *self {
            Eos::Isothermal { temperature } => temperature * rho,
            Eos::Adiabatic { entropy, gamma } => entropy * rho.powf(gamma),
        }
    }

    /// gamma (1 for isothermal).
    pub fn gamma(&self) -> f32 {
        match *self {
            Eos::Isothermal { .. } => 1.0,
            Eos::Adiabatic { gamma, .. } => gamma,
        }
    }

    /// Specific internal energy at density `rho` (isothermal: c^2 ln rho, the free
    /// energy whose sum with kinetic and potential energy is conserved; adiabatic:
    /// p / ((gamma - 1) rho)).
    pub fn specific_energy(&self, rho: f32) -> f64 {
        let rho = rho as f64;
        match *self {
            Eos::Isothermal { temperature } => temperature as f64 * rho.ln(),
            Eos::Adiabatic { entropy, gamma } => {
                let g = gamma as f64;
                entropy as f64 * rho.powf(g - 1.0) / (g - 1.0)
            }
        }
    }
}

/// The gas on the grid, for the pressure force.
#[derive(Clone, Copy)]
pub struct GasGrid<'a> {
    /// Equation of state.
    pub eos: Eos,
    /// `[rho, u_x, u_y, u_z]` per cell (u: mass-weighted cell velocity, eq. 16).
    pub cells: &'a [[f32; 4]],
    /// Pressure per cell.
    pub pressure: &'a [f32],
}

/// Pressure at the face between a left and a right cell (eq. 14 corrected):
/// `(p_L + p_R)/2 + (u_L - u_R)/2 * rho_face * c_face`, zero when either cell is empty.
#[inline(always)]
fn face_pressure(gamma: f32, rl: f32, pl: f32, ul: f32, rr: f32, pr: f32, ur: f32) -> f32 {
    if rl <= 0.0 || rr <= 0.0 {
        return 0.0;
    }
    let rho_face = 0.5 * (rl + rr);
    let c_face = (gamma * (pl + pr) / (rl + rr)).sqrt();
    0.5 * (pl + pr) + 0.5 * (ul - ur) * rho_face * c_face
}

/// Writes the grid acceleration and potential `[a_x, a_y, a_z, Phi]` into `field`, in one
/// pass: the gravity gradient by central differences, `-(Phi_{i+1} - Phi_{i-1}) / (2h)`
/// (eq. 12), plus, with `gas`, the pressure acceleration
/// `-(P_{i+1/2} - P_{i-1/2}) / (h rho_i)` on each axis (eqs. 13-15 corrected).
///
/// Only cells with mass (`density > 0`) are written; the others keep stale values. No
/// particle reads them: interpolation uses the same kernel and positions as the deposit,
/// so every cell a particle reads holds (a positive weight of) that particle's own mass,
/// and a cell with weight exactly zero contributes zero times a finite value.
pub fn compute_field(
    shape: &GridShape,
    potential: &[f32],
    density: &[f32],
    gas: Option<GasGrid<'_>>,
    field: &mut [[f32; 4]],
) {
    let [nx, ny, nz] = shape.cells;
    let slab = shape.slab_len();
    let inv_h = 1.0 / shape.cell_size;
    let inv_2h = 0.5 * inv_h;
    field.par_chunks_mut(slab).enumerate().for_each(|(i, out)| {
        let ip = wrap(i as isize + 1, nx) * slab;
        let im = wrap(i as isize - 1, nx) * slab;
        let i0 = i * slab;
        let here = &potential[i0..i0 + slab];
        let xp = &potential[ip..ip + slab];
        let xm = &potential[im..im + slab];
        let mass = &density[i0..i0 + slab];
        for j in 0..ny {
            let jp = wrap(j as isize + 1, ny) * nz;
            let jm = wrap(j as isize - 1, ny) * nz;
            let r = j * nz;
            for k in 0..nz {
                if mass[r + k] <= 0.0 {
                    continue;
                }
                let kp = wrap(k as isize + 1, nz);
                let km = wrap(k as isize - 1, nz);
                let c = r + k;
                let mut a = [
                    -(xp[c] - xm[c]) * inv_2h,
                    -(here[jp + k] - here[jm + k]) * inv_2h,
                    -(here[r + kp] - here[r + km]) * inv_2h,
                    here[c],
                ];
                if let Some(gas) = &gas {
                    let g = gas.cells[i0 + c];
                    let rho = g[0];
                    if rho > 0.0 {
                        let gamma = gas.eos.gamma();
                        let p = gas.pressure[i0 + c];
                        let face = |o: usize, d: usize, upper: bool| {
                            let n = gas.cells[o];
                            let pn = gas.pressure[o];
                            if upper {
                                face_pressure(gamma, rho, p, g[d], n[0], pn, n[d])
                            } else {
                                face_pressure(gamma, n[0], pn, n[d], rho, p, g[d])
                            }
                        };
                        let fx = face(ip + c, 1, true) - face(im + c, 1, false);
                        let fy = face(i0 + jp + k, 2, true) - face(i0 + jm + k, 2, false);
                        let fz = face(i0 + r + kp, 3, true) - face(i0 + r + km, 3, false);
                        let s = -inv_h / rho;
                        a[0] += s * fx;
                        a[1] += s * fy;
                        a[2] += s * fz;
                    }
                }
                out[c] = a;
            }
        }
    });
}
