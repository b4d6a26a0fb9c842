//! Checkpoint and restore: the state of a run between two steps, beyond the preset, so
//! that a restored run continues bit-identically (restart files are written from it).

use super::config::Boundary;
use super::grid::GridShape;
use super::particles::Particles;
use super::{ConfigError, Preset, SimError, Simulation};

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

impl Simulation {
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
        preset.validate()?;
        // A checkpoint may come from a file: check every invariant the step relies on
        // (restart_check.rs) before building anything.
        let shape = GridShape {
            cells: preset.grid_cells(),
            cell_size: preset.cell_size() as f32,
        };
        let isolated = preset.simulation.boundary == Boundary::Isolated;
        let ideal = preset.simulation.model == super::config::Model::Ideal;
        super::restart_check::check_checkpoint(&checkpoint, &shape, isolated, ideal).map_err(
            |why| {
                SimError::Config(ConfigError::Schema {
                    source_name: preset.source_name.clone(),
                    message: format!("checkpoint does not match the preset: {why}"),
                })
            },
        )?;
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
}
