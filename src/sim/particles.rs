//! Particle storage: structure of arrays, f32.

/// The material points. Positions lie in `[0, box_size)` on each axis.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Positions along x (code length units).
    pub x: Vec<f32>,
    /// Positions along y.
    pub y: Vec<f32>,
    /// Positions along z.
    pub z: Vec<f32>,
    /// Velocities along x (code velocity units).
    pub vx: Vec<f32>,
    /// Velocities along y.
    pub vy: Vec<f32>,
    /// Velocities along z.
    pub vz: Vec<f32>,
    /// The mass of every particle (all particles have equal mass M / D).
    pub particle_mass: f32,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}
