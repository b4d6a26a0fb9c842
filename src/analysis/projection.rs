//! Face-on projected surface density: a 2D mass histogram of the particles in x-y.
//!
//! The histogram is the exact projection of the particle distribution (no kernel): each
//! particle adds its mass to the pixel it falls in, divided by the pixel area.

use crate::sim::Particles;

/// A square face-on map of the surface density Sigma (mass per unit area), centred on
/// `centre` and spanning `[-half_width, half_width)` in x and y. Row-major, row 0 at the
/// lowest y.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedMap {
    /// Pixels per side.
    pub n: usize,
    /// Half the side of the map (code units).
    pub half_width: f64,
    /// Map centre (x, y) in box coordinates.
    pub centre: [f64; 2],
    /// Simulation time of the map.
    pub time: f64,
    /// Surface density, `n * n` values, `data[iy * n + ix]`.
    pub data: Vec<f32>,
}

impl ProjectedMap {
    /// Pixel side (code units).
    pub fn pixel_size(&self) -> f64 {
        2.0 * self.half_width / self.n as f64
    }

    /// Total mass on the map.
    pub fn mass(&self) -> f64 {
        let a = self.pixel_size().powi(2);
        self.data.iter().map(|&s| s as f64 * a).sum()
    }

    /// Largest surface density.
    pub fn max(&self) -> f32 {
        self.data.iter().copied().fold(0.0, f32::max)
    }

    /// Serialises to a small binary file body: magic, n, half width, centre, time, data
    /// (little endian).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(48 + 4 * self.data.len());
        b.extend_from_slice(b"VPMAP001");
        b.extend_from_slice(&(self.n as u64).to_le_bytes());
        for v in [self.half_width, self.centre[0], self.centre[1], self.time] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in &self.data {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Reads what [`Self::to_bytes`] wrote.
    pub fn from_bytes(b: &[u8]) -> Option<Self> {
        if b.len() < 48 || &b[..8] != b"VPMAP001" {
            return None;
        }
        let u = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap());
        let f = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
        // The side comes from the file: the expected size must not overflow.
        let n = usize::try_from(u(8)).ok()?;
        let expected = n
            .checked_mul(n)
            .and_then(|cells| cells.checked_mul(4))
            .and_then(|bytes| bytes.checked_add(48))?;
        if b.len() != expected {
            return None;
        }
        let data = b[48..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        Some(Self {
            n,
            half_width: f(16),
            centre: [f(24), f(32)],
            time: f(40),
            data,
        })
    }
}

/// Centre of mass (plain mean position; the clouds of the paper's problem stay well
/// inside the box, so no periodic unwrapping is needed). Sums in f64, in index order.
pub fn centre_of_mass(p: &Particles) -> [f64; 3] {
    let n = p.len().max(1) as f64;
    let mean = |v: &[f32]| v.iter().map(|&x| x as f64).sum::<f64>() / n;
    [mean(&p.x), mean(&p.y), mean(&p.z)]
}

/// The face-on (x-y) projected surface density of all particles, `n x n` pixels over
/// `[-half_width, half_width)^2` about `centre`. Particles outside the square are left
/// out.
pub fn project_face_on(
    p: &Particles,
    centre: [f64; 2],
    half_width: f64,
    n: usize,
    time: f64,
) -> ProjectedMap {
    let mut counts = vec![0u32; n * n];
    let scale = n as f64 / (2.0 * half_width);
    for i in 0..p.len() {
        let fx = (p.x[i] as f64 - centre[0] + half_width) * scale;
        let fy = (p.y[i] as f64 - centre[1] + half_width) * scale;
        if fx >= 0.0 && fy >= 0.0 {
            let (ix, iy) = (fx as usize, fy as usize);
            if ix < n && iy < n {
                counts[iy * n + ix] += 1;
            }
        }
    }
    let pixel_area = (2.0 * half_width / n as f64).powi(2);
    let per = p.particle_mass as f64 / pixel_area;
    ProjectedMap {
        n,
        half_width,
        centre,
        time,
        data: counts.iter().map(|&c| (c as f64 * per) as f32).collect(),
    }
}
