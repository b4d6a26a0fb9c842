//! Particle storage: structure of arrays, f32, with a counting sort by cell.

use super::grid::GridShape;

/// The material points. Positions lie in `[0, box_size)` on each axis.
///
/// Velocities are leapfrog half-step velocities: between steps they are the velocities
/// at `t - dt/2` (the last drift's), see [`crate::sim::Simulation`]. Each particle also
/// has a stable identifier (the order changes when particles are sorted by cell).
#[derive(Clone, Debug, Default, PartialEq)]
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
    /// Stable identifier: the index of the particle at creation.
    pub id: Vec<u32>,
    /// The ideal gas's thermal state of each particle: its entropy function
    /// A = p / rho^gamma (`ideal_variable = "entropy"`) or its specific internal energy u
    /// (`"energy"`), code units; empty for the other models.
    pub thermal: Vec<f32>,
    /// The mass of every particle (all particles have equal mass M / D).
    pub particle_mass: f32,
}

impl Particles {
    /// Builds a store from positions and velocities.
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
            id: (0..n as u32).collect(),
            thermal: Vec::new(),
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

    /// |v| of particle `i` (its half-step velocity), code velocity units.
    pub fn speed(&self, i: usize) -> f32 {
        let (vx, vy, vz) = (self.vx[i], self.vy[i], self.vz[i]);
        (vx * vx + vy * vy + vz * vz).sqrt()
    }

    /// Writes |v| of every particle, in storage order, into `out`.
    pub fn speeds(&self, out: &mut Vec<f32>) {
        speeds(&self.vx, &self.vy, &self.vz, out);
    }
}

/// |v| from structure-of-arrays velocity slices into `out` (cleared first).
pub fn speeds(vx: &[f32], vy: &[f32], vz: &[f32], out: &mut Vec<f32>) {
    out.clear();
    out.extend(
        vx.iter()
            .zip(vy)
            .zip(vz)
            .map(|((&x, &y), &z)| (x * x + y * y + z * z).sqrt()),
    );
}

/// Reusable buffers of the counting sort.
#[derive(Default)]
pub struct CellSorter {
    keys: Vec<u32>,
    counts: Vec<u32>,
    order: Vec<u32>,
    scratch_f: Vec<Vec<f32>>,
    scratch_u: Vec<u32>,
    slab_starts: Vec<usize>,
}

impl CellSorter {
    /// Index of the first particle of each x-slab after the last sort (`nx + 1` entries).
    pub fn slab_starts(&self) -> &[usize] {
        &self.slab_starts
    }

    /// Restores the slab starts of a sort made earlier (from a checkpoint).
    pub fn set_slab_starts(&mut self, slab_starts: Vec<usize>) {
        self.slab_starts = slab_starts;
    }

    /// Reorders the particles by grid row (the NGP cell's `(i, j)`, x-major), stably.
    ///
    /// Rows rather than cells: a row of `nz` cells is a few KiB of grid, so particles in
    /// row order touch the grid as locally as particles in cell order, and the histogram
    /// of `nx * ny` rows stays in cache.
    pub fn sort(&mut self, shape: &GridShape, p: &mut Particles) {
        use rayon::prelude::*;
        let n = p.len();
        self.keys.clear();
        let nz = shape.cells[2];
        self.keys.par_extend(
            (0..n)
                .into_par_iter()
                .map(|i| (shape.cell_of(p.x[i], p.y[i], 0.0) / nz) as u32),
        );
        let rows = shape.cells[0] * shape.cells[1];
        self.counts.clear();
        self.counts.resize(rows + 1, 0);
        for &k in &self.keys {
            self.counts[k as usize + 1] += 1;
        }
        let mut sum = 0;
        for c in self.counts.iter_mut() {
            sum += *c;
            *c = sum;
        }
        let ny = shape.cells[1];
        self.slab_starts.clear();
        self.slab_starts
            .extend((0..=shape.cells[0]).map(|s| self.counts[s * ny] as usize));
        self.order.resize(n, 0);
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.counts[k as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        self.scratch_f.resize_with(6, Vec::new);
        let arrays = [
            &mut p.x, &mut p.y, &mut p.z, &mut p.vx, &mut p.vy, &mut p.vz,
        ];
        arrays
            .into_par_iter()
            .zip(self.scratch_f.par_iter_mut())
            .for_each(|(v, scratch)| {
                scratch.clear();
                scratch.extend(order.iter().map(|&i| v[i as usize]));
                std::mem::swap(v, scratch);
            });
        self.scratch_u.clear();
        self.scratch_u
            .extend(order.iter().map(|&i| p.id[i as usize]));
        std::mem::swap(&mut p.id, &mut self.scratch_u);
        if !p.thermal.is_empty() {
            // scratch_f[0] now holds the old x array: reuse it.
            let scratch = &mut self.scratch_f[0];
            scratch.clear();
            scratch.extend(order.iter().map(|&i| p.thermal[i as usize]));
            std::mem::swap(&mut p.thermal, scratch);
        }
    }
}
