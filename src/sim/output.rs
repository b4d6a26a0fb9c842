//! Outputs at their exact times without touching the run: the state at a time `t`
//! inside the last step `[t_n, t_{n+1}]` is *predicted* from the step state.
//!
//! The leapfrog drifts every particle in a straight line over a step,
//! `x_{n+1} = x_n + dt_n v_{n+1/2}`, so the positions at any `t` in the step are exact
//! on that path: `x(t) = x_{n+1} - (t_{n+1} - t) v_{n+1/2}`, wrapped back into the box
//! when the boundary is periodic (no wrap when isolated). Velocities are given as the
//! step's drift velocities `v_{n+1/2}` (the half-step velocities of the state, the ones
//! a restart needs). Diagnostics at `t` synchronise them with the acceleration
//! interpolated at `x(t)` from forces recomputed there (one force solve per row, on a
//! separate simulation: the run's own state is never changed). docs/method.md, "Output
//! times".

use rayon::prelude::*;

use super::diagnostics::CHUNK;
use super::initial::wrap_position;
use super::{Diagnostics, Particles, SimError, Simulation};

/// The particles at an output time, predicted from the step that first reached or
/// passed it ([`Simulation::predict`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutputState {
    /// The output time: the positions are those at this time.
    pub time: f64,
    /// Completed steps of the run (the step whose drift spans `time`).
    pub step: u64,
    /// The run's own time (`>= time`, less than one step later).
    pub step_time: f64,
    /// Positions at `time`; velocities are the drift velocities `v_{n+1/2}` of the step
    /// that spans `time`; in the run's current particle order.
    pub particles: Particles,
}

impl Simulation {
    /// The times the current state can be predicted at: the last step,
    /// `[time - last_time_step, time]` (only `time` before the first step).
    pub fn output_window(&self) -> (f64, f64) {
        (self.time - self.last_time_step, self.time)
    }

    /// Checks that `t` lies in [`Simulation::output_window`] (with a few ulps of slack
    /// for `time - last_time_step` rounding above the previous step's time).
    fn check_output_time(&self, t: f64) -> Result<(), SimError> {
        let (from, to) = self.output_window();
        let slack = 4.0 * f64::EPSILON * to.abs().max(1.0);
        if t.is_finite() && t <= to && t >= from - slack {
            Ok(())
        } else {
            Err(SimError::OutputTime {
                requested: t,
                from,
                to,
            })
        }
    }

    /// Writes into `out` the particles at time `t` (inside the last step): positions
    /// `x - (time - t) v`, wrapped when periodic; velocities, ids and mass copied. At
    /// `t == time` the positions are the state's, bit for bit. Reuses `out`'s buffers.
    pub fn predicted_particles(&self, t: f64, out: &mut Particles) -> Result<(), SimError> {
        self.check_output_time(t)?;
        let back = (self.time - t) as f32;
        let p = &self.particles;
        let lengths = self.shape.box_lengths();
        let isolated = self.isolated;
        for (k, (dst, (src, vel))) in [&mut out.x, &mut out.y, &mut out.z]
            .into_iter()
            .zip([(&p.x, &p.vx), (&p.y, &p.vy), (&p.z, &p.vz)])
            .enumerate()
        {
            let len = lengths[k];
            dst.clear();
            dst.par_extend(src.par_iter().zip(vel.par_iter()).with_min_len(CHUNK).map(
                |(&x, &v)| {
                    let x = x - back * v;
                    if isolated { x } else { wrap_position(x, len) }
                },
            ));
        }
        out.vx.clone_from(&p.vx);
        out.vy.clone_from(&p.vy);
        out.vz.clone_from(&p.vz);
        out.id.clone_from(&p.id);
        out.particle_mass = p.particle_mass;
        Ok(())
    }

    /// The state at time `t` (inside the last step), predicted without changing the run.
    pub fn predict(&self, t: f64) -> Result<OutputState, SimError> {
        let mut particles = Particles::default();
        self.predicted_particles(t, &mut particles)?;
        Ok(OutputState {
            time: t,
            step: self.step,
            step_time: self.time,
            particles,
        })
    }

    /// Diagnostics at time `t` (inside the last step). At the run's own time this is
    /// [`Simulation::diagnostics`]; before it, the forces are recomputed at the
    /// predicted positions on a separate simulation (one force solve) and the
    /// velocities synchronised to `t`: `v(t) = v_{n+1/2} + (t - t_{n+1/2}) a(x(t))`,
    /// `t_{n+1/2} = time - last_time_step / 2`. `step` and `dt` are the run's.
    pub fn diagnostics_at(&mut self, t: f64) -> Result<Diagnostics, SimError> {
        self.check_output_time(t)?;
        if t == self.time {
            return Ok(self.diagnostics());
        }
        let mut particles = Particles::default();
        self.predicted_particles(t, &mut particles)?;
        let mut at = Simulation::from_particles(&self.preset, particles, t)?;
        let half = t - (self.time - 0.5 * self.last_time_step);
        let mut d = at.diagnostics_synchronized(half as f32);
        d.step = self.step;
        d.dt = self.last_time_step;
        d.time = t;
        Ok(d)
    }
}
