//! The ideal gas (`model = "ideal"`, issue 18). Every particle carries its thermal state,
//! by `ideal_variable`:
//! - `energy`: its specific internal energy u; the grid's pressure is
//!   `p = (gamma - 1) rho ubar` with `ubar` the mass-weighted cell mean (the velocity
//!   deposit's kernel). The work of each face pressure on the two cells of the face,
//!   `h^2 P* (u_L - u_R)`, goes half to each cell's thermal energy (the acoustic solver's
//!   energy flux `P* u*` with `u* = (u_L + u_R)/2`, less the kinetic energy the pressure
//!   kick gives the cell). Its dissipative part (the face pressure beyond the centred
//!   cell pressure) goes to the cells' particles in proportion to their mass, the
//!   centred pressure's (pdV) work in proportion to their internal energy (as
//!   adiabatic compression does: `du / u = -(gamma - 1) div v dt`), so a cold particle
//!   sharing a cell with hot ones is not cooled by their expansion.
//! - `entropy`: its entropy function `A = p / rho^gamma`, `p = Abar rho^gamma`; only the
//!   dissipative part of the face work (beyond the centred pressure, for the first-order
//!   flux the acoustic viscosity's `h^2 Z (u_L - u_R)^2 / 2`) is given as heat, never
//!   negative, so A never decreases.
//!
//! `docs/method.md` states the formulation and its time step.

use rayon::prelude::*;

use super::config::{IdealVariable, KernelKind, Reconstruction};
use super::diagnostics::CHUNK;
use super::field::{GasGrid, face_pressure, linear_face};
use super::grid::{GridShape, wrap};
use super::{Simulation, kernel};

impl Simulation {
    /// Ideal gas: deposits mass, momentum and entropy, and fills the gas grid
    /// `[rho, u_x, u_y, u_z]`, the density and the pressure `Abar rho^gamma`. Returns
    /// (max density, internal energy `sum M_c Abar_c rho_c^(gamma-1) / (gamma - 1)`,
    /// max `c^2 = gamma p / rho`).
    pub(super) fn ideal_gas_grid(&mut self, gamma: f32) -> (f64, f64, f64) {
        let energy = self.preset.simulation.ideal_variable == IdealVariable::Energy;
        let shape = self.shape;
        let p = &self.particles;
        let pos = [p.x.as_slice(), p.y.as_slice(), p.z.as_slice()];
        let to_density = p.particle_mass / shape.cell_volume();
        let grouping = if self.drift_since_sort.is_finite() {
            kernel::Grouping::Sorted {
                slab_starts: self.sorter.slab_starts(),
                drift_slabs: self.drift_slabs(),
            }
        } else {
            kernel::Grouping::Unsorted
        };
        let (vx, vy, vz) = (&p.vx, &p.vy, &p.vz);
        self.gas_depositor.deposit(
            &shape,
            self.kernel,
            pos,
            grouping,
            self.isolated,
            |i| [1.0, vx[i], vy[i], vz[i]],
            &mut self.gas,
        );
        // The kernel-weighted entropy sum, in the density grid until it is overwritten
        // by the density below.
        let a = &p.thermal;
        let sums: &mut [[f32; 1]] = bytemuck::cast_slice_mut(&mut self.density);
        self.mass_depositor.deposit(
            &shape,
            self.kernel,
            pos,
            grouping,
            self.isolated,
            |i| [a[i]],
            sums,
        );
        let cell_mass = p.particle_mass as f64;
        let g64 = gamma as f64;
        let slab = shape.slab_len();
        let parts: Vec<(f64, f64, f64)> = self
            .gas
            .par_chunks_mut(slab)
            .zip(self.density.par_chunks_mut(slab))
            .zip(self.pressure.par_chunks_mut(slab))
            .map(|((g, d), pr)| {
                let (mut mx, mut th, mut c2) = (0.0f64, 0.0f64, 0.0f64);
                for c in 0..g.len() {
                    let w = g[c][0];
                    let rho = w * to_density;
                    let inv = if w > 0.0 { 1.0 / w } else { 0.0 };
                    let state = d[c] * inv;
                    g[c] = [rho, g[c][1] * inv, g[c][2] * inv, g[c][3] * inv];
                    d[c] = rho;
                    let pc = if energy {
                        (gamma - 1.0) * rho * state
                    } else {
                        state * rho.powf(gamma)
                    };
                    pr[c] = pc;
                    if w > 0.0 {
                        mx = mx.max(rho as f64);
                        let u = if energy {
                            state as f64
                        } else {
                            state as f64 * (rho as f64).powf(g64 - 1.0) / (g64 - 1.0)
                        };
                        th += w as f64 * cell_mass * u;
                        c2 = c2.max((gamma * pc / rho) as f64);
                    } else if !rho.is_finite() {
                        mx = f64::NAN;
                    }
                }
                (mx, th, c2)
            })
            .collect();
        let mut out = (0.0f64, 0.0f64, 0.0f64);
        for &(m, t, c) in &parts {
            out.0 = if m.is_nan() || out.0.is_nan() {
                f64::NAN
            } else {
                out.0.max(m)
            };
            out.1 += t;
            out.2 = out.2.max(c);
        }
        out
    }

    /// Ideal gas, before the kick of a step (positions of the last force evaluation,
    /// those of the deposit):
    /// - heats every particle by `kick` times its share of the cells' heating rate:
    ///   `A_p += (gamma - 1) kick q(x_p) / r(x_p)` with `q` the kernel-interpolated
    ///   specific heating rate and `r` the interpolated `rho^(gamma-1)`, so the internal
    ///   energy `sum_c M_c Abar_c rho_c^(gamma-1) / (gamma-1)` grows by exactly
    ///   `kick * sum_c H_c`;
    /// - relaxes each velocity towards the interpolated cell velocity,
    ///   `v <- u(x_p) + f (v - u(x_p))` with one `f = exp(-relaxation kick c_max / h)`
    ///   for all particles (then `sum m (v - u(x_p)) = 0` is unchanged and momentum is
    ///   conserved), and gives the kinetic energy this removes from the particle,
    ///   `(|v|^2 - |v_new|^2) / 2` (never counted below zero), to the same particle as
    ///   heat.
    ///
    /// No increment of `A` is ever negative.
    pub(super) fn heat_particles(&mut self, kick: f32, gamma: f32) {
        let (shape, kernel, isolated) = (self.shape, self.kernel, self.isolated);
        let s = &self.preset.simulation;
        let keep = if s.relaxation > 0.0 {
            (-s.relaxation * kick as f64 * self.stats.max_sound_speed / shape.cell_size as f64)
                .exp() as f32
        } else {
            1.0
        };
        let step = HeatStep {
            shape,
            isolated,
            heat: &self.heat,
            gas: &self.gas,
            kick,
            gamma_1: gamma - 1.0,
            keep,
            energy: s.ideal_variable == IdealVariable::Energy,
        };
        let p = &mut self.particles;
        let (x, y, z) = (&p.x, &p.y, &p.z);
        p.thermal
            .par_chunks_mut(CHUNK)
            .zip(p.vx.par_chunks_mut(CHUNK))
            .zip(p.vy.par_chunks_mut(CHUNK))
            .zip(p.vz.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (((a, vx), vy), vz))| {
                let r = c * CHUNK..c * CHUNK + a.len();
                let pos = [&x[r.clone()], &y[r.clone()], &z[r]];
                let v = [vx, vy, vz];
                match kernel {
                    KernelKind::Ngp => step.run::<1>(pos, a, v),
                    KernelKind::Cic => step.run::<2>(pos, a, v),
                    KernelKind::Tsc => step.run::<3>(pos, a, v),
                }
            });
    }
}

/// The grids and factors of one heating pass.
struct HeatStep<'a> {
    shape: GridShape,
    isolated: bool,
    heat: &'a [[f32; 4]],
    gas: &'a [[f32; 4]],
    kick: f32,
    gamma_1: f32,
    keep: f32,
    /// The particles carry u (else A).
    energy: bool,
}

impl HeatStep<'_> {
    #[inline(never)]
    fn run<const W: usize>(&self, pos: [&[f32]; 3], a: &mut [f32], v: [&mut [f32]; 3]) {
        let [vx, vy, vz] = v;
        for i in 0..a.len() {
            let (x, y, z) = (pos[0][i], pos[1][i], pos[2][i]);
            if self.isolated && !kernel::on_grid(&self.shape, x, y, z) {
                continue;
            }
            let f = kernel::interpolate_w::<W>(&self.shape, self.heat, x, y, z);
            if f[1] <= 0.0 || f[1].is_nan() {
                continue;
            }
            // Entropy: the heat is never negative. Energy: the face work heats or cools.
            let mut du = if self.energy {
                self.kick * (f[0] + f[2] * a[i])
            } else {
                self.kick * f[0].max(0.0)
            };
            if self.keep < 1.0 {
                let u = kernel::interpolate_w::<W>(&self.shape, self.gas, x, y, z);
                let old = [vx[i], vy[i], vz[i]];
                let new = [1, 2, 3].map(|d| u[d] + self.keep * (old[d - 1] - u[d]));
                let e = |w: [f32; 3]| w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
                // Entropy: never counted below zero (A must not decrease). Energy: the
                // kinetic energy change exactly (the floor below keeps u positive).
                let freed = 0.5 * (e(old) - e(new));
                du += if self.energy { freed } else { freed.max(0.0) };
                vx[i] = new[0];
                vy[i] = new[1];
                vz[i] = new[2];
            }
            if self.energy {
                // Time-step condition: one step may not take more than half a particle's
                // internal energy (the floor is reached only in a too long step; it
                // would break energy conservation, and the tests measure that it holds).
                a[i] = (a[i] + du).max(0.5 * a[i]);
            } else {
                a[i] += self.gamma_1 * du / f[1];
            }
        }
    }
}

/// The heat rate of one face between two cells with mass, as (dissipative, adiabatic)
/// parts. Entropy: the work rate of the part of the face pressure beyond the centred cell
/// pressure, `h^2 (P* - (p_L + p_R)/2) (u_L - u_R)`, never negative (see
/// `docs/method.md`: for the first-order flux it is the acoustic viscosity's
/// `h^2 Z (u_L - u_R)^2 / 2` exactly; with linear face states it is clipped at zero), and
/// no adiabatic part (the equation of state has it). Energy: the whole face work
/// `P* (u_L - u_R)`, split into the same dissipative part and the centred pressure's
/// work `(p_L + p_R)/2 (u_L - u_R)` (the pdV part).
#[inline(always)]
fn face_heat(energy: bool, p_face: f32, pl: f32, ul: f32, pr: f32, ur: f32) -> (f64, f64) {
    let du = (ul - ur) as f64;
    let w = (p_face - 0.5 * (pl + pr)) as f64 * du;
    if energy {
        return (w, 0.5 * (pl + pr) as f64 * du);
    }
    (w.max(0.0), 0.0)
}

/// Fills `heat` with `[q_c, rho_c^(gamma-1), e_c, 0]` per cell (`q_c = H_c / M_c`, the
/// specific heating rate of the part given by mass; `e_c = H'_c / E_c` the rate per unit
/// internal energy of the part given in proportion to u, energy variable only; `H_c`
/// half the heat rate of each of the cell's six faces) and
/// returns the total heating rate `sum_c H_c`. Empty cells get zeros. The faces are the
/// pressure flux's own (`field.rs`), reconstruction included; a face touching an empty
/// cell (the surface, either rule) makes no heat.
pub(super) fn compute_heating(
    shape: &GridShape,
    gas: &GasGrid<'_>,
    gamma: f32,
    variable: IdealVariable,
    heat: &mut [[f32; 4]],
) -> f64 {
    let energy = variable == IdealVariable::Energy;
    let [nx, ny, nz] = shape.cells;
    let slab = shape.slab_len();
    let h = shape.cell_size as f64;
    let area = h * h;
    let volume = h * h * h;
    let linear = gas.reconstruction == Reconstruction::Linear;
    // The heat of the face between cells `l` and `r` (`a, l, r, b` consecutive along the
    // axis `d`).
    let face = |[a, l, r, b]: [usize; 4], d: usize| -> (f64, f64) {
        let (ql, qr) = (gas.cells[l], gas.cells[r]);
        if ql[0] <= 0.0 || qr[0] <= 0.0 {
            return (0.0, 0.0);
        }
        let (pl, pr) = (gas.pressure[l], gas.pressure[r]);
        let p_face = if linear {
            linear_face::<false>(gas, gamma, [a, l, r, b], d)
        } else {
            face_pressure::<false>(gamma, ql[0], pl, ql[d], qr[0], pr, qr[d])
        };
        face_heat(energy, p_face, pl, ql[d], pr, qr[d])
    };
    let parts: Vec<f64> = heat
        .par_chunks_mut(slab)
        .enumerate()
        .map(|(i, out)| {
            let xi = |o: isize| wrap(i as isize + o, nx) * slab;
            let mut total = 0.0f64;
            for j in 0..ny {
                let yj = |o: isize| wrap(j as isize + o, ny) * nz;
                for k in 0..nz {
                    let zk = |o: isize| wrap(k as isize + o, nz);
                    let c = j * nz + k;
                    let rho = gas.cells[i * slab + c][0];
                    if rho <= 0.0 {
                        out[c] = [0.0; 4];
                        continue;
                    }
                    let (x0, y0, z0) = (xi(0), yj(0), zk(0));
                    let at = |x: usize, y: usize, z: usize| x + y + z;
                    let (mut diss, mut adia) = (0.0f64, 0.0f64);
                    let mut add = |(d, a): (f64, f64)| {
                        diss += d;
                        adia += a;
                    };
                    for (lo, d) in [(-2isize, 1usize), (-1, 1)] {
                        add(face([0, 1, 2, 3].map(|s| at(xi(lo + s), y0, z0)), d));
                    }
                    for lo in [-2isize, -1] {
                        add(face([0, 1, 2, 3].map(|s| at(x0, yj(lo + s), z0)), 2));
                    }
                    for lo in [-2isize, -1] {
                        add(face([0, 1, 2, 3].map(|s| at(x0, y0, zk(lo + s))), 3));
                    }
                    let (mut diss, mut adia) = (0.5 * area * diss, 0.5 * area * adia);
                    total += diss + adia;
                    let m = rho as f64 * volume;
                    // Energy: the cell's internal energy `E_c = h^3 p_c / (gamma - 1)`
                    // (`M_c ubar_c`, the deposit's). The pdV part goes to the particles in
                    // proportion to their u (`u_p += kick u_p adia / E_c`), the
                    // dissipative part in proportion to mass; a negative dissipative
                    // part (linear faces) goes with the pdV part. Both sums over the
                    // particles are exactly the cell's (`sum_p m W_pc u_p = E_c`).
                    let e_c = volume * gas.pressure[i * slab + c] as f64 / (gamma as f64 - 1.0);
                    let has_energy = e_c > 0.0;
                    if !has_energy {
                        diss += adia;
                        adia = 0.0;
                    } else if diss < 0.0 {
                        adia += diss;
                        diss = 0.0;
                    }
                    let per_energy = if has_energy { adia / e_c } else { 0.0 };
                    out[c] = [
                        (diss / m) as f32,
                        rho.powf(gamma - 1.0),
                        per_energy as f32,
                        0.0,
                    ];
                }
            }
            total
        })
        .collect();
    parts.iter().sum()
}
