//! The ideal gas (`model = "ideal"`). Every particle carries its thermal state,
//! by `ideal_variable`:
//! - `energy`: its specific internal energy u; the grid's pressure is
//!   `p = (gamma - 1) rho ubar` with `ubar` the mass-weighted cell mean (the velocity
//!   deposit's kernel). At each kick, the work of each face pressure on its two cells,
//!   `h^2 P* (w_L - w_R)`, is given back as heat, with `w` the cells' time-centred
//!   velocities over the kick (`v + kick a / 2`, deposited), so that it is exactly minus
//!   the kinetic energy the pressure part of the kick adds. The acoustic solver's energy
//!   flux `P* u*` (star velocity `u* = (w_L + w_R)/2 + (p_L - p_R) / (2 Z)`) decides each
//!   cell's share. Its dissipative part (beyond the centred pressure's work) goes to the
//!   cells' particles in proportion to their mass, the centred pressure's (pdV) work in
//!   proportion to their internal energy (as adiabatic compression does:
//!   `du / u = -(gamma - 1) div v dt`), so a cold particle sharing a cell with hot ones
//!   is not cooled by their expansion. The optional velocity relaxation's freed kinetic
//!   energy is split into a never-negative part per cell and one per particle, exactly.
//! - `entropy`: its entropy function `A = p / rho^gamma`, `p = Abar rho^gamma`; only the
//!   dissipative part of the face work (beyond the centred pressure, for the first-order
//!   flux the acoustic viscosity's `h^2 Z (u_L - u_R)^2 / 2`) is given as heat, never
//!   negative, so A never decreases.
//!
//! `docs/method.md` states the formulation and its time step.

use rayon::prelude::*;

use super::config::{IdealVariable, KernelKind, Reconstruction, Surface};
use super::diagnostics::CHUNK;
use super::field::{GasGrid, face_pressure, linear_face};
use super::grid::{GridShape, wrap};
use super::integrator::deposit_grouping;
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
        let grouping = deposit_grouping(&self.sorter, self.drift_since_sort);
        let (vx, vy, vz) = (&p.vx, &p.vy, &p.vz);
        // This writes `gas` without the isothermal row mask.
        self.gas_rows = None;
        self.gas_depositor.deposit(
            &shape,
            self.kernel,
            pos,
            grouping,
            self.isolated,
            &[vx, vy, vz],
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
            &[a],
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
    /// - relaxes each velocity towards the interpolated cell velocity,
    ///   `v <- u(x_p) + f (v - u(x_p))` with one `f = exp(-relaxation kick c_max / h)`
    ///   for all particles (then `sum m (v - u(x_p)) = 0` is unchanged and momentum is
    ///   conserved). `entropy`: the kinetic energy this removes from the particle,
    ///   `(|v|^2 - |v_new|^2) / 2` (never counted below zero), goes to the same particle
    ///   as heat. `energy`: it goes to the cells of the particle's kernel, and from them
    ///   to their particles with the dissipative heat ([`Simulation::centred_heating`]),
    ///   exactly, and never more than a cell freed;
    /// - heats every particle by `kick` times its share of the cells' heating rate.
    ///   `entropy`: `A_p += (gamma - 1) kick q(x_p) / r(x_p)` with `q` the
    ///   kernel-interpolated specific heating rate and `r` the interpolated
    ///   `rho^(gamma-1)`, so the internal energy
    ///   `sum_c M_c Abar_c rho_c^(gamma-1) / (gamma-1)` grows by exactly
    ///   `kick * sum_c H_c`; no increment of `A` is ever negative. `energy`:
    ///   `u_p += kick (q(x_p) + u_p e(x_p))`, the face work at the time-centred
    ///   velocities of this kick, so kinetic + internal energy is conserved to round-off
    ///   (no gravity) or to the leapfrog's error (gravity).
    pub(super) fn heat_particles(&mut self, kick: f32, gamma: f32) {
        let (shape, kernel, isolated) = (self.shape, self.kernel, self.isolated);
        let s = &self.preset.simulation;
        let keep = if s.relaxation > 0.0 {
            (-s.relaxation * kick as f64 * self.stats.max_sound_speed / shape.cell_size as f64)
                .exp() as f32
        } else {
            1.0
        };
        let energy = s.ideal_variable == IdealVariable::Energy;
        if energy {
            self.centred_heating(kick, keep, gamma);
        }
        let Some(grids) = &self.ideal else {
            return; // not the ideal gas: no thermal state to heat
        };
        let step = HeatStep {
            shape,
            isolated,
            heat: &grids.heat,
            gas: &self.gas,
            kick,
            gamma_1: gamma - 1.0,
            keep,
            energy,
        };
        let p = &mut self.particles;
        let (x, y, z) = (&p.x, &p.y, &p.z);
        let floor: f64 = p
            .thermal
            .par_chunks_mut(CHUNK)
            .zip(p.vx.par_chunks_mut(CHUNK))
            .zip(p.vy.par_chunks_mut(CHUNK))
            .zip(p.vz.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (((a, vx), vy), vz))| {
                let r = c * CHUNK..c * CHUNK + a.len();
                let pos = [&x[r.clone()], &y[r.clone()], &z[r]];
                let v = [vx, vy, vz];
                match kernel {
                    KernelKind::Ngp => step.run::<1>(pos, a, v),
                    KernelKind::Cic => step.run::<2>(pos, a, v),
                    KernelKind::Tsc => step.run::<3>(pos, a, v),
                }
            })
            .collect::<Vec<f64>>()
            .iter()
            .sum();
        self.stats.floor_energy = floor * p.particle_mass as f64;
    }

    /// Ideal gas, `energy`: the internal energy the floor `u >= u/2` added in the last
    /// step (code units; zero unless a step was too long for some particle, which would
    /// break energy conservation by this much). Zero for `entropy`.
    pub fn ideal_floor_energy(&self) -> f64 {
        self.stats.floor_energy
    }

    /// The heat (an energy) that a kick of `half_kick` from the current velocities
    /// gives the gas, for the diagnostics' synchronised velocities: `entropy`, the force
    /// evaluation's heating rate times `half_kick`; `energy`, the face work at the
    /// time-centred velocities of that kick (no relaxation), which is exactly minus the
    /// kinetic energy the pressure part of the kick adds.
    pub(super) fn half_kick_heat(&mut self, half_kick: f32) -> f64 {
        let Some(super::Eos::Ideal { gamma }) = self.eos else {
            return 0.0;
        };
        if self.preset.simulation.ideal_variable == IdealVariable::Energy {
            if half_kick <= 0.0 {
                return 0.0;
            }
            half_kick as f64 * self.centred_heating(half_kick, 1.0, gamma)
        } else {
            half_kick as f64 * self.stats.heating_rate
        }
    }

    /// Ideal gas, `energy`, at the positions of the last deposit: deposits each
    /// particle's time-centred velocity over a kick, `w_p = v'_p + kick a(x_p) / 2`
    /// (`v'` relaxed with `keep`, `a` the whole grid acceleration), and the kinetic
    /// energy its relaxation frees, `(|v|^2 - |v'|^2) / 2`; then fills `heat` with the
    /// face work at the cell means `w_c` plus each cell's freed energy over `kick`.
    /// Returns the total heating rate.
    ///
    /// Why `w`: the kick changes the kinetic energy by
    /// `kick sum_p m a(x_p) . w_p = kick sum_c a_c . M_c w_c` (the kernel identity,
    /// deposit and interpolation with the same weights), whose pressure part is minus the
    /// face work `kick sum_faces h^2 P* (w_L - w_R)` given here as heat: the balance is
    /// exact, where the deposited `v_(n-1/2)` missed `kick^2 sum m a . a / 2` per step.
    fn centred_heating(&mut self, kick: f32, keep: f32, gamma: f32) -> f64 {
        let (shape, kernel, isolated) = (self.shape, self.kernel, self.isolated);
        let Some(grids) = &mut self.ideal else {
            return 0.0; // not the ideal gas: no face work to give as heat
        };
        let p = &self.particles;
        let pos = [p.x.as_slice(), p.y.as_slice(), p.z.as_slice()];
        let grouping = deposit_grouping(&self.sorter, self.drift_since_sort);
        let (vx, vy, vz) = (&p.vx, &p.vy, &p.vz);
        let (field, gas) = (&self.field, &self.gas);
        let half = 0.5 * kick;
        let at = |grid: &[[f32; 4]], x: f32, y: f32, z: f32| match kernel {
            KernelKind::Ngp => kernel::interpolate_w::<1>(&shape, grid, x, y, z),
            KernelKind::Cic => kernel::interpolate_w::<2>(&shape, grid, x, y, z),
            KernelKind::Tsc => kernel::interpolate_w::<3>(&shape, grid, x, y, z),
        };
        self.gas_depositor.deposit(
            &shape,
            kernel,
            pos,
            grouping,
            isolated,
            &[vx, vy, vz],
            |i| {
                let (x, y, z) = (pos[0][i], pos[1][i], pos[2][i]);
                let f = at(field, x, y, z);
                let mut v = [vx[i], vy[i], vz[i]];
                let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if keep < 1.0 {
                    (v, _) = relaxed(v, at(gas, x, y, z), keep);
                }
                [
                    v2,
                    v[0] + half * f[0],
                    v[1] + half * f[1],
                    v[2] + half * f[2],
                ]
            },
            &mut grids.centred,
        );
        // Per cell: [sum_p m W_pc |v_p|^2, w_c] (the weight sum is rho_c / to_density).
        let to_density = p.particle_mass / shape.cell_volume();
        let mass = p.particle_mass;
        grids
            .centred
            .par_chunks_mut(shape.slab_len())
            .zip(self.gas.par_chunks(shape.slab_len()))
            .for_each(|(w, g)| {
                for (w, g) in w.iter_mut().zip(g) {
                    let s = if g[0] > 0.0 { to_density / g[0] } else { 0.0 };
                    *w = [w[0] * mass, w[1] * s, w[2] * s, w[3] * s];
                }
            });
        let gas = GasGrid {
            eos: super::Eos::Ideal { gamma },
            cells: &self.gas,
            pressure: &self.pressure,
            surface: self.preset.simulation.surface,
            reconstruction: self.preset.simulation.reconstruction,
            limiter: self.preset.simulation.limiter,
        };
        let eps = 1.0 - keep as f64;
        let work = Work {
            velocities: &grids.centred,
            inv_kick: 1.0 / kick as f64,
            relax: eps - 0.5 * eps * eps,
        };
        face_heating(&shape, &gas, gamma, Some(work), &mut grids.heat)
    }
}

/// The relaxed velocity `u + keep (v - u)` and the kinetic energy per unit mass that the
/// relaxation frees, `(|v|^2 - |v'|^2) / 2` (negative for a particle slower than its
/// cell; the sum over a cell is what the cell frees).
#[inline(always)]
fn relaxed(v: [f32; 3], u: [f32; 4], keep: f32) -> ([f32; 3], f32) {
    let new = [1, 2, 3].map(|d| u[d] + keep * (v[d - 1] - u[d]));
    let e = |w: [f32; 3]| w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    (new, 0.5 * (e(v) - e(new)))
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
    /// Heats (and relaxes) the particles of one chunk; returns the specific energy the
    /// floor added (energy variable), summed over the chunk.
    #[inline(never)]
    fn run<const W: usize>(&self, pos: [&[f32]; 3], a: &mut [f32], v: [&mut [f32]; 3]) -> f64 {
        let [vx, vy, vz] = v;
        let mut floor = 0.0f64;
        for i in 0..a.len() {
            let (x, y, z) = (pos[0][i], pos[1][i], pos[2][i]);
            if self.isolated && !kernel::on_grid(&self.shape, x, y, z) {
                continue;
            }
            let f = kernel::interpolate_w::<W>(&self.shape, self.heat, x, y, z);
            // Relaxation, with the same bits as the deposit of `centred_heating`.
            let (mut freed, mut own) = (0.0, 0.0);
            if self.keep < 1.0 {
                let u = kernel::interpolate_w::<W>(&self.shape, self.gas, x, y, z);
                let new;
                (new, freed) = relaxed([vx[i], vy[i], vz[i]], u, self.keep);
                vx[i] = new[0];
                vy[i] = new[1];
                vz[i] = new[2];
                // Energy: the particle's own part of what it freed, the spread of the
                // cell velocities over its kernel, `eps^2 / 2 (<|u_c|^2> - |u(x_p)|^2)
                // >= 0`; the rest is in its cells' `q` (docs/method.md).
                let eps = 1.0 - self.keep;
                let u2 = u[1] * u[1] + u[2] * u[2] + u[3] * u[3];
                own = 0.5 * eps * eps * (f[3] - u2).max(0.0);
            }
            if f[1] <= 0.0 || f[1].is_nan() {
                continue;
            }
            if self.energy {
                // The face work heats or cools; the freed energy is in the cells' `q`
                // and the particle's own part.
                let target = a[i] + self.kick * (f[0] + f[2] * a[i]) + own;
                // Time-step condition: one step may not take more than half a particle's
                // internal energy (the floor is reached only in a too long step; it
                // would break energy conservation by what it adds, which is counted).
                let new = target.max(0.5 * a[i]);
                floor += (new - target) as f64;
                a[i] = new;
            } else {
                // Entropy: the heat is never negative, the freed energy never counted
                // below zero (A must not decrease).
                let du = self.kick * f[0].max(0.0) + freed.max(0.0);
                a[i] += self.gamma_1 * du / f[1];
            }
        }
        floor
    }
}

/// The time-centred velocities of a kick, for the energy variable's face work, and what
/// the relaxation frees: `[sum_p m W_pc |v_p|^2, w_x, w_y, w_z]` per cell and
/// `relax = eps - eps^2 / 2` (`eps = 1 - keep`).
/// The ideal gas's own grids, one entry per cell.
pub(super) struct IdealGrids {
    /// `[q_c, rho_c^(gamma-1), e_c, |u_c|^2 or 0]` ([`face_heating`]).
    pub(super) heat: Vec<[f32; 4]>,
    /// Energy variable: `[freed energy, time-centred velocity]` of the current kick
    /// ([`Simulation::centred_heating`]).
    pub(super) centred: Vec<[f32; 4]>,
}

impl IdealGrids {
    /// Zeroed grids of `cells` cells.
    pub(super) fn new(cells: usize) -> Self {
        Self {
            heat: vec![[0.0; 4]; cells],
            centred: vec![[0.0; 4]; cells],
        }
    }
}

struct Work<'a> {
    velocities: &'a [[f32; 4]],
    inv_kick: f64,
    relax: f64,
}

/// Entropy variable: the heat rate of one face between two cells with mass: the work
/// rate of the part of the face pressure beyond the centred cell pressure,
/// `h^2 (P* - (p_L + p_R)/2) (u_L - u_R)`, never negative (see `docs/method.md`: for the
/// first-order flux it is the acoustic viscosity's `h^2 Z (u_L - u_R)^2 / 2` exactly;
/// with linear face states it is clipped at zero), as (dissipative, adiabatic = 0)
/// parts: the equation of state has the adiabatic part.
#[inline(always)]
fn face_heat(p_face: f32, pl: f32, ul: f32, pr: f32, ur: f32) -> (f64, f64) {
    let du = (ul - ur) as f64;
    let w = (p_face - 0.5 * (pl + pr)) as f64 * du;
    (w.max(0.0), 0.0)
}

/// Energy variable: the heat rate one face (area 1) gives one of its two cells, as
/// (dissipative, adiabatic) parts, from the face pressure `P*` and the cells'
/// `[rho, p, w]` (`w` the time-centred velocity along the face normal). The acoustic
/// solver's energy flux `P* u*` with its star velocity
/// `u* = (w_L + w_R)/2 + (p_L - p_R) / (2 Z)`, `Z = rho_face c_face` (the face pressure's
/// impedance), less the work of the face force on the cell: the left cell gets
/// `P* (w_L - u*)`, the right one `P* (u* - w_R)`; the two add up to the whole work
/// `P* (w_L - w_R)` for any `u*`, the star velocity only decides the share (the pressure
/// term gives the low-pressure side, the one a shock runs into, its heat). The adiabatic
/// part is the centred pressure's `(p_L + p_R)/2 (w_L - w_R) / 2` on each side, the
/// dissipative part the rest.
#[inline(always)]
fn energy_face_heat(gamma: f32, p_face: f32, l: [f32; 3], r: [f32; 3], left: bool) -> (f64, f64) {
    let ([rl, pl, wl], [rr, pr, wr]) = (l.map(f64::from), r.map(f64::from));
    let p_star = p_face as f64;
    let sum_p = pl + pr;
    let z = 0.5 * (rl + rr) * (gamma as f64 * sum_p / (rl + rr)).sqrt();
    let mut u_star = 0.5 * (wl + wr);
    if z > 0.0 {
        u_star += (pl - pr) / (2.0 * z);
    }
    let heat = if left {
        p_star * (wl - u_star)
    } else {
        p_star * (u_star - wr)
    };
    let adia = 0.25 * sum_p * (wl - wr);
    (heat - adia, adia)
}

/// The force evaluation's heating: `entropy` fills `heat` (at the deposited cell
/// velocities, [`face_heating`]) and returns its total rate; `energy` does nothing and
/// returns 0 (its heat is the face work at the time-centred velocities of each kick,
/// known only at the kick: `Simulation::centred_heating`).
pub(super) fn compute_heating(
    shape: &GridShape,
    gas: &GasGrid<'_>,
    gamma: f32,
    variable: IdealVariable,
    heat: &mut [[f32; 4]],
) -> f64 {
    if variable == IdealVariable::Energy {
        return 0.0;
    }
    face_heating(shape, gas, gamma, None, heat)
}

/// Fills `heat` with `[q_c, rho_c^(gamma-1), e_c, 0]` per cell (`q_c = H_c / M_c`, the
/// specific heating rate of the part given by mass; `e_c = H'_c / E_c` the rate per unit
/// internal energy of the part given in proportion to u, energy variable only; `H_c`
/// half the heat rate of each of the cell's six faces) and
/// returns the total heating rate `sum_c H_c`. Empty cells get zeros. The faces are the
/// pressure flux's own (`field.rs`), reconstruction included; a face touching an empty
/// cell (the surface) makes no heat, except with `surface = "literal"` and the energy
/// variable, where its work goes to the massive cell. `work`: the energy variable, whose
/// face work uses the time-centred velocities `w` (not the deposited cell velocities) and
/// whose cells add their freed relaxation energy over the kick to the dissipative part;
/// `None`: the entropy variable.
fn face_heating(
    shape: &GridShape,
    gas: &GasGrid<'_>,
    gamma: f32,
    work: Option<Work<'_>>,
    heat: &mut [[f32; 4]],
) -> f64 {
    let [nx, ny, nz] = shape.cells;
    let slab = shape.slab_len();
    let h = shape.cell_size as f64;
    let faces = FaceHeat {
        gas,
        gamma,
        linear: gas.reconstruction == Reconstruction::Linear,
        literal: gas.surface == Surface::Literal,
        work: work.as_ref(),
        area: h * h,
        volume: h * h * h,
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
                    if gas.cells[i * slab + c][0] <= 0.0 {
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
                    // The lower face (`lo = -2`: the cell is its right one), then the
                    // upper face (the cell is its left one), on each axis.
                    for (lo, left) in [(-2isize, false), (-1, true)] {
                        add(faces.of([0, 1, 2, 3].map(|s| at(xi(lo + s), y0, z0)), 1, left));
                    }
                    for (lo, left) in [(-2isize, false), (-1, true)] {
                        add(faces.of([0, 1, 2, 3].map(|s| at(x0, yj(lo + s), z0)), 2, left));
                    }
                    for (lo, left) in [(-2isize, false), (-1, true)] {
                        add(faces.of([0, 1, 2, 3].map(|s| at(x0, y0, zk(lo + s))), 3, left));
                    }
                    let (cell, rate) = faces.cell(i * slab + c, diss, adia);
                    out[c] = cell;
                    total += rate;
                }
            }
            total
        })
        .collect();
    parts.iter().sum()
}

/// What [`face_heating`] reads for every face and cell.
struct FaceHeat<'a, 'g> {
    gas: &'a GasGrid<'g>,
    gamma: f32,
    linear: bool,
    literal: bool,
    /// The energy variable's time-centred velocities and relaxation; `None`: entropy.
    work: Option<&'a Work<'a>>,
    /// Face area and cell volume, h^2 and h^3.
    area: f64,
    volume: f64,
}

impl FaceHeat<'_, '_> {
    /// The heat of the face between cells `l` and `r` (`a, l, r, b` consecutive along
    /// the axis `d`) for one of its cells (`left`: the cell is `l`), as (dissipative,
    /// adiabatic) parts.
    #[inline(always)]
    fn of(&self, [a, l, r, b]: [usize; 4], d: usize, left: bool) -> (f64, f64) {
        let (gas, gamma) = (self.gas, self.gamma);
        let (ql, qr) = (gas.cells[l], gas.cells[r]);
        let (pl, pr) = (gas.p(l), gas.p(r));
        if ql[0] <= 0.0 || qr[0] <= 0.0 {
            // The surface. `vacuum`: no face pressure, no work. `literal` (energy
            // variable): the face pressure pushes the massive cell alone, so it gets the
            // whole work back as heat, `P_f w` (left) or `-P_f w` (right), as the
            // adiabatic part (expansion into vacuum cools in proportion to u).
            return match self.work {
                Some(w) if self.literal => {
                    let p_face = face_pressure::<true>(gamma, ql[0], pl, ql[d], qr[0], pr, qr[d]);
                    let (wl, wr) = (w.velocities[l][d], w.velocities[r][d]);
                    let work = if left { wl } else { -wr };
                    (0.0, p_face as f64 * work as f64)
                }
                _ => (0.0, 0.0),
            };
        }
        let p_face = if self.linear {
            linear_face::<false>(gas, gamma, [a, l, r, b], d)
        } else {
            face_pressure::<false>(gamma, ql[0], pl, ql[d], qr[0], pr, qr[d])
        };
        match self.work {
            Some(w) => {
                let (wl, wr) = (w.velocities[l][d], w.velocities[r][d]);
                energy_face_heat(gamma, p_face, [ql[0], pl, wl], [qr[0], pr, wr], left)
            }
            None => {
                // Half of the face's heat to each cell (exact in f64: the sum of the
                // halves is the half of the sum).
                let (d, a) = face_heat(p_face, pl, ql[d], pr, qr[d]);
                (0.5 * d, 0.5 * a)
            }
        }
    }

    /// The cell `c`'s `[q_c, rho_c^(gamma-1), e_c, |u_c|^2 or 0]` from the sums of its
    /// six faces' (dissipative, adiabatic) parts, and its heating rate.
    #[inline(always)]
    fn cell(&self, c: usize, diss: f64, adia: f64) -> ([f32; 4], f64) {
        let (gas, gamma, volume) = (self.gas, self.gamma, self.volume);
        let rho = gas.cells[c][0];
        let (mut diss, mut adia) = (self.area * diss, self.area * adia);
        let g = gas.cells[c];
        let u2 = g[1] * g[1] + g[2] * g[2] + g[3] * g[3];
        if let Some(w) = self.work {
            // What the relaxation frees in this cell, as a rate over the kick:
            // `(eps - eps^2/2) sum_p m W_pc |v_p - u_c|^2 >= 0` (docs/method.md).
            let m = rho as f64 * volume;
            let spread = w.velocities[c][0] as f64 - m * u2 as f64;
            diss += w.relax * spread.max(0.0) * w.inv_kick;
        }
        let rate = diss + adia;
        let m = rho as f64 * volume;
        // Energy: the cell's internal energy `E_c = h^3 p_c / (gamma - 1)`
        // (`M_c ubar_c`, the deposit's). The pdV part goes to the particles in
        // proportion to their u (`u_p += kick u_p adia / E_c`), the
        // dissipative part in proportion to mass; a negative dissipative
        // part (linear faces) goes with the pdV part. Both sums over the
        // particles are exactly the cell's (`sum_p m W_pc u_p = E_c`).
        let e_c = volume * gas.p(c) as f64 / (gamma as f64 - 1.0);
        let has_energy = e_c > 0.0;
        if !has_energy {
            diss += adia;
            adia = 0.0;
        } else if diss < 0.0 {
            adia += diss;
            diss = 0.0;
        }
        let per_energy = if has_energy { adia / e_c } else { 0.0 };
        // `|u_c|^2` for the relaxation's per-particle part (energy variable).
        let cell = [
            (diss / m) as f32,
            rho.powf(gamma - 1.0),
            per_energy as f32,
            if self.work.is_some() { u2 } else { 0.0 },
        ];
        (cell, rate)
    }
}
