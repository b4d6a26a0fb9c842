//! Particle storage: structure of arrays, f32, with a counting sort by cell.

use super::grid::GridShape;

/// The material points. Positions lie in `[0, box_size)` on each axis.
///
/// Besides positions and velocities the store keeps each particle's last acceleration
/// (the kick-drift-kick leapfrog reuses it) and a stable identifier (the order changes
/// when particles are sorted by cell).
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
    /// Last acceleration along x (code units).
    pub ax: Vec<f32>,
    /// Last acceleration along y.
    pub ay: Vec<f32>,
    /// Last acceleration along z.
    pub az: Vec<f32>,
    /// Stable identifier: the index of the particle at creation.
    pub id: Vec<u32>,
    /// The mass of every particle (all particles have equal mass M / D).
    pub particle_mass: f32,
}

impl Particles {
    /// Builds a store from positions and velocities (accelerations zero).
    pub fn from_arrays(pos: [Vec<f32>; 3], vel: [Vec<f32>; 3], particle_mass: f32) -> Self {
        let n = pos[0].len();
        let [x, y, z] = pos;
        let [vx, vy, vz] = vel;
        Self {
            x,
            y,
            z,
            vx,
            vy,
            vz,
            ax: vec![0.0; n],
            ay: vec![0.0; n],
            az: vec![0.0; n],
            id: (0..n as u32).collect(),
            particle_mass,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// Reusable buffers of the counting sort.
#[derive(Default)]
pub struct CellSorter {
    keys: Vec<u32>,
    counts: Vec<u32>,
    order: Vec<u32>,
    scratch_f: Vec<f32>,
    scratch_u: Vec<u32>,
}

impl CellSorter {
    /// Reorders the particles by NGP cell index (x-major), stably.
    pub fn sort(&mut self, shape: &GridShape, p: &mut Particles) {
        let n = p.len();
        self.keys.clear();
        self.keys
            .extend((0..n).map(|i| shape.cell_of(p.x[i], p.y[i], p.z[i]) as u32));
        self.counts.clear();
        self.counts.resize(shape.len() + 1, 0);
        for &k in &self.keys {
            self.counts[k as usize + 1] += 1;
        }
        for c in 1..self.counts.len() {
            self.counts[c] += self.counts[c - 1];
        }
        self.order.resize(n, 0);
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.counts[k as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        for v in [
            &mut p.x, &mut p.y, &mut p.z, &mut p.vx, &mut p.vy, &mut p.vz, &mut p.ax, &mut p.ay,
            &mut p.az,
        ] {
            self.scratch_f.clear();
            self.scratch_f.extend(order.iter().map(|&i| v[i as usize]));
            std::mem::swap(v, &mut self.scratch_f);
        }
        self.scratch_u.clear();
        self.scratch_u
            .extend(order.iter().map(|&i| p.id[i as usize]));
        std::mem::swap(&mut p.id, &mut self.scratch_u);
    }
}
