//! Seeded synthetic particle clouds for tests, golden images, benchmarks and export
//! tests that must not wait for the simulation: a rotating, flattened gas cloud with
//! two spiral arms, a dense core and a diffuse halo.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

/// A particle set in structure-of-arrays form, with each particle's cell density.
#[derive(Clone, Debug, Default)]
pub struct SyntheticCloud {
    /// Positions along x, world units, in `[0, box_size)`.
    pub x: Vec<f32>,
    /// Positions along y.
    pub y: Vec<f32>,
    /// Positions along z.
    pub z: Vec<f32>,
    /// Velocities along x.
    pub vx: Vec<f32>,
    /// Velocities along y.
    pub vy: Vec<f32>,
    /// Velocities along z.
    pub vz: Vec<f32>,
    /// Density of each particle's cell on a 64³ grid (particles per cell volume).
    pub density: Vec<f32>,
    /// Box side, world units.
    pub box_size: f32,
}

impl SyntheticCloud {
    /// `n` particles from `seed`, at rotation time `time` (the disc rotates differentially
    /// with angular velocity ∝ 1/(r + 0.05), so the arms wind up as `time` grows). The
    /// cloud is centred in a box of side `box_size`.
    pub fn new(n: usize, seed: u64, time: f32, box_size: f32) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let unit = Normal::new(0.0f32, 1.0).unwrap_or_else(|_| unreachable!());
        let mut c = Self {
            box_size,
            ..Self::default()
        };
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
            c.x.push(s + r * cs * box_size);
            c.y.push(s + r * sn * box_size);
            c.z.push(s + z * box_size);
            let v = omega * r;
            c.vx.push(-v * sn);
            c.vy.push(v * cs);
            c.vz.push(0.0);
        }
        c.density = cell_density(&c.x, &c.y, &c.z, box_size, 64);
        c
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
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
