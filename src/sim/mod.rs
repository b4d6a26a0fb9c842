//! The simulation core: the particle-mesh method of Kulikov & Protasov (2019).
//!
//! This module is a headless library: it depends on no window, GPU or UI crate.
//! Everything an application needs is [`Preset`] (what to simulate) and
//! [`Simulation`] (the running state). One step is the paper's algorithm (steps 4-14)
//! as a kick-drift-kick leapfrog whose two half kicks between drifts are merged into one
//! pass over the particles (the paper's eqs. 7-8 with variable steps):
//!
//! ```text
//! choose dt_n -> interpolate a(x_n) + kick (dt_{n-1} + dt_n)/2 + drift dt_n + wrap
//!   -> (sort by cell) -> deposit rho (and u) at x_{n+1} -> FFT -> Green -> inverse FFT
//!   -> gradient (+ pressure flux)
//! ```
//!
//! Between steps the positions are at the current time and the velocities half a step
//! earlier (`t - dt_{n-1}/2`); [`Simulation::diagnostics`] completes the last half kick
//! on the fly, so energies and momenta are those of the synchronized state.
//!
//! `docs/method.md` maps every part to the paper's equations and states the choices the
//! paper leaves open.

pub mod config;
pub mod diagnostics;
pub mod error;
pub mod field;
pub mod grid;
pub mod initial;
pub mod kernel;
pub mod particles;
pub mod poisson;

use std::time::{Duration, Instant};

use rayon::prelude::*;

pub use config::{KernelKind, Model, Preset};
pub use diagnostics::{CSV_HEADER, CSV_HEADER_ISOLATED, Diagnostics};
pub use error::{ConfigError, SimError};
pub use field::Eos;
pub use grid::GridShape;
pub use particles::Particles;
pub use poisson::{IsolatedFftSolver, PeriodicFftSolver, PoissonSolver};

use diagnostics::CHUNK;
use initial::{G, wrap_position};
use kernel::Depositor;
use particles::CellSorter;

/// Wall time of each phase of the last step.
#[derive(Clone, Copy, Debug, Default)]
pub struct PhaseTimes {
    /// Counting sort by cell (zero on steps that do not sort).
    pub sort: Duration,
    /// Mass (and momentum) assignment, cell velocities and pressure.
    pub deposit: Duration,
    /// Forward FFT.
    pub fft: Duration,
    /// Green's function multiply.
    pub green: Duration,
    /// Inverse FFT.
    pub inverse_fft: Duration,
    /// Grid accelerations: central-difference gravity gradient plus, for gas, the
    /// pressure flux (one pass).
    pub field: Duration,
    /// Force interpolation, kick, drift and wrap (one fused pass over the particles).
    pub kick_drift: Duration,
    /// The whole step.
    pub total: Duration,
}

/// The state of a run between two steps, beyond what the preset says: with the preset,
/// [`Simulation::restore`] continues the run bit-identically. Velocities are the
/// leapfrog half-step velocities; the particle order is part of the state (it fixes the
/// order of the sums in the deposit).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The particles, in their current order.
    pub particles: Particles,
    /// Simulation time.
    pub time: f64,
    /// Completed steps.
    pub step: u64,
    /// The last time step (the next kick is `(last + next) / 2`).
    pub last_time_step: f64,
    /// Cells drifted since the last sort (infinite: never sorted).
    pub drift_since_sort: f64,
    /// First particle of each x-slab at the last sort (`nx + 1` entries).
    pub slab_starts: Vec<usize>,
    /// max |v| of the half-step velocities (for the next Courant step).
    pub max_speed: f64,
    /// max |a| of the last force interpolation (for the next Courant step).
    pub max_accel: f64,
}

/// What one step did.
#[derive(Clone, Copy, Debug)]
pub struct StepInfo {
    /// The time step taken.
    pub time_step: f64,
    /// Time after the step.
    pub time: f64,
}

/// Reductions from the last force evaluation and particle pass.
#[derive(Clone, Copy, Debug, Default)]
struct ForceStats {
    /// max |v| of the current (half-step) velocities.
    max_speed: f64,
    /// max |a| from the last interpolation (the previous step's forces).
    max_accel: f64,
    max_density: f64,
    max_sound_speed: f64,
    thermal: f64,
}

/// A running simulation.
pub struct Simulation {
    preset: Preset,
    shape: GridShape,
    kernel: KernelKind,
    /// Isolated boundaries: no wrap, particles off the grid move ballistically.
    isolated: bool,
    eos: Option<Eos>,
    particles: Particles,
    time: f64,
    step: u64,
    last_time_step: f64,
    solver: Box<dyn PoissonSolver>,
    mass_depositor: Depositor<1>,
    gas_depositor: Depositor<4>,
    gas: Vec<[f32; 4]>,
    density: Vec<f32>,
    pressure: Vec<f32>,
    potential: Vec<f32>,
    field: Vec<[f32; 4]>,
    sorter: CellSorter,
    /// Bound on the distance (in cells) any particle has moved since the last sort
    /// (infinite before the first).
    drift_since_sort: f64,
    stats: ForceStats,
    times: PhaseTimes,
    radii2: Vec<f32>,
}

impl Simulation {
    /// Builds the initial conditions of `preset` (validated again here) and computes the
    /// first forces.
    pub fn new(preset: &Preset) -> Result<Self, SimError> {
        preset.validate()?;
        let particles = initial::generate(preset)?;
        Self::from_particles(preset, particles, 0.0)
    }

    /// Starts from given particles at time `time` (positions are wrapped into the box).
    pub fn from_particles(
        preset: &Preset,
        particles: Particles,
        time: f64,
    ) -> Result<Self, SimError> {
        let mut sim = Self::build(preset, particles, time)?;
        sim.sort();
        sim.compute_forces()
            .map_err(|quantity| sim.non_finite(quantity))?;
        // The first step's Courant estimate needs max |v| and max |a| at t = 0.
        let (max_speed, max_accel) = sim.scan_speeds();
        if !(max_speed.is_finite() && max_accel.is_finite()) {
            return Err(sim.non_finite("initial velocity or acceleration"));
        }
        sim.stats.max_speed = max_speed;
        sim.stats.max_accel = max_accel;
        Ok(sim)
    }

    /// Everything needed, with the preset, to continue this run bit-identically.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            particles: self.particles.clone(),
            time: self.time,
            step: self.step,
            last_time_step: self.last_time_step,
            drift_since_sort: self.drift_since_sort,
            slab_starts: self.sorter.slab_starts().to_vec(),
            max_speed: self.stats.max_speed,
            max_accel: self.stats.max_accel,
        }
    }

    /// Continues a run from a [`Checkpoint`] taken with the same preset: the following
    /// steps are bit-identical to those of the uninterrupted run.
    pub fn restore(preset: &Preset, checkpoint: Checkpoint) -> Result<Self, SimError> {
        let nx = preset.grid_cells()[0];
        let n = checkpoint.particles.len();
        let bad = |why: String| {
            SimError::Config(ConfigError::Schema {
                source_name: preset.source_name.clone(),
                message: format!("checkpoint does not match the preset: {why}"),
            })
        };
        if checkpoint.particles.id.len() != n
            || [
                &checkpoint.particles.y,
                &checkpoint.particles.z,
                &checkpoint.particles.vx,
            ]
            .iter()
            .any(|v| v.len() != n)
            || [&checkpoint.particles.vy, &checkpoint.particles.vz]
                .iter()
                .any(|v| v.len() != n)
        {
            return Err(bad("particle arrays of different lengths".into()));
        }
        let sorted = checkpoint.drift_since_sort.is_finite();
        if sorted
            && (checkpoint.slab_starts.len() != nx + 1
                || checkpoint.slab_starts.last() != Some(&n)
                || checkpoint.slab_starts.windows(2).any(|w| w[0] > w[1]))
        {
            return Err(bad(format!(
                "slab starts must be {} non-decreasing indices ending at {n}",
                nx + 1
            )));
        }
        let mut sim = Self::build(preset, checkpoint.particles, checkpoint.time)?;
        sim.step = checkpoint.step;
        sim.last_time_step = checkpoint.last_time_step;
        sim.drift_since_sort = checkpoint.drift_since_sort;
        sim.sorter.set_slab_starts(checkpoint.slab_starts);
        sim.compute_forces()
            .map_err(|quantity| sim.non_finite(quantity))?;
        sim.stats.max_speed = checkpoint.max_speed;
        sim.stats.max_accel = checkpoint.max_accel;
        Ok(sim)
    }

    /// The state without forces: validated preset, wrapped positions, allocated grids.
    fn build(preset: &Preset, mut particles: Particles, time: f64) -> Result<Self, SimError> {
        preset.validate()?;
        let cells = preset.grid_cells();
        let shape = GridShape {
            cells,
            cell_size: preset.cell_size() as f32,
        };
        let s = &preset.simulation;
        let isolated = s.boundary == config::Boundary::Isolated;
        if !isolated {
            let lengths = shape.box_lengths();
            for (axis, len) in [&mut particles.x, &mut particles.y, &mut particles.z]
                .into_iter()
                .zip(lengths)
            {
                axis.iter_mut().for_each(|v| *v = wrap_position(*v, len));
            }
        }
        let eos = match s.model {
            Model::Kinetic => None,
            Model::Isothermal => Some(Eos::Isothermal {
                temperature: s.temperature as f32,
            }),
            Model::Adiabatic => Some(Eos::Adiabatic {
                entropy: s.entropy as f32,
                gamma: s.gamma as f32,
            }),
        };
        let len = shape.len();
        let gas_len = if eos.is_some() { len } else { 0 };
        let sim = Self {
            preset: preset.clone(),
            shape,
            kernel: s.kernel,
            isolated,
            eos,
            particles,
            time,
            step: 0,
            last_time_step: 0.0,
            solver: match s.boundary {
                config::Boundary::Periodic => Box::new(PeriodicFftSolver::new(shape, s.green, G)),
                config::Boundary::Isolated => Box::new(IsolatedFftSolver::new(shape, G)),
            },
            mass_depositor: Depositor::default(),
            gas_depositor: Depositor::default(),
            gas: vec![[0.0; 4]; gas_len],
            density: vec![0.0; len],
            pressure: vec![0.0; gas_len],
            potential: vec![0.0; len],
            field: vec![[0.0; 4]; len],
            sorter: CellSorter::default(),
            drift_since_sort: f64::INFINITY,
            stats: ForceStats::default(),
            times: PhaseTimes::default(),
            radii2: Vec::new(),
        };
        Ok(sim)
    }

    fn non_finite(&self, quantity: &'static str) -> SimError {
        SimError::NonFinite {
            step: self.step + 1,
            time: self.time,
            quantity,
        }
    }

    /// The preset this simulation runs (with live changes such as the temperature).
    pub fn preset(&self) -> &Preset {
        &self.preset
    }

    /// True with isolated (vacuum) gravity boundaries.
    pub fn is_isolated(&self) -> bool {
        self.isolated
    }

    /// Grid shape and cell size.
    pub fn shape(&self) -> &GridShape {
        &self.shape
    }

    /// Current simulation time (code units).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Completed steps.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The last time step taken (0 before the first step).
    pub fn last_time_step(&self) -> f64 {
        self.last_time_step
    }

    /// The particles (structure of arrays, positions in `[0, box_size)`).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Box side lengths along x, y, z (code units).
    pub fn box_size(&self) -> [f32; 3] {
        self.shape.box_lengths()
    }

    /// The density grid of the last force evaluation (x-major).
    pub fn density_grid(&self) -> &[f32] {
        &self.density
    }

    /// The potential grid of the last force evaluation (x-major).
    pub fn potential_grid(&self) -> &[f32] {
        &self.potential
    }

    /// Timings of the phases of the last step.
    pub fn phase_times(&self) -> PhaseTimes {
        self.times
    }

    /// Changes the isothermal temperature (or adiabatic entropy) live: only the pressure
    /// force changes, from the next step on. Ignored by the kinetic model.
    pub fn set_temperature(&mut self, temperature: f64) -> Result<(), SimError> {
        let mut p = self.preset.clone();
        match &mut self.eos {
            Some(Eos::Isothermal { temperature: t }) => {
                p.simulation.temperature = temperature;
                p.validate()?;
                *t = temperature as f32;
            }
            Some(Eos::Adiabatic { entropy, .. }) => {
                p.simulation.entropy = temperature;
                p.validate()?;
                *entropy = temperature as f32;
            }
            None => return Ok(()),
        }
        self.preset = p;
        Ok(())
    }

    /// Writes, for each particle, the density of the grid cell it is in.
    pub fn particle_cell_density(&self, out: &mut Vec<f32>) {
        let p = &self.particles;
        let (shape, density) = (&self.shape, &self.density);
        out.clear();
        out.par_extend(
            (0..p.len())
                .into_par_iter()
                .map(|i| density[shape.cell_of(p.x[i], p.y[i], p.z[i])]),
        );
    }

    /// The time step the next step would take (before clipping to a target time):
    /// `cfl h / (max|u| + c)`, limited by `cfl sqrt(h / max|a|)` and `max_time_step`.
    pub fn courant_time_step(&self) -> f64 {
        let s = &self.preset.simulation;
        let h = self.shape.cell_size as f64;
        let mut dt = f64::INFINITY;
        let signal = self.stats.max_speed + self.stats.max_sound_speed;
        if signal > 0.0 {
            dt = s.cfl * h / signal;
        }
        if self.stats.max_accel > 0.0 {
            dt = dt.min(s.cfl * (h / self.stats.max_accel).sqrt());
        }
        if s.max_time_step > 0.0 {
            dt = dt.min(s.max_time_step);
        }
        if !dt.is_finite() {
            // Nothing moves and nothing pushes: any step is exact; take one cell per unit
            // velocity.
            dt = s.cfl * h;
        }
        dt
    }

    /// Advances by one step, never past `t_limit` (landing on it exactly when the
    /// Courant step would overshoot).
    pub fn step_until(&mut self, t_limit: f64) -> Result<StepInfo, SimError> {
        let start = Instant::now();
        let mut dt = self.courant_time_step();
        let remaining = t_limit - self.time;
        let lands = remaining <= dt;
        if lands {
            dt = remaining;
        }
        if dt <= 0.0 || !dt.is_finite() {
            return Err(SimError::TimeStep {
                time_step: dt,
                time: self.time,
                reason: format!("target time {t_limit} is not after the current time"),
            });
        }
        self.times = PhaseTimes::default();

        let t = Instant::now();
        let kick = 0.5 * (self.last_time_step + dt);
        self.kick_drift(kick as f32, dt as f32)
            .map_err(|q| self.non_finite(q))?;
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
        self.time = if lands { t_limit } else { self.time + dt };
        self.last_time_step = dt;
        self.times.total = start.elapsed();
        Ok(StepInfo {
            time_step: dt,
            time: self.time,
        })
    }

    /// Advances by one Courant step (no target time).
    pub fn step(&mut self) -> Result<StepInfo, SimError> {
        self.step_until(f64::INFINITY)
    }

    /// Advances with Courant steps until the time is exactly `time` (no-op if it is
    /// not in the future).
    pub fn advance_to(&mut self, time: f64) -> Result<(), SimError> {
        while self.time < time {
            self.step_until(time)?;
        }
        Ok(())
    }

    /// Diagnostics of the current state. Velocities are synchronized on the fly
    /// (v = v_half + a dt/2 with the current forces); the stored state is not changed.
    pub fn diagnostics(&mut self) -> Diagnostics {
        let mut d = Diagnostics {
            step: self.step,
            time: self.time,
            dt: self.last_time_step,
            ..Default::default()
        };
        let com = diagnostics::fill_position_diagnostics(&self.particles, &mut d, &mut self.radii2);
        let shape = self.shape;
        let kernel = self.kernel;
        let isolated = self.isolated;
        let field = &self.field;
        let half = 0.5 * self.last_time_step as f32;
        let p = &self.particles;
        let parts: Vec<[f64; 7]> = (0..p.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(p.len());
                let pos = [&p.x[r.clone()], &p.y[r.clone()], &p.z[r.clone()]];
                let (vx, vy, vz) = (&p.vx[r.clone()], &p.vy[r.clone()], &p.vz[r.clone()]);
                let mut s = [0.0f64; 7];
                kernel::for_each_interpolated(&shape, kernel, isolated, field, pos, |i, f| {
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
        d.thermal = self.stats.thermal;
        d.total_energy = d.kinetic + d.potential + d.thermal;
        if self.isolated {
            let shape = self.shape;
            let p = &self.particles;
            d.off_grid = (0..p.len())
                .into_par_iter()
                .filter(|&i| !kernel::on_grid(&shape, p.x[i], p.y[i], p.z[i]))
                .count() as u64;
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

    /// max |v| and max |a| (forces interpolated from the current field).
    fn scan_speeds(&self) -> (f64, f64) {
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
        (v2.sqrt() as f64, a2.sqrt() as f64)
    }

    /// Sorts the particles by cell.
    fn sort(&mut self) {
        self.sorter.sort(&self.shape, &mut self.particles);
        self.drift_since_sort = 0.0;
    }

    /// Slabs any particle may have crossed since the last sort.
    fn drift_slabs(&self) -> usize {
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

    /// Deposit, potential, grid accelerations.
    fn compute_forces(&mut self) -> Result<(), &'static str> {
        let t = Instant::now();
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
        let cell_mass = p.particle_mass as f64;
        let (max_density, thermal, max_c2) = if let Some(eos) = self.eos {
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
            let gamma = eos.gamma();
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
                        g[c] = [rho, g[c][1] * inv, g[c][2] * inv, g[c][3] * inv];
                        d[c] = rho;
                        let pc = eos.pressure(rho);
                        pr[c] = pc;
                        if w > 0.0 {
                            mx = mx.max(rho as f64);
                            th += w as f64 * cell_mass * eos.specific_energy(rho);
                            c2 = c2.max((gamma * pc / rho) as f64);
                        } else if !rho.is_finite() {
                            mx = f64::NAN;
                        }
                    }
                    (mx, th, c2)
                })
                .collect();
            fold_grid_stats(&parts)
        } else {
            // The kinetic model deposits straight into the density grid.
            let density: &mut [[f32; 1]] = bytemuck::cast_slice_mut(&mut self.density);
            self.mass_depositor.deposit(
                &shape,
                self.kernel,
                pos,
                grouping,
                self.isolated,
                |_| [to_density],
                density,
            );
            // NaN positions are caught by the particle pass; the peak density is found
            // when diagnostics ask for it.
            (f64::NAN, 0.0, 0.0)
        };
        self.times.deposit = t.elapsed();
        if max_density.is_infinite()
            || (self.eos.is_some() && !max_density.is_finite())
            || !thermal.is_finite()
        {
            return Err("density grid");
        }
        self.stats.max_density = max_density;
        self.stats.thermal = thermal;
        self.stats.max_sound_speed = max_c2.sqrt();

        if self.preset.simulation.gravity {
            self.solver.solve(&self.density, &mut self.potential);
            let pt = self.solver.times();
            self.times.fft = pt.fft;
            self.times.green = pt.green;
            self.times.inverse_fft = pt.inverse_fft;
        } else {
            self.potential.fill(0.0);
        }
        let t = Instant::now();
        let gas = self.eos.map(|eos| field::GasGrid {
            eos,
            cells: &self.gas,
            pressure: &self.pressure,
            surface: self.preset.simulation.surface,
            reconstruction: self.preset.simulation.reconstruction,
            limiter: self.preset.simulation.limiter,
        });
        field::compute_field(&shape, &self.potential, &self.density, gas, &mut self.field);
        self.times.field = t.elapsed();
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
        self,
        shape: &GridShape,
        field: &[[f32; 4]],
        kick: f32,
        drift: f32,
        l: [f32; 3],
    ) -> (f32, f32, bool) {
        let (mut v2max, mut a2max) = (0.0f32, 0.0f32);
        let mut finite = true;
        for i in 0..self.x.len() {
            let (px, py, pz) = (self.x[i], self.y[i], self.z[i]);
            let f = if ISOLATED && !kernel::on_grid(shape, px, py, pz) {
                [0.0; 4]
            } else {
                kernel::interpolate_w::<W>(shape, field, px, py, pz)
            };
            let ux = self.vx[i] + kick * f[0];
            let uy = self.vy[i] + kick * f[1];
            let uz = self.vz[i] + kick * f[2];
            self.vx[i] = ux;
            self.vy[i] = uy;
            self.vz[i] = uz;
            if ISOLATED {
                self.x[i] = px + drift * ux;
                self.y[i] = py + drift * uy;
                self.z[i] = pz + drift * uz;
            } else {
                self.x[i] = wrap_position(px + drift * ux, l[0]);
                self.y[i] = wrap_position(py + drift * uy, l[1]);
                self.z[i] = wrap_position(pz + drift * uz, l[2]);
            }
            let v2 = ux * ux + uy * uy + uz * uz;
            let a2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
            finite &= (v2 + a2).is_finite();
            v2max = v2max.max(v2);
            a2max = a2max.max(a2);
        }
        (v2max, a2max, finite)
    }
}

fn fold_grid_stats(parts: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let mut out = (0.0f64, 0.0f64, 0.0f64);
    for &(m, t, c) in parts {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_during_a_run_stops_it_at_that_step() {
        let p = Preset::load(
            "paper-delta-0.5",
            &[
                "simulation.grid=16".into(),
                "simulation.particles=2000".into(),
            ],
        )
        .unwrap();
        let mut sim = Simulation::new(&p).unwrap();
        for _ in 0..3 {
            sim.step().unwrap();
        }
        sim.particles.vy[42] = f32::INFINITY;
        let err = sim.step().expect_err("the step must fail");
        let msg = err.to_string();
        assert!(msg.contains("step 4") && msg.contains("velocity"), "{msg}");
        assert_eq!(sim.step_count(), 3, "the failed step is not counted");
    }
}
