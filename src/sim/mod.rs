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
//!
//! Where the parts of [`Simulation`] live: this file holds the state (construction,
//! accessors, live changes); `integrator.rs` the step (Courant step, kick/drift, sort);
//! `forces.rs` the force pipeline (deposit -> EOS -> Poisson -> field); `output.rs`
//! outputs between steps (prediction, never a shortened step);
//! `checkpoint.rs` checkpoint and restore; `diagnostics.rs` the diagnostics.

mod checkpoint;
pub mod config;
pub mod diagnostics;
pub mod ensemble;
mod eos_pass;
pub mod error;
pub mod field;
mod forces;
pub mod grid;
mod ideal;
pub mod initial;
pub mod initial_ideal;
mod integrator;
pub mod kernel;
mod nested;
mod output;
pub mod particles;
pub mod poisson;
mod restart_check;
mod validate;

use std::time::Duration;

use rayon::prelude::*;

pub use checkpoint::Checkpoint;
pub use config::{KernelKind, Model, Preset};
pub use diagnostics::{CSV_HEADER, CSV_HEADER_ISOLATED, CSV_HEADER_NESTED, Diagnostics};
pub use error::{ConfigError, SimError};
pub use field::Eos;
pub use grid::GridShape;
pub use output::OutputState;
pub use particles::Particles;
pub use poisson::{IsolatedFftSolver, PeriodicFftSolver, PoissonSolver};

use initial::{G, wrap_position};
use kernel::Depositor;
use particles::CellSorter;

/// Wall time of each phase of the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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
    /// The coarse levels (`simulation.levels`): their deposit, restriction, solves and
    /// the fine grid's share of their potential (zero without levels).
    pub levels: Duration,
    /// Grid accelerations: central-difference gravity gradient plus, for gas, the
    /// pressure flux (one pass).
    pub field: Duration,
    /// Force interpolation, kick, drift and wrap (one fused pass over the particles).
    pub kick_drift: Duration,
    /// The whole step.
    pub total: Duration,
}

impl PhaseTimes {
    /// The phases in the order of a step, with the names the console and
    /// `vplanet bench` print, the whole step last.
    pub fn named(&self) -> [(&'static str, Duration); 9] {
        [
            ("interp+kick+drift", self.kick_drift),
            ("sort", self.sort),
            ("deposit", self.deposit),
            ("FFT", self.fft),
            ("Green", self.green),
            ("inverse FFT", self.inverse_fft),
            ("coarse levels", self.levels),
            ("gradient+pressure", self.field),
            ("total", self.total),
        ]
    }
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
    /// Ideal gas: the total heating rate sum_c H_c of the last force evaluation.
    heating_rate: f64,
    /// Ideal gas, `energy`: the internal energy the floor `u >= u/2` added in the last
    /// step.
    floor_energy: f64,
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
    /// Coarse levels around the grid (`simulation.levels`; isolated runs only).
    nested: Option<nested::NestedLevels>,
    mass_depositor: Depositor<1>,
    gas_depositor: Depositor<4>,
    gas: Vec<[f32; 4]>,
    /// The rows (`x * ny + y`) of `gas` that may hold a non-zero cell, as the last
    /// isothermal or adiabatic EOS pass left it (`None`: unknown). Whatever else
    /// writes `gas` sets it to `None`.
    gas_rows: Option<Vec<bool>>,
    density: Vec<f32>,
    pressure: Vec<f32>,
    potential: Vec<f32>,
    field: Vec<[f32; 4]>,
    /// The ideal gas's own grids (`model = "ideal"` only).
    ideal: Option<ideal::IdealGrids>,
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
            Model::Ideal => Some(Eos::Ideal {
                gamma: s.gamma as f32,
            }),
        };
        if s.model == Model::Ideal && particles.thermal.len() != particles.len() {
            return Err(SimError::Config(ConfigError::Schema {
                source_name: preset.source_name.clone(),
                message: format!(
                    "model = \"ideal\" needs a thermal state (entropy or energy) per particle: {} for {} particles",
                    particles.thermal.len(),
                    particles.len()
                ),
            }));
        }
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
            nested: preset.uses_levels().then(|| {
                let gas = match (s.level_pressure, eos) {
                    (
                        config::LevelPressure::Flux,
                        Some(eos @ (Eos::Isothermal { .. } | Eos::Adiabatic { .. })),
                    ) => Some(nested::LevelGas {
                        eos,
                        floor_particles: s.level_floor as f32,
                    }),
                    _ => None,
                };
                nested::NestedLevels::new(shape, s.levels as usize, preset.level_cells(), G, gas)
            }),
            mass_depositor: Depositor::default(),
            gas_depositor: Depositor::default(),
            gas: vec![[0.0; 4]; gas_len],
            gas_rows: None,
            density: vec![0.0; len],
            pressure: vec![0.0; gas_len],
            potential: vec![0.0; len],
            field: vec![[0.0; 4]; len],
            ideal: (s.model == Model::Ideal).then(|| ideal::IdealGrids::new(len)),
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
    /// force changes, from the next step on. Ignored by the kinetic and the ideal model
    /// (whose entropy is each particle's own).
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
            Some(Eos::Ideal { .. }) | None => return Ok(()),
        }
        self.preset = p;
        Ok(())
    }

    /// Writes, for each particle, the density of the grid cell it is in (with coarse
    /// levels, of its level's cell for a particle off the grid, and beyond every level
    /// the density of one particle in an outermost cell, so that every particle is
    /// drawn).
    pub fn particle_cell_density(&self, out: &mut Vec<f32>) {
        let p = &self.particles;
        let (shape, density) = (&self.shape, &self.density);
        let nested = self.nested.as_ref();
        out.clear();
        out.par_extend((0..p.len()).into_par_iter().map(|i| {
            let (x, y, z) = (p.x[i], p.y[i], p.z[i]);
            match nested {
                Some(n) if !kernel::on_grid(shape, x, y, z) => {
                    n.density_at([x, y, z], p.particle_mass)
                }
                _ => density[shape.cell_of(x, y, z)],
            }
        }));
    }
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
