//! The simulation core: the particle-mesh method of Kulikov & Protasov (2019).
//!
//! This module is a headless library: it depends on no window, GPU or UI crate.
//! Everything an application needs is [`Preset`] (what to simulate) and
//! [`Simulation`] (the running state).

pub mod config;
pub mod error;
pub mod particles;

pub use config::Preset;
pub use error::{ConfigError, SimError};
pub use particles::Particles;

/// A running simulation (API skeleton; the implementation lands with issue 2).
pub struct Simulation {
    particles: Particles,
    box_size: [f32; 3],
    time: f64,
}

impl Simulation {
    /// Builds the initial conditions of `preset` and computes the first forces.
    pub fn new(preset: &Preset) -> Result<Self, SimError> {
        let _ = preset;
        Ok(Self {
            particles: Particles::default(),
            box_size: [3.2; 3],
            time: 0.0,
        })
    }

    /// Current simulation time (code units).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Advances by one Courant step, never past `t_limit`.
    pub fn step_until(&mut self, t_limit: f64) -> Result<(), SimError> {
        self.time = t_limit;
        Ok(())
    }

    /// Advances with Courant steps until the time is exactly `time`.
    pub fn advance_to(&mut self, time: f64) -> Result<(), SimError> {
        while self.time < time {
            self.step_until(time)?;
        }
        Ok(())
    }

    /// The particles (structure of arrays, positions in `[0, box_size)`).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Box side lengths along x, y, z (code units).
    pub fn box_size(&self) -> [f32; 3] {
        self.box_size
    }

    /// Writes, for each particle, the density of the grid cell it is in.
    pub fn particle_cell_density(&self, out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.particles.len(), 0.0);
    }
}
