//! Time integration: the Courant step, the fused interpolate-kick-drift-wrap pass of
//! the leapfrog, the sort by cell, and the step loop ([`Simulation::step`],
//! [`Simulation::advance_past`]). The run only ever takes its own Courant steps: no
//! output time shortens a step (outputs are predicted, `output.rs`). The Courant rule,
//! the leapfrog's kick and one particle's kick and drift are free functions of their
//! inputs, so that the unit test drives them with an exact force (a Kepler orbit).

use std::time::Instant;

use rayon::prelude::*;

use super::config::SimulationConfig;
use super::diagnostics::CHUNK;
use super::grid::GridShape;
use super::initial::wrap_position;
use super::kernel::block;
use super::particles::CellSorter;
use super::{KernelKind, PhaseTimes, SimError, Simulation, StepInfo, kernel};

/// The deposit's view of the particle order: the slab ranges of the last sort with the
/// slabs crossed since (`Simulation::drift_slabs`), or none before the first sort. A
/// function of the two fields, not a `&self` method, so that its callers can still
/// borrow the grids mutably while it lives.
pub(super) fn deposit_grouping(sorter: &CellSorter, drift_since_sort: f64) -> kernel::Grouping<'_> {
    if drift_since_sort.is_finite() {
        kernel::Grouping::Sorted {
            slab_starts: sorter.slab_starts(),
            drift_slabs: drift_since_sort.ceil() as usize,
        }
    } else {
        kernel::Grouping::Unsorted
    }
}

/// The Courant rule of the run's parameters `s` on cells of side `cell_size`:
/// `cfl h / signal_speed` (the signal speed max|u| + c), limited by
/// `cfl sqrt(h / max_accel)` and by `max_time_step` where that is set. Where nothing
/// moves and nothing pushes any step is exact: the step is then one cell per unit
/// velocity, `cfl h`.
pub(super) fn courant_rule(
    s: &SimulationConfig,
    cell_size: f64,
    signal_speed: f64,
    max_accel: f64,
) -> f64 {
    let h = cell_size;
    let mut dt = f64::INFINITY;
    if signal_speed > 0.0 {
        dt = s.cfl * h / signal_speed;
    }
    if max_accel > 0.0 {
        dt = dt.min(s.cfl * (h / max_accel).sqrt());
    }
    if s.max_time_step > 0.0 {
        dt = dt.min(s.max_time_step);
    }
    if !dt.is_finite() {
        dt = s.cfl * h;
    }
    dt
}

/// The leapfrog's kick before a step of `dt` that follows one of `last_time_step`: half
/// of each, so that the velocities stay half a step ahead of the positions. The first
/// step (after none) kicks by `dt / 2`, from the initial velocities to the half step.
pub(super) fn leapfrog_kick(last_time_step: f64, dt: f64) -> f64 {
    0.5 * (last_time_step + dt)
}

/// One particle's kick and drift: `u = v + kick a`, then `x + drift u`, wrapped into the
/// box of sides `l` unless `ISOLATED`. Returns the new position and velocity `u`. The
/// eight-lane twin is `block::kick_drift_block` (the same operations in the same order).
#[inline(always)]
pub(super) fn kick_drift_one<const ISOLATED: bool>(
    x: [f32; 3],
    v: [f32; 3],
    a: [f32; 3],
    kick: f32,
    drift: f32,
    l: [f32; 3],
) -> ([f32; 3], [f32; 3]) {
    let u = [v[0] + kick * a[0], v[1] + kick * a[1], v[2] + kick * a[2]];
    let moved = [
        x[0] + drift * u[0],
        x[1] + drift * u[1],
        x[2] + drift * u[2],
    ];
    if ISOLATED {
        (moved, u)
    } else {
        let wrapped = [
            wrap_position(moved[0], l[0]),
            wrap_position(moved[1], l[1]),
            wrap_position(moved[2], l[2]),
        ];
        (wrapped, u)
    }
}

impl Simulation {
    /// The time step the next step will take: [`courant_rule`] on the last kick's
    /// max |u| (plus the max sound speed) and max |a|.
    pub fn courant_time_step(&self) -> f64 {
        courant_rule(
            &self.preset.simulation,
            self.shape.cell_size as f64,
            self.stats.max_speed + self.stats.max_sound_speed,
            self.stats.max_accel,
        )
    }

    /// Advances by one Courant step. This is the only way the state moves: outputs at
    /// times between steps are predicted from it ([`Simulation::predict`]), so what is
    /// written out never changes the step sequence.
    pub fn step(&mut self) -> Result<StepInfo, SimError> {
        let start = Instant::now();
        let dt = self.courant_time_step();
        if dt <= 0.0 || !dt.is_finite() {
            return Err(SimError::TimeStep {
                time_step: dt,
                time: self.time,
                reason: "the Courant step is not a positive finite number".into(),
            });
        }
        self.times = PhaseTimes::default();

        let t = Instant::now();
        let kick = leapfrog_kick(self.last_time_step, dt);
        if let Some(super::Eos::Ideal { gamma }) = self.eos {
            // The flux's dissipation over the same kick, at the same positions.
            self.heat_particles(kick as f32, gamma);
        }
        let outer_accel = self.kick_outer(kick as f32);
        self.kick_drift(kick as f32, dt as f32)
            .map_err(|q| self.non_finite(q))?;
        if !outer_accel.is_finite() {
            return Err(self.non_finite("particle acceleration off the grid"));
        }
        self.stats.max_accel = self.stats.max_accel.max(outer_accel);
        self.times.kick_drift = t.elapsed();

        self.drift_since_sort += self.stats.max_speed * dt / self.shape.cell_size as f64;
        let every = self.preset.simulation.sort_every as u64;
        let scheduled = every > 0 && (self.step + 1).is_multiple_of(every);
        if scheduled || self.grouping_is_stale() {
            let t = Instant::now();
            self.sort();
            self.times.sort = t.elapsed();
        }

        self.compute_forces().map_err(|q| self.non_finite(q))?;

        self.step += 1;
        self.time += dt;
        self.last_time_step = dt;
        self.times.total = start.elapsed();
        Ok(StepInfo {
            time_step: dt,
            time: self.time,
        })
    }

    /// Steps while the time is before `time`: afterwards the run has reached or passed
    /// it (by less than one step), and [`Simulation::predict`] gives the state at
    /// `time` exactly. A no-op when `time` is not in the future.
    pub fn advance_past(&mut self, time: f64) -> Result<(), SimError> {
        while self.time < time {
            self.step()?;
        }
        Ok(())
    }

    /// With coarse levels: the kick of the particles off the grid, from their level's
    /// field (the fused pass then gives them no grid force and drifts them with the
    /// kicked velocity, as it does every other particle). Returns their max |a|
    /// measured in the fine grid's cells (`NestedLevels::kick_at`; 0 without levels;
    /// NaN if one is not finite).
    fn kick_outer(&mut self, kick: f32) -> f64 {
        let Some(nested) = self.nested.as_ref() else {
            return 0.0;
        };
        let outside = nested.outside();
        let p = &mut self.particles;
        let (x, y, z) = (&p.x, &p.y, &p.z);
        // In place, per run of CHUNK particles: `outside` is in ascending order, so each
        // run's share of it is one slice, and each particle's velocity is written once.
        let a2 =
            p.vx.par_chunks_mut(CHUNK)
                .zip(p.vy.par_chunks_mut(CHUNK))
                .zip(p.vz.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((vx, vy), vz))| {
                    let start = c * CHUNK;
                    let from = outside.partition_point(|&i| (i as usize) < start);
                    let to = outside.partition_point(|&i| (i as usize) < start + vx.len());
                    let mut a2 = 0.0f32;
                    for (n, &i) in outside.iter().enumerate().take(to).skip(from) {
                        let i = i as usize;
                        let (f, q) = nested.kick_of(n, [x[i], y[i], z[i]]);
                        let j = i - start;
                        vx[j] += kick * f[0];
                        vy[j] += kick * f[1];
                        vz[j] += kick * f[2];
                        a2 = if q.is_finite() && !a2.is_nan() {
                            a2.max(q)
                        } else {
                            f32::NAN
                        };
                    }
                    a2
                })
                .reduce(
                    || 0.0f32,
                    |a, b| {
                        if a.is_nan() || b.is_nan() {
                            f32::NAN
                        } else {
                            a.max(b)
                        }
                    },
                );
        (a2 as f64).sqrt()
    }

    /// max |v| and max |a| (forces interpolated from the current field).
    pub(super) fn scan_speeds(&self) -> (f64, f64) {
        let p = &self.particles;
        let (shape, kernel, field) = (self.shape, self.kernel, &self.field);
        let isolated = self.isolated;
        let parts: Vec<(f32, f32, bool)> = (0..p.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(p.len());
                let pos = [&p.x[r.clone()], &p.y[r.clone()], &p.z[r.clone()]];
                let (vx, vy, vz) = (&p.vx[r.clone()], &p.vy[r.clone()], &p.vz[r.clone()]);
                let (mut v2, mut a2, mut finite) = (0.0f32, 0.0f32, true);
                kernel::for_each_interpolated(&shape, kernel, isolated, field, pos, |i, f| {
                    let pv = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
                    let pa = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
                    finite &= (pv + pa).is_finite();
                    v2 = v2.max(pv);
                    a2 = a2.max(pa);
                });
                (v2, a2, finite)
            })
            .collect();
        let (v2, a2, finite) = parts
            .iter()
            .fold((0.0f32, 0.0f32, true), |(v, a, ok), &(pv, pa, pok)| {
                (v.max(pv), a.max(pa), ok && pok)
            });
        if !finite {
            return (f64::NAN, f64::NAN);
        }
        let outer = self.nested.as_ref().map_or(0.0, |nested| {
            nested
                .outside()
                .par_iter()
                .map(|&i| {
                    let i = i as usize;
                    nested.kick_at([p.x[i], p.y[i], p.z[i]]).1
                })
                .reduce(|| 0.0f32, f32::max)
        });
        (v2.sqrt() as f64, a2.max(outer).sqrt() as f64)
    }

    /// Sorts the particles by cell.
    pub(super) fn sort(&mut self) {
        self.sorter.sort(&self.shape, &mut self.particles);
        self.drift_since_sort = 0.0;
    }

    /// Slabs any particle may have crossed since the last sort.
    pub(super) fn drift_slabs(&self) -> usize {
        if self.drift_since_sort.is_finite() {
            self.drift_since_sort.ceil() as usize
        } else {
            usize::MAX
        }
    }

    /// True when the sort is too old for the deposit to use its slab ranges (the
    /// deposit then falls back to building index lists, which is slower than a sort).
    fn grouping_is_stale(&self) -> bool {
        let nx = self.shape.cells[0];
        kernel::sorted_group_slabs(nx, 0).is_some()
            && kernel::sorted_group_slabs(nx, self.drift_slabs()).is_none()
    }

    /// One fused pass: interpolate a(x), v += a kick, x += v drift, wrap; collects
    /// max |v| and max |a| for the next Courant step.
    fn kick_drift(&mut self, kick: f32, drift: f32) -> Result<(), &'static str> {
        let [lx, ly, lz] = self.shape.box_lengths();
        let shape = self.shape;
        let kernel = self.kernel;
        let isolated = self.isolated;
        let field = &self.field;
        let p = &mut self.particles;
        let parts: Vec<(f32, f32, bool)> =
            p.x.par_chunks_mut(CHUNK)
                .zip(p.y.par_chunks_mut(CHUNK))
                .zip(p.z.par_chunks_mut(CHUNK))
                .zip(p.vx.par_chunks_mut(CHUNK))
                .zip(p.vy.par_chunks_mut(CHUNK))
                .zip(p.vz.par_chunks_mut(CHUNK))
                .map(|(((((x, y), z), vx), vy), vz)| {
                    let chunk = KickDriftChunk {
                        x,
                        y,
                        z,
                        vx,
                        vy,
                        vz,
                    };
                    let l = [lx, ly, lz];
                    let (f, k, d) = (field, kick, drift);
                    match (kernel, isolated) {
                        (KernelKind::Ngp, false) => chunk.run::<1, false>(&shape, f, k, d, l),
                        (KernelKind::Cic, false) => chunk.run::<2, false>(&shape, f, k, d, l),
                        (KernelKind::Tsc, false) => chunk.run::<3, false>(&shape, f, k, d, l),
                        (KernelKind::Ngp, true) => chunk.run::<1, true>(&shape, f, k, d, l),
                        (KernelKind::Cic, true) => chunk.run::<2, true>(&shape, f, k, d, l),
                        (KernelKind::Tsc, true) => chunk.run::<3, true>(&shape, f, k, d, l),
                    }
                })
                .collect();
        let mut finite = true;
        let (mut v2, mut a2) = (0.0f32, 0.0f32);
        for &(pv, pa, ok) in &parts {
            v2 = v2.max(pv);
            a2 = a2.max(pa);
            finite &= ok;
        }
        if !finite {
            return Err("particle velocity or acceleration");
        }
        self.stats.max_speed = v2.sqrt() as f64;
        self.stats.max_accel = a2.sqrt() as f64;
        Ok(())
    }
}

/// One chunk of particles for the fused interpolate-kick-drift pass.
struct KickDriftChunk<'a> {
    x: &'a mut [f32],
    y: &'a mut [f32],
    z: &'a mut [f32],
    vx: &'a mut [f32],
    vy: &'a mut [f32],
    vz: &'a mut [f32],
}

impl KickDriftChunk<'_> {
    /// Returns (max v^2, max a^2, all finite), monomorphised on the kernel width and the
    /// boundary (isolated: no wrap, no grid force off the grid).
    #[inline(never)]
    fn run<const W: usize, const ISOLATED: bool>(
        mut self,
        shape: &GridShape,
        field: &[[f32; 4]],
        kick: f32,
        drift: f32,
        l: [f32; 3],
    ) -> (f32, f32, bool) {
        let (mut v2max, mut a2max) = (0.0f32, 0.0f32);
        let mut finite = true;
        let n = self.x.len();
        let distance = kernel::prefetch_ahead();
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if let (true, 0, Some(grid)) = (
            block::enabled() && field.len() == shape.len(),
            distance,
            block::BlockGrid::new(shape, ISOLATED),
        ) {
            let k = block::KickDrift {
                kick,
                drift,
                lengths: l,
                isolated: ISOLATED,
            };
            // SAFETY: `block::enabled()` (checked above) only where the CPU has AVX2,
            // and the field has the grid's cells (checked above).
            let max = unsafe { self.run_blocks::<W, ISOLATED>(shape, &grid, field, &k) };
            (v2max, a2max, finite) = max.get();
            done = n / block::LANES * block::LANES;
        }
        for i in done..n {
            let ahead = i + distance;
            if distance > 0 && ahead < n {
                let at = [self.x[ahead], self.y[ahead], self.z[ahead]];
                kernel::prefetch_stencil::<W, _>(shape, field.as_ptr(), field.len(), at);
            }
            let (px, py, pz) = (self.x[i], self.y[i], self.z[i]);
            let f = if ISOLATED && !kernel::on_grid(shape, px, py, pz) {
                [0.0; 4]
            } else {
                kernel::interpolate_w::<W>(shape, field, px, py, pz)
            };
            let v = [self.vx[i], self.vy[i], self.vz[i]];
            let a = [f[0], f[1], f[2]];
            let (moved, [ux, uy, uz]) =
                kick_drift_one::<ISOLATED>([px, py, pz], v, a, kick, drift, l);
            [self.vx[i], self.vy[i], self.vz[i]] = [ux, uy, uz];
            [self.x[i], self.y[i], self.z[i]] = moved;
            let v2 = ux * ux + uy * uy + uz * uz;
            let a2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
            finite &= (v2 + a2).is_finite();
            v2max = v2max.max(v2);
            a2max = a2max.max(a2);
        }
        (v2max, a2max, finite)
    }

    /// [`KickDriftChunk::run`] on the whole blocks of eight particles (`kernel::block`):
    /// the same bits; returns the blocks' maxima (the caller does the remaining
    /// particles).
    ///
    /// # Safety
    /// The CPU must have AVX2, and `field` the `shape`'s cells.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_blocks<const W: usize, const ISOLATED: bool>(
        &mut self,
        shape: &GridShape,
        grid: &block::BlockGrid,
        field: &[[f32; 4]],
        k: &block::KickDrift,
    ) -> block::Maxima {
        use block::LANES;
        let strides = grid.strides();
        let mut st = block::BlockStencil::default();
        let mut max = block::Maxima::default();
        let mut f = [[0.0f32; 4]; LANES];
        let whole = self.x.len() / LANES * LANES;
        fn lanes(a: &mut [f32], i: usize) -> &mut [f32; LANES] {
            (&mut a[i..i + LANES]).try_into().expect("a whole block")
        }
        let ahead = block::stream_ahead();
        for i in (0..whole).step_by(LANES) {
            if ahead > 0 && i + ahead < whole {
                for a in [
                    &*self.x, &*self.y, &*self.z, &*self.vx, &*self.vy, &*self.vz,
                ] {
                    block::prefetch_line(a, i + ahead);
                }
            }
            let (x, y, z) = (lanes(self.x, i), lanes(self.y, i), lanes(self.z, i));
            // SAFETY: AVX2 (this function's contract).
            unsafe { block::stencils::<W>(grid, [&*x, &*y, &*z], &mut st) };
            for lane in 0..LANES {
                f[lane] = if st.fast & (1 << lane) != 0 {
                    // SAFETY: a fast lane; the field has the grid's cells.
                    unsafe { block::interpolate_fast::<W>(&st, lane, strides, field) }
                } else {
                    let (px, py, pz) = (x[lane], y[lane], z[lane]);
                    if ISOLATED && !kernel::on_grid(shape, px, py, pz) {
                        [0.0; 4]
                    } else {
                        kernel::interpolate_w::<W>(shape, field, px, py, pz)
                    }
                };
            }
            let (vx, vy, vz) = (lanes(self.vx, i), lanes(self.vy, i), lanes(self.vz, i));
            // SAFETY: AVX2.
            unsafe { block::kick_drift_block(k, [x, y, z], [vx, vy, vz], &f, &mut max) };
        }
        max
    }
}

#[cfg(test)]
mod tests {
    use super::{courant_rule, kick_drift_one, leapfrog_kick};
    use crate::sim::config::SimulationConfig;

    /// Eccentricity of the test orbit: its speed and acceleration change by 3x and 9x
    /// between pericentre and apocentre, so the Courant step changes along it.
    const ECCENTRICITY: f64 = 0.5;
    /// The "cell size" of the Courant rule on this orbit (semi-major axis 1): at 0.8, its
    /// acceleration limit sets 27-29 % of the steps (around the pericentre and the
    /// apocentre, where v^2 / |a| = 0.75 < h), its speed limit the others.
    const CELL: f64 = 0.8;

    /// The Kepler orbit of GM = 1, semi-major axis 1 and [`ECCENTRICITY`], at pericentre
    /// on the x axis at t = 0 and moving along +y (period 2 pi): the exact position at
    /// `t`, from Kepler's equation M = E - e sin E solved by Newton's method.
    fn kepler_position(t: f64) -> [f64; 3] {
        let e = ECCENTRICITY;
        let mean = t.rem_euclid(std::f64::consts::TAU);
        let mut ecc = mean;
        for _ in 0..50 {
            ecc -= (ecc - e * ecc.sin() - mean) / (1.0 - e * ecc.cos());
        }
        [ecc.cos() - e, (1.0 - e * e).sqrt() * ecc.sin(), 0.0]
    }

    /// The point mass's acceleration -x / |x|^3 (GM = 1), in f64 and rounded to f32 as
    /// the field the fused pass interpolates.
    fn point_mass(x: [f32; 3]) -> [f32; 3] {
        let x = x.map(f64::from);
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        x.map(|c| (-c / (r * r * r)) as f32)
    }

    fn norm(v: [f32; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() as f64
    }

    /// The orbit integrated to `t_end` as `Simulation::step` moves a particle: each step
    /// the Courant rule at Courant number `cfl` on the last kick's |u| and |a| (at the
    /// start, the initial ones), the leapfrog's kick, then the fused pass's kick and
    /// drift in f32 with the force at the current position. Returns the distance from
    /// the exact orbit at the first step at or past `t_end` (exact at that step's time),
    /// and the steps taken.
    fn kepler_error(cfl: f64, t_end: f64) -> (f64, u32) {
        let s = SimulationConfig {
            cfl,
            ..SimulationConfig::default()
        };
        let e = ECCENTRICITY;
        let mut x = [(1.0 - e) as f32, 0.0, 0.0];
        let mut v = [0.0, ((1.0 + e) / (1.0 - e)).sqrt() as f32, 0.0];
        let (mut speed, mut accel) = (norm(v), norm(point_mass(x)));
        let (mut t, mut last, mut steps) = (0.0f64, 0.0f64, 0u32);
        while t < t_end {
            let dt = courant_rule(&s, CELL, speed, accel);
            let kick = leapfrog_kick(last, dt);
            let a = point_mass(x);
            (x, v) = kick_drift_one::<true>(x, v, a, kick as f32, dt as f32, [0.0; 3]);
            (speed, accel) = (norm(v), norm(a));
            t += dt;
            last = dt;
            steps += 1;
        }
        let exact = kepler_position(t);
        let error = (0..3)
            .map(|d| (f64::from(x[d]) - exact[d]).powi(2))
            .sum::<f64>()
            .sqrt();
        (error, steps)
    }

    /// The leapfrog with the run's own step rule is second order against an exact
    /// answer: the simulation's PM force has a spatial error that does not shrink with
    /// the step (tests/cpu/conservation.rs measures the time error there against a
    /// numerical reference), a point mass's force has none.
    #[test]
    fn halving_the_courant_number_divides_the_error_on_a_kepler_orbit_by_four() {
        // To t = 8, past one turn (2 pi): after exactly one turn a wrong start's error
        // vanishes to first order (a radial kick at pericentre leaves the period
        // unchanged), so the test ends elsewhere.
        let t_end = 8.0;
        let runs: Vec<(f64, u32)> = [0.125, 0.0625, 0.03125]
            .iter()
            .map(|&cfl| kepler_error(cfl, t_end))
            .collect();
        let ratios = [runs[0].0 / runs[1].0, runs[1].0 / runs[2].0];
        println!("Kepler orbit to t = {t_end}, cfl 1/8, 1/16, 1/32: (error, steps) {runs:?}");
        println!("error ratios {ratios:?}");
        // Measured: errors 8.2e-2, 2.07e-2, 5.27e-3 (80, 160, 319 steps), ratios 3.95 and
        // 3.93; the terms beyond second order and the last step's overshoot past t_end
        // (less than one step) keep them a few percent off 4. 4 +- 0.6 fails a
        // first-order kick, measured: a full first kick (dt instead of dt / 2) 1.26 and
        // 1.53; a kick of the coming step alone (dt instead of the mean of the two
        // steps) 1.80 and 1.87; of the last step alone 2.16 and 2.04.
        for r in ratios {
            assert!(
                (r - 4.0).abs() < 0.6,
                "error ratios {ratios:?} ((error, steps) {runs:?})"
            );
        }
    }
}
