//! Diagnostics of the state: energies, momentum, angular momentum, density peak,
//! Lagrangian radii and the m = 2 Fourier amplitude.
//!
//! Every sum is accumulated in f64 over fixed chunks of particles and the chunk sums
//! are added in order, so the numbers do not depend on the thread count.

use rayon::prelude::*;

use super::particles::Particles;
use super::{Simulation, kernel, nested};

/// Particles per reduction chunk (fixed: results must not depend on the thread count).
pub(crate) const CHUNK: usize = 16384;

/// Header of the diagnostics CSV (the column names are part of the interface).
pub const CSV_HEADER: &str = "step,time,dt,kinetic,potential,thermal,total_energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,max_density,r10,r50,r90,a2";

/// Header of the diagnostics CSV with isolated boundaries: one more column, the number
/// of particles off the grid.
pub const CSV_HEADER_ISOLATED: &str = "step,time,dt,kinetic,potential,thermal,total_energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,max_density,r10,r50,r90,a2,off_grid";
/// [`CSV_HEADER_ISOLATED`] with coarse levels: also the number of particles off every
/// level.
pub const CSV_HEADER_NESTED: &str = "step,time,dt,kinetic,potential,thermal,total_energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,max_density,r10,r50,r90,a2,off_grid,off_levels";

/// One row of diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Completed steps.
    pub step: u64,
    /// Simulation time.
    pub time: f64,
    /// The last time step.
    pub dt: f64,
    /// Kinetic energy, 1/2 sum m v^2.
    pub kinetic: f64,
    /// Potential energy, 1/2 sum m Phi(x_p) (Phi interpolated with the kernel).
    pub potential: f64,
    /// Thermal (internal) energy, sum over cells of M_cell e(rho_cell): isothermal
    /// e = c^2 ln rho, adiabatic e = p / ((gamma - 1) rho); zero for the kinetic model.
    pub thermal: f64,
    /// kinetic + potential + thermal.
    pub total_energy: f64,
    /// Total momentum sum m v.
    pub momentum: [f64; 3],
    /// sum m |v|, the scale against which momentum round-off is judged.
    pub momentum_scale: f64,
    /// L_z about the centre of mass.
    pub angular_momentum_z: f64,
    /// Largest cell density.
    pub max_density: f64,
    /// Radii about the centre of mass enclosing 10%, 50%, 90% of the mass.
    pub r10: f64,
    /// See `r10`.
    pub r50: f64,
    /// See `r10`.
    pub r90: f64,
    /// m = 2 amplitude |sum m e^{2 i phi}| / sum m in the x-y plane, over particles
    /// within r90 of the centre of mass.
    pub a2: f64,
    /// Isolated boundaries: particles off the grid (not deposited, no grid force,
    /// moving ballistically; still in every sum above). Always 0 when periodic.
    pub off_grid: u64,
    /// Coarse levels (`simulation.levels`): particles off every level, which feel the
    /// outermost level's monopole and quadrupole.
    pub off_levels: u64,
}

impl Diagnostics {
    /// The CSV row matching [`CSV_HEADER_NESTED`].
    pub fn csv_row_nested(&self) -> String {
        format!("{},{}", self.csv_row_isolated(), self.off_levels)
    }

    /// The CSV row matching [`CSV_HEADER_ISOLATED`].
    pub fn csv_row_isolated(&self) -> String {
        format!("{},{}", self.csv_row(), self.off_grid)
    }

    /// The CSV row matching [`CSV_HEADER`].
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:.9e},{:.6e},{:.9e},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e},{:.6e},{:.9e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            self.step,
            self.time,
            self.dt,
            self.kinetic,
            self.potential,
            self.thermal,
            self.total_energy,
            self.momentum[0],
            self.momentum[1],
            self.momentum[2],
            self.angular_momentum_z,
            self.max_density,
            self.r10,
            self.r50,
            self.r90,
            self.a2
        )
    }
}

fn chunked<const K: usize>(
    n: usize,
    f: impl Fn(std::ops::Range<usize>) -> [f64; K] + Sync,
) -> [f64; K] {
    let parts: Vec<[f64; K]> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| f(c * CHUNK..((c + 1) * CHUNK).min(n)))
        .collect();
    let mut total = [0.0; K];
    for p in parts {
        for (t, v) in total.iter_mut().zip(p) {
            *t += v;
        }
    }
    total
}

/// Fills the position-only parts of `d` (r10, r50, r90, A2) and returns the centre of
/// mass. The centre of mass is the plain mean position (the cloud does not straddle the
/// box boundary in the problems here).
pub(crate) fn fill_position_diagnostics(
    p: &Particles,
    d: &mut Diagnostics,
    radii2: &mut Vec<f32>,
) -> [f64; 3] {
    let n = p.len();
    let s = chunked::<3>(n, |r| {
        let mut a = [0.0f64; 3];
        for i in r {
            a[0] += p.x[i] as f64;
            a[1] += p.y[i] as f64;
            a[2] += p.z[i] as f64;
        }
        a
    });
    let nn = n.max(1) as f64;
    let com = [s[0] / nn, s[1] / nn, s[2] / nn];

    radii2.clear();
    radii2.par_extend((0..n).into_par_iter().map(|i| {
        let dx = p.x[i] as f64 - com[0];
        let dy = p.y[i] as f64 - com[1];
        let dz = p.z[i] as f64 - com[2];
        (dx * dx + dy * dy + dz * dz) as f32
    }));
    if n == 0 {
        return com;
    }
    let rank = |f: f64| (((f * n as f64).ceil() as usize).max(1) - 1).min(n - 1);
    let (k10, k50, k90) = (rank(0.1), rank(0.5), rank(0.9));
    let cmp = |a: &f32, b: &f32| a.total_cmp(b);
    let (left, mid, right) = radii2.select_nth_unstable_by(k50, cmp);
    let r50 = *mid;
    let r10 = if k10 < k50 {
        *left.select_nth_unstable_by(k10, cmp).1
    } else {
        r50
    };
    let r90 = if k90 > k50 {
        *right.select_nth_unstable_by(k90 - k50 - 1, cmp).1
    } else {
        r50
    };
    d.r10 = (r10 as f64).sqrt();
    d.r50 = (r50 as f64).sqrt();
    d.r90 = (r90 as f64).sqrt();

    let limit = r90;
    let a = chunked::<3>(n, |r| {
        let mut s = [0.0f64; 3];
        for i in r {
            let dx = p.x[i] as f64 - com[0];
            let dy = p.y[i] as f64 - com[1];
            let dz = p.z[i] as f64 - com[2];
            if ((dx * dx + dy * dy + dz * dz) as f32) > limit {
                continue;
            }
            s[2] += 1.0;
            let rho2 = dx * dx + dy * dy;
            if rho2 > 0.0 {
                s[0] += (dx * dx - dy * dy) / rho2;
                s[1] += 2.0 * dx * dy / rho2;
            }
        }
        s
    });
    d.a2 = if a[2] > 0.0 {
        (a[0] * a[0] + a[1] * a[1]).sqrt() / a[2]
    } else {
        0.0
    };
    com
}

impl Simulation {
    /// Diagnostics of the current state. Velocities are synchronized on the fly
    /// (v = v_half + a dt/2 with the current forces); the stored state is not changed.
    pub fn diagnostics(&mut self) -> Diagnostics {
        self.diagnostics_synchronized(0.5 * self.last_time_step as f32)
    }

    /// Diagnostics with the velocities taken as `v + half_kick a` (the current forces).
    pub(super) fn diagnostics_synchronized(&mut self, half_kick: f32) -> Diagnostics {
        let mut d = Diagnostics {
            step: self.step,
            time: self.time,
            dt: self.last_time_step,
            ..Default::default()
        };
        let com = fill_position_diagnostics(&self.particles, &mut d, &mut self.radii2);
        let shape = self.shape;
        let kernel = self.kernel;
        let isolated = self.isolated;
        let field = &self.field;
        let half = half_kick;
        let p = &self.particles;
        let levels = self.nested.as_ref();
        let parts: Vec<[f64; 7]> = (0..p.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(p.len());
                let pos = [&p.x[r.clone()], &p.y[r.clone()], &p.z[r.clone()]];
                let (vx, vy, vz) = (&p.vx[r.clone()], &p.vy[r.clone()], &p.vz[r.clone()]);
                let mut s = [0.0f64; 7];
                kernel::for_each_interpolated(&shape, kernel, isolated, field, pos, |i, f| {
                    let f = if levels.is_some() {
                        let outer = levels
                            .map_or([0.0; 4], |n| n.field_at([pos[0][i], pos[1][i], pos[2][i]]));
                        std::array::from_fn(|q| f[q] + outer[q])
                    } else {
                        f
                    };
                    let ux = (vx[i] + half * f[0]) as f64;
                    let uy = (vy[i] + half * f[1]) as f64;
                    let uz = (vz[i] + half * f[2]) as f64;
                    let u2 = ux * ux + uy * uy + uz * uz;
                    s[0] += u2;
                    s[1] += ux;
                    s[2] += uy;
                    s[3] += uz;
                    s[4] += u2.sqrt();
                    s[5] += (pos[0][i] as f64 - com[0]) * uy - (pos[1][i] as f64 - com[1]) * ux;
                    s[6] += f[3] as f64;
                });
                s
            })
            .collect();
        let mut s = [0.0f64; 7];
        for q in parts {
            for (a, b) in s.iter_mut().zip(q) {
                *a += b;
            }
        }
        let m = p.particle_mass as f64;
        d.kinetic = 0.5 * m * s[0];
        d.momentum = [m * s[1], m * s[2], m * s[3]];
        d.momentum_scale = m * s[4];
        d.angular_momentum_z = m * s[5];
        d.potential = 0.5 * m * s[6];
        // Ideal gas: the half kick that synchronizes the velocities turns kinetic energy
        // into heat (the next step gives it to the particles): count it here too.
        d.thermal = self.stats.thermal + self.half_kick_heat(half);
        d.total_energy = d.kinetic + d.potential + d.thermal;
        if self.isolated {
            let shape = self.shape;
            let p = &self.particles;
            d.off_grid = (0..p.len())
                .into_par_iter()
                .filter(|&i| !kernel::on_grid(&shape, p.x[i], p.y[i], p.z[i]))
                .count() as u64;
            if let Some(n) = &self.nested {
                d.off_levels = (0..p.len())
                    .into_par_iter()
                    .filter(|&i| n.home([p.x[i], p.y[i], p.z[i]]) == nested::Home::Beyond)
                    .count() as u64;
            }
        }
        d.max_density = if self.stats.max_density.is_nan() {
            self.density
                .par_chunks(CHUNK)
                .map(|c| c.iter().fold(0.0f32, |m, &v| m.max(v)))
                .reduce(|| 0.0, f32::max) as f64
        } else {
            self.stats.max_density
        };
        d
    }
}
