//! Seeded synthetic particle clouds for tests, golden images, benchmarks and export
//! tests that must not wait for the simulation: a rotating, flattened gas cloud with
//! two spiral arms, a dense core and a diffuse halo.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

use crate::render::ParticleSet;
use crate::sim::Particles;

/// A particle set, with each particle's cell density.
#[derive(Clone, Debug, Default)]
pub struct SyntheticCloud {
    /// Positions in `[0, box_size)` (world units) and velocities; unit particle mass.
    pub particles: Particles,
    /// Density of each particle's cell on a 64³ grid (particles per cell volume).
    pub density: Vec<f32>,
    /// Box side, world units.
    pub box_size: f32,
}

impl SyntheticCloud {
    /// The cloud as the renderer takes it: coloured by, and sprites sized by, its cell
    /// density; no particle types.
    pub fn particle_set(&self) -> ParticleSet<'_> {
        ParticleSet {
            x: &self.particles.x,
            y: &self.particles.y,
            z: &self.particles.z,
            quantity: Some(&self.density),
            density: Some(&self.density),
            particle_type: None,
        }
    }

    /// `n` particles from `seed`, at rotation time `time` (the disc rotates differentially
    /// with angular velocity ∝ 1/(r + 0.05), so the arms wind up as `time` grows). The
    /// cloud is centred in a box of side `box_size`.
    pub fn new(n: usize, seed: u64, time: f32, box_size: f32) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let unit = Normal::new(0.0f32, 1.0).unwrap_or_else(|_| unreachable!());
        let mut pos: [Vec<f32>; 3] = Default::default();
        let mut vel: [Vec<f32>; 3] = Default::default();
        let s = box_size * 0.5;
        for _ in 0..n {
            let kind: f32 = rng.random();
            let (r, phi, h) = if kind < 0.18 {
                // Core: compact and nearly round.
                let r = (unit.sample(&mut rng) * 0.035).abs() + 0.002;
                (r, rng.random::<f32>() * std::f32::consts::TAU, 0.6)
            } else if kind < 0.80 {
                // Two logarithmic spiral arms with scatter.
                let r = 0.03 + rng.random::<f32>().powf(1.4) * 0.33;
                let arm = if rng.random::<bool>() {
                    0.0
                } else {
                    std::f32::consts::PI
                };
                let phi = arm + (r / 0.03).ln() * 1.9 + unit.sample(&mut rng) * 0.22;
                (r, phi, 0.08)
            } else {
                // Diffuse, puffier halo.
                let r = 0.05 + rng.random::<f32>().powf(0.8) * 0.38;
                (r, rng.random::<f32>() * std::f32::consts::TAU, 0.25)
            };
            let omega = 0.6 / (r + 0.05);
            let phi = phi + omega * time;
            let z = unit.sample(&mut rng) * h * r.max(0.03) * 0.5;
            let (sn, cs) = phi.sin_cos();
            pos[0].push(s + r * cs * box_size);
            pos[1].push(s + r * sn * box_size);
            pos[2].push(s + z * box_size);
            let v = omega * r;
            vel[0].push(-v * sn);
            vel[1].push(v * cs);
            vel[2].push(0.0);
        }
        let density = cell_density(&pos[0], &pos[1], &pos[2], box_size, 64);
        Self {
            particles: Particles::from_arrays(pos, vel, 1.0),
            density,
            box_size,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }
}

/// Nearest-grid-point density of each particle's cell on a `cells`³ grid over
/// `[0, box_size)³` (particles per unit volume).
pub fn cell_density(x: &[f32], y: &[f32], z: &[f32], box_size: f32, cells: usize) -> Vec<f32> {
    let index =
        |v: f32| ((v / box_size * cells as f32) as isize).clamp(0, cells as isize - 1) as usize;
    let cell = |i: usize| (index(x[i]) * cells + index(y[i])) * cells + index(z[i]);
    let mut count = vec![0u32; cells * cells * cells];
    for i in 0..x.len() {
        count[cell(i)] += 1;
    }
    let volume = (box_size / cells as f32).powi(3);
    (0..x.len())
        .map(|i| count[cell(i)] as f32 / volume)
        .collect()
}
