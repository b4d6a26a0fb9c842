//! Grid accelerations: the gravity gradient by central differences (eq. 12) and the
//! pressure force from the acoustic Godunov flux between cells (eqs. 13-16 corrected).
//!
//! The field is stored as `[a_x, a_y, a_z, Phi]` per cell so that one interpolation
//! gives a particle both its acceleration and its potential.

use rayon::prelude::*;

use super::config::{Limiter, Reconstruction, Surface};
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
    /// Ideal gas p = A rho^gamma with A each particle's own (the cell's pressure comes
    /// from the deposit, `ideal.rs`): [`Eos::pressure`] and [`Eos::specific_energy`] of a
    /// density alone are undefined (NaN).
    Ideal {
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
            Eos::Ideal { .. } => f32::NAN,
        }
    }

    /// gamma (1 for isothermal).
    pub fn gamma(&self) -> f32 {
        match *self {
            Eos::Isothermal { .. } => 1.0,
            Eos::Adiabatic { gamma, .. } | Eos::Ideal { gamma } => gamma,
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
            Eos::Ideal { .. } => f64::NAN,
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
    /// Pressure per cell (not read for the isothermal gas, whose pressure is
    /// `T rho` of the cell: [`GasGrid::p`]).
    pub pressure: &'a [f32],
    /// Pressure at a face touching an empty cell.
    pub surface: Surface,
    /// Face states: the cell values (first order) or limited linear extrapolations.
    pub reconstruction: Reconstruction,
    /// Slope limiter of the linear reconstruction.
    pub limiter: Limiter,
}

impl GasGrid<'_> {
    /// The pressure of cell `i`: the isothermal gas's `T rho` computed here (the same
    /// product, so the same bits, as the equation of state would store; the pass that
    /// converts the deposit does not write a pressure grid for it), the stored pressure
    /// otherwise.
    #[inline(always)]
    pub fn p(&self, i: usize) -> f32 {
        match self.eos {
            Eos::Isothermal { temperature } => temperature * self.cells[i][0],
            _ => self.pressure[i],
        }
    }
}

/// The limited slope of a cell from its backward difference `a` and forward difference
/// `b` (zero at an extremum, `a b <= 0`). Each keeps `|slope| <= 2 min(|a|, |b|)`, so the
/// face values `q +- slope/2` stay between the neighbouring cell values.
#[inline(always)]
pub fn limited_slope(limiter: Limiter, a: f32, b: f32) -> f32 {
    // Branch-free (the sign test is a select): on particle noise the sign of a b is
    // unpredictable.
    let ab = a * b;
    let s = match limiter {
        Limiter::Minmod => {
            if a.abs() < b.abs() {
                a
            } else {
                b
            }
        }
        Limiter::VanLeer => 2.0 * ab / (a + b),
        Limiter::Mc => (0.5 * (a + b).abs())
            .min(2.0 * a.abs())
            .min(2.0 * b.abs())
            .copysign(a),
    };
    if ab > 0.0 { s } else { 0.0 }
}

/// Pressure at the face between a left and a right cell (eq. 14 corrected):
/// `(p_L + p_R)/2 + (u_L - u_R)/2 * rho_face * c_face`.
///
/// A face touching an empty cell: `LITERAL = false` ("vacuum") gives zero;
/// `LITERAL = true` evaluates the same formula with the empty side at rho = u = p = 0,
/// i.e. `p_L/2 + u_L/2 * (rho_L/2) * c_L` (left massive; c_face = sqrt(gamma p_L / rho_L) is
/// what the formula gives, the edge cell's own sound speed), mirrored when the right cell
/// is the massive one.
#[inline(always)]
pub(super) fn face_pressure<const LITERAL: bool>(
    gamma: f32,
    rl: f32,
    pl: f32,
    ul: f32,
    rr: f32,
    pr: f32,
    ur: f32,
) -> f32 {
    if rl <= 0.0 || rr <= 0.0 {
        if !LITERAL {
            return 0.0;
        }
        return if rl > 0.0 {
            0.5 * pl + 0.5 * ul * (0.5 * rl) * (gamma * pl / rl).sqrt()
        } else if rr > 0.0 {
            0.5 * pr - 0.5 * ur * (0.5 * rr) * (gamma * pr / rr).sqrt()
        } else {
            0.0
        };
    }
    let rho_face = 0.5 * (rl + rr);
    let c_face = (gamma * (pl + pr) / (rl + rr)).sqrt();
    0.5 * (pl + pr) + 0.5 * (ul - ur) * rho_face * c_face
}

/// The state `(rho, u_dim, p)` of the middle cell `q` extrapolated half a cell towards `qn`
/// (the cell across the face) with the limited slope of `qo, q, qn`; zero slope when the
/// outer neighbour `qo` is empty. For the right cell of a face the three cells come in
/// reverse order: the differences and the (odd, symmetric) limited slope change sign,
/// which is the extrapolation towards the lower face.
#[inline(always)]
fn face_state(
    gas: &GasGrid<'_>,
    dim: usize,
    [qo, q, qn]: [[f32; 4]; 3],
    [po, p, pn]: [f32; 3],
) -> (f32, f32, f32) {
    if qo[0] <= 0.0 {
        return (q[0], q[dim], p);
    }
    let lim = gas.limiter;
    let half = 0.5;
    // The limited slope keeps `q + slope / 2` between q and qn in exact arithmetic; in
    // f32 it can overshoot qn by a rounding of q when qn is many orders of magnitude
    // smaller (a TSC tail cell next to a dense one): a pressure of -5e-23 next to
    // +7e-24, and then the face's sound speed is the root of a negative number. The
    // clamp changes nothing else (a value inside the interval is returned as it is,
    // and a NaN stays NaN).
    let r = between(
        q[0] + half * limited_slope(lim, q[0] - qo[0], qn[0] - q[0]),
        q[0],
        qn[0],
    );
    let u = between(
        q[dim] + half * limited_slope(lim, q[dim] - qo[dim], qn[dim] - q[dim]),
        q[dim],
        qn[dim],
    );
    let pf = match gas.eos {
        Eos::Isothermal { temperature } => temperature * r,
        Eos::Adiabatic { .. } | Eos::Ideal { .. } => {
            between(p + half * limited_slope(lim, p - po, pn - p), p, pn)
        }
    };
    (r, u, pf)
}

/// `v` clamped to the interval between `a` and `b` (either order); NaN stays NaN.
#[inline(always)]
fn between(v: f32, a: f32, b: f32) -> f32 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    if v < lo {
        lo
    } else if v > hi {
        hi
    } else {
        v
    }
}

/// Pressure at the face between cells `b` and `c` along axis `d` (1..=3 in `cells`) with
/// piecewise-linear face states: `a, b, c, d` are four consecutive cells. A cell whose
/// outer neighbour (`a` for `b`, `d` for `c`) is empty keeps its cell value (zero slope);
/// a face touching an empty cell is the surface rule of [`face_pressure`], unchanged.
/// Isothermal: the face pressure is `T rho_face-state`; adiabatic: p is reconstructed
/// like rho and u (no `powf` per face).
#[inline(always)]
pub(super) fn linear_face<const LITERAL: bool>(
    gas: &GasGrid<'_>,
    gamma: f32,
    [a, b, c, d]: [usize; 4],
    dim: usize,
) -> f32 {
    let (qb, qc) = (gas.cells[b], gas.cells[c]);
    let (pb, pc) = (gas.p(b), gas.p(c));
    if qb[0] <= 0.0 || qc[0] <= 0.0 {
        return face_pressure::<LITERAL>(gamma, qb[0], pb, qb[dim], qc[0], pc, qc[dim]);
    }
    let (qa, qd) = (gas.cells[a], gas.cells[d]);
    let (pa, pd) = (gas.p(a), gas.p(d));
    let (rl, ul, pl) = face_state(gas, dim, [qa, qb, qc], [pa, pb, pc]);
    let (rr, ur, pr) = face_state(gas, dim, [qd, qc, qb], [pd, pc, pb]);
    face_pressure::<false>(gamma, rl, pl, ul, rr, pr, ur)
}

/// Consecutive x-slabs per task of [`compute_field`] (their x faces are shared).
const SLABS_PER_TASK: usize = 4;

/// Writes the grid acceleration and potential `[a_x, a_y, a_z, Phi]` into `field`, in one
/// pass: the gravity gradient by central differences, `-(Phi_{i+1} - Phi_{i-1}) / (2h)`
/// (eq. 12), plus, with `gas`, the pressure acceleration
/// `-(P_{i+1/2} - P_{i-1/2}) / (h rho_i)` on each axis (eqs. 13-15 corrected).
///
/// Only cells with mass (`density > 0`) are written; the others keep stale values. No
/// particle reads them: interpolation uses the same kernel and positions as the deposit,
/// so every cell a particle reads holds (a positive weight of) that particle's own mass,
/// and a cell with weight exactly zero contributes zero times a finite value.
///
/// The per-cell loop is one body on purpose. Split two ways it measured slower in the
/// flagship's gradient+pressure phase (`vplanet bench --threads 1 --repeat 3`, medians
/// 7.9-8.1 ms whole): a per-slab pass with the handed-on faces in a struct behind
/// `&mut`, 8.7-8.9 ms; a per-slab function with the faces of a cell in free functions
/// (handed-on faces in locals), 8.8-9.1 ms.
#[expect(
    clippy::too_many_lines,
    reason = "one hot loop; split, it measured slower (see the doc)"
)]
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
    // Each task does a run of consecutive slabs, so that the x faces, like the y and z
    // faces below, are evaluated once: a slab's upper x faces are the next slab's
    // lower ones (the same arguments in the same order: the same bits).
    let reuse = gas.is_some();
    field
        .par_chunks_mut(slab * SLABS_PER_TASK)
        .enumerate()
        .for_each(|(t, outs)| {
            let fresh = || {
                if reuse {
                    vec![f32::NAN; slab]
                } else {
                    Vec::new()
                }
            };
            let (mut lower_x_next, mut upper_x) = (fresh(), fresh());
            for (s, out) in outs.chunks_mut(slab).enumerate() {
                let i = t * SLABS_PER_TASK + s;
                std::mem::swap(&mut lower_x_next, &mut upper_x);
                let lower_x_known = &lower_x_next;
                let ip = wrap(i as isize + 1, nx) * slab;
                let im = wrap(i as isize - 1, nx) * slab;
                let i0 = i * slab;
                let here = &potential[i0..i0 + slab];
                let xp = &potential[ip..ip + slab];
                let xm = &potential[im..im + slab];
                let mass = &density[i0..i0 + slab];
                // Linear reconstruction: each y and z face is evaluated once and reused by the
                // next cell (NaN: not evaluated, the cell before was empty). The reused value is
                // the same bits the next cell would compute (same function, same four cells).
                // The constant reconstruction reuses its y and z faces the same way (the upper
                // face of a cell is `face_pressure` of the same arguments, in the same order, as
                // the lower face of the next: the same bits, half the square roots).
                let mut upper_y = if reuse {
                    vec![f32::NAN; nz]
                } else {
                    Vec::new()
                };
                for j in 0..ny {
                    let jp = wrap(j as isize + 1, ny) * nz;
                    let jm = wrap(j as isize - 1, ny) * nz;
                    let r = j * nz;
                    let mut upper_z = f32::NAN;
                    for k in 0..nz {
                        if mass[r + k] <= 0.0 {
                            if reuse {
                                upper_x[r + k] = f32::NAN;
                                upper_y[k] = f32::NAN;
                                upper_z = f32::NAN;
                            }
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
                                let literal = gas.surface == Surface::Literal;
                                let [fx, fy, fz] = match gas.reconstruction {
                                    Reconstruction::Constant => {
                                        let p = gas.p(i0 + c);
                                        let face = |o: usize, d: usize, upper: bool| {
                                            let n = gas.cells[o];
                                            let pn = gas.p(o);
                                            match (upper, literal) {
                                                (true, false) => face_pressure::<false>(
                                                    gamma, rho, p, g[d], n[0], pn, n[d],
                                                ),
                                                (false, false) => face_pressure::<false>(
                                                    gamma, n[0], pn, n[d], rho, p, g[d],
                                                ),
                                                (true, true) => face_pressure::<true>(
                                                    gamma, rho, p, g[d], n[0], pn, n[d],
                                                ),
                                                (false, true) => face_pressure::<true>(
                                                    gamma, n[0], pn, n[d], rho, p, g[d],
                                                ),
                                            }
                                        };
                                        let lower_y = if j > 0 && !upper_y[k].is_nan() {
                                            upper_y[k]
                                        } else {
                                            face(i0 + jm + k, 2, false)
                                        };
                                        let lower_z = if k > 0 && !upper_z.is_nan() {
                                            upper_z
                                        } else {
                                            face(i0 + r + km, 3, false)
                                        };
                                        upper_y[k] = face(i0 + jp + k, 2, true);
                                        upper_z = face(i0 + r + kp, 3, true);
                                        let lower_x = if s > 0 && !lower_x_known[c].is_nan() {
                                            lower_x_known[c]
                                        } else {
                                            face(im + c, 1, false)
                                        };
                                        upper_x[c] = face(ip + c, 1, true);
                                        [
                                            upper_x[c] - lower_x,
                                            upper_y[k] - lower_y,
                                            upper_z - lower_z,
                                        ]
                                    }
                                    Reconstruction::Linear => {
                                        // Four consecutive cells per face; both cells of a face
                                        // pass the same four, so they compute the same bits and
                                        // the face forces telescope.
                                        let ip2 = wrap(i as isize + 2, nx) * slab;
                                        let im2 = wrap(i as isize - 2, nx) * slab;
                                        let jp2 = wrap(j as isize + 2, ny) * nz;
                                        let jm2 = wrap(j as isize - 2, ny) * nz;
                                        let kp2 = wrap(k as isize + 2, nz);
                                        let km2 = wrap(k as isize - 2, nz);
                                        let face = |cells: [usize; 4], d: usize| {
                                            if literal {
                                                linear_face::<true>(gas, gamma, cells, d)
                                            } else {
                                                linear_face::<false>(gas, gamma, cells, d)
                                            }
                                        };
                                        let lower_y = if j > 0 && !upper_y[k].is_nan() {
                                            upper_y[k]
                                        } else {
                                            face(
                                                [
                                                    i0 + jm2 + k,
                                                    i0 + jm + k,
                                                    i0 + r + k,
                                                    i0 + jp + k,
                                                ],
                                                2,
                                            )
                                        };
                                        let lower_z = if k > 0 && !upper_z.is_nan() {
                                            upper_z
                                        } else {
                                            face(
                                                [
                                                    i0 + r + km2,
                                                    i0 + r + km,
                                                    i0 + r + k,
                                                    i0 + r + kp,
                                                ],
                                                3,
                                            )
                                        };
                                        upper_y[k] = face(
                                            [i0 + jm + k, i0 + r + k, i0 + jp + k, i0 + jp2 + k],
                                            2,
                                        );
                                        upper_z = face(
                                            [i0 + r + km, i0 + r + k, i0 + r + kp, i0 + r + kp2],
                                            3,
                                        );
                                        let lower_x = if s > 0 && !lower_x_known[c].is_nan() {
                                            lower_x_known[c]
                                        } else {
                                            face([im2 + c, im + c, i0 + c, ip + c], 1)
                                        };
                                        upper_x[c] = face([im + c, i0 + c, ip + c, ip2 + c], 1);
                                        [
                                            upper_x[c] - lower_x,
                                            upper_y[k] - lower_y,
                                            upper_z - lower_z,
                                        ]
                                    }
                                };
                                let s = -inv_h / rho;
                                a[0] += s * fx;
                                a[1] += s * fy;
                                a[2] += s * fz;
                            } else {
                                // Not evaluated here (a NaN density): no face to hand on.
                                upper_x[c] = f32::NAN;
                                upper_y[k] = f32::NAN;
                                upper_z = f32::NAN;
                            }
                        }
                        out[c] = a;
                    }
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The face states of a dense cell, a TSC-tail cell and an empty one, along z, as
    /// the adiabatic run of `tests/cpu/flux_order.rs` met them: before the clamp the tail
    /// cell's face pressure was -5.3e-23 and the face pressure NaN.
    #[test]
    fn a_face_next_to_a_tail_cell_has_a_finite_pressure() {
        let cells = [
            [0.009829473, -0.6501342, 0.4830363, 1.3980694],
            [3.1223992e-9, -0.51763153, 0.63675547, 0.91070706],
            [5.2275787e-14, -0.51763153, 0.63675547, 0.91070706],
            [0.0, 0.0, 0.0, 0.0],
        ];
        let pressure = [4.5104214e-5, 6.6703363e-16, 7.308611e-24, 0.0];
        for limiter in [Limiter::Minmod, Limiter::VanLeer, Limiter::Mc] {
            let gas = GasGrid {
                eos: Eos::Adiabatic {
                    entropy: 1.0,
                    gamma: 5.0 / 3.0,
                },
                cells: &cells,
                pressure: &pressure,
                surface: Surface::Vacuum,
                reconstruction: Reconstruction::Linear,
                limiter,
            };
            let (r, u, p) = face_state(
                &gas,
                3,
                [cells[0], cells[1], cells[2]],
                [pressure[0], pressure[1], pressure[2]],
            );
            assert!(
                p >= pressure[2] && p <= pressure[1],
                "{limiter:?}: p = {p:e}"
            );
            assert!(
                r >= cells[2][0] && r <= cells[1][0],
                "{limiter:?}: rho = {r:e}"
            );
            assert!(u.is_finite());
            let f = linear_face::<false>(&gas, 5.0 / 3.0, [0, 1, 2, 3], 3);
            assert!(
                f.is_finite() && f >= 0.0,
                "{limiter:?}: face pressure {f:e}"
            );
        }
    }

    #[test]
    fn between_clamps_either_order_and_keeps_nan() {
        assert_eq!(between(-1.0, 0.0, 2.0), 0.0);
        assert_eq!(between(3.0, 2.0, 0.0), 2.0);
        assert_eq!(between(1.5, 2.0, 0.0).to_bits(), 1.5f32.to_bits());
        assert!(between(f32::NAN, 0.0, 1.0).is_nan());
    }
}
