//! Azimuthal Fourier spectrum of the face-on projected density in radial bins.
//!
//! For the particles in a cylindrical radial bin `R_in <= R < R_out` about the centre of
//! mass, with azimuths `phi_j` in the x-y plane,
//!
//! ```text
//! c_m = sum_j e^{i m phi_j} / N_bin,   A_m = |c_m|,   psi_m = arg c_m
//! ```
//!
//! This is the m-th Fourier coefficient of the face-on projected surface density in that
//! ring (equal masses; the projection along z does not change the azimuths), computed from
//! the particles directly, so there is no pixel binning.
//!
//! Noise: for `N` independent uniform azimuths `N A_m^2` is exponentially distributed
//! with mean 1 (large N), so `A_m` has a Rayleigh distribution with mean
//! `sqrt(pi / (4 N))` ([`mode_noise_floor`]); P(A_m > 3 floor) = exp(-9 pi / 4) = 8.5e-4.
//! The power excess of mode m over the `B` bins used,
//! `Z_m = sum_b (N_b A_{m,b}^2 - 1) / sqrt(B)`, has mean 0 and standard deviation 1 for
//! noise: a structure with m arms shows `Z_m >> 1` and `Z_m` largest among m = 1..4.
//! The radial phase coherence `C_m = mean over adjacent bins of cos(psi_{m,b+1} - psi_{m,b})`
//! is 1 for a bar (constant phase), close to 1 for an open spiral (slowly winding phase)
//! and 0 +- 1/sqrt(2 (B - 1)) for noise.

use std::f64::consts::PI;

use crate::sim::Particles;

/// The azimuthal orders measured: m = 1..=MODES.
pub const MODES: usize = 4;

/// Mean of the noise amplitude `A_m` of `n` random azimuths, the same for every m:
/// `sqrt(pi / (4 n))`.
pub fn mode_noise_floor(n: f64) -> f64 {
    if n <= 0.0 {
        return f64::INFINITY;
    }
    (PI / (4.0 * n)).sqrt()
}

/// One radial bin of the spectrum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RadialBin {
    /// Inner cylindrical radius.
    pub r_in: f64,
    /// Outer cylindrical radius.
    pub r_out: f64,
    /// Particles in the bin.
    pub count: u64,
    /// `A_m` for m = 1..=4 (index m - 1).
    pub amplitude: [f64; MODES],
    /// `psi_m = arg c_m` in (-pi, pi] (the m-fold phase; the pattern's angle is psi_m / m).
    pub phase: [f64; MODES],
}

impl RadialBin {
    /// The noise floor of this bin's amplitudes.
    pub fn floor(&self) -> f64 {
        mode_noise_floor(self.count as f64)
    }
}

/// The spectrum in all bins at one time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AzimuthalSpectrum {
    /// Simulation time.
    pub time: f64,
    /// The radial bins, inner to outer.
    pub bins: Vec<RadialBin>,
}

/// Per-m statistics of a spectrum (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpectrumSummary {
    /// Bins with at least `min_count` particles (used below).
    pub bins_used: usize,
    /// Power excess `Z_m` (noise: 0 +- 1), m = 1..=4.
    pub power_excess: [f64; MODES],
    /// Bins whose `A_m` exceeds 3 times their noise floor.
    pub significant_bins: [usize; MODES],
    /// Radial phase coherence `C_m` (noise: 0 +- 1/sqrt(2 (B - 1))).
    pub coherence: [f64; MODES],
    /// Largest `A_m / floor` over the bins used.
    pub max_snr: [f64; MODES],
}

impl SpectrumSummary {
    /// The order m (1..=4) with the largest power excess.
    pub fn dominant_m(&self) -> usize {
        let mut best = 0;
        for m in 1..MODES {
            if self.power_excess[m] > self.power_excess[best] {
                best = m;
            }
        }
        best + 1
    }
}

impl AzimuthalSpectrum {
    /// Statistics over the bins with at least `min_count` particles.
    pub fn summary(&self, min_count: u64) -> SpectrumSummary {
        let used: Vec<&RadialBin> = self.bins.iter().filter(|b| b.count >= min_count).collect();
        let mut s = SpectrumSummary {
            bins_used: used.len(),
            ..Default::default()
        };
        if used.is_empty() {
            return s;
        }
        let sq = (used.len() as f64).sqrt();
        for m in 0..MODES {
            let mut excess = 0.0;
            for b in &used {
                let n = b.count as f64;
                excess += n * b.amplitude[m].powi(2) - 1.0;
                let snr = b.amplitude[m] / b.floor();
                if snr > 3.0 {
                    s.significant_bins[m] += 1;
                }
                s.max_snr[m] = s.max_snr[m].max(snr);
            }
            s.power_excess[m] = excess / sq;
            // Adjacent pairs among consecutive used bins only.
            let mut sum = 0.0;
            let mut pairs = 0usize;
            for w in self.bins.windows(2) {
                if w[0].count >= min_count && w[1].count >= min_count {
                    sum += (w[1].phase[m] - w[0].phase[m]).cos();
                    pairs += 1;
                }
            }
            s.coherence[m] = if pairs > 0 { sum / pairs as f64 } else { 0.0 };
        }
        s
    }
}

/// Azimuthal spectrum of the particles about `centre` (x, y) in the bins given by the
/// increasing radii `edges` (B + 1 values for B bins).
pub fn azimuthal_spectrum(
    p: &Particles,
    centre: [f64; 2],
    edges: &[f64],
    time: f64,
) -> AzimuthalSpectrum {
    let nb = edges.len().saturating_sub(1);
    let mut sums = vec![[(0.0f64, 0.0f64); MODES]; nb];
    let mut counts = vec![0u64; nb];
    let (r_min, r_max) = (edges[0], edges[nb]);
    for i in 0..p.len() {
        let dx = p.x[i] as f64 - centre[0];
        let dy = p.y[i] as f64 - centre[1];
        let r = (dx * dx + dy * dy).sqrt();
        if r < r_min || r >= r_max || r == 0.0 {
            continue;
        }
        // Bins are few: a partition point search is exact and cheap.
        let b = edges.partition_point(|&e| e <= r) - 1;
        let (c1, s1) = (dx / r, dy / r);
        // e^{i m phi} by repeated complex multiplication.
        let (mut c, mut s) = (c1, s1);
        for slot in sums[b].iter_mut() {
            slot.0 += c;
            slot.1 += s;
            let nc = c * c1 - s * s1;
            s = s * c1 + c * s1;
            c = nc;
        }
        counts[b] += 1;
    }
    let bins = (0..nb)
        .map(|b| {
            let n = counts[b].max(1) as f64;
            let mut amplitude = [0.0; MODES];
            let mut phase = [0.0; MODES];
            for m in 0..MODES {
                let (re, im) = (sums[b][m].0 / n, sums[b][m].1 / n);
                amplitude[m] = re.hypot(im);
                phase[m] = im.atan2(re);
            }
            RadialBin {
                r_in: edges[b],
                r_out: edges[b + 1],
                count: counts[b],
                amplitude,
                phase,
            }
        })
        .collect();
    AzimuthalSpectrum { time, bins }
}

/// Random (non-streaming) vertical velocity dispersion about the centre of mass:
/// the rms of `v_z - a z` with `a = sum v_z z / sum z^2` the best homologous
/// (collapse or bounce) vertical flow, so that what remains is the dispersion the initial
/// delta put in and the scheme's viscosity takes out. Returns (sigma_z, a).
pub fn vertical_dispersion(p: &Particles, centre_z: f64, mean_vz: f64) -> (f64, f64) {
    let (mut szz, mut svz) = (0.0f64, 0.0f64);
    for i in 0..p.len() {
        let z = p.z[i] as f64 - centre_z;
        szz += z * z;
        svz += (p.vz[i] as f64 - mean_vz) * z;
    }
    let a = if szz > 0.0 { svz / szz } else { 0.0 };
    let mut s = 0.0f64;
    for i in 0..p.len() {
        let z = p.z[i] as f64 - centre_z;
        let r = p.vz[i] as f64 - mean_vz - a * z;
        s += r * r;
    }
    ((s / p.len().max(1) as f64).sqrt(), a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn disk(n: usize, bar: f64, seed: u64) -> Particles {
        // Uniform disk of radius 1 at (2, 2), density modulated by 1 + bar cos 2 phi.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        while x.len() < n {
            let (a, b): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let r2 = a * a + b * b;
            if r2 >= 1.0 {
                continue;
            }
            let phi = b.atan2(a);
            if rng.random::<f64>() * (1.0 + bar) > 1.0 + bar * (2.0 * phi).cos() {
                continue;
            }
            x.push((2.0 + a) as f32);
            y.push((2.0 + b) as f32);
            z.push(2.0f32);
        }
        let v = vec![0.0f32; n];
        Particles::from_arrays([x, y, z], [v.clone(), v.clone(), v], 1.0 / n as f32)
    }

    fn edges() -> Vec<f64> {
        (0..=10).map(|i| 0.1 * i as f64).collect()
    }

    #[test]
    fn noise_amplitudes_sit_at_the_floor() {
        let p = disk(200_000, 0.0, 7);
        let s = azimuthal_spectrum(&p, [2.0, 2.0], &edges(), 0.0);
        let mut ratio = 0.0;
        for b in &s.bins {
            for m in 0..MODES {
                ratio += b.amplitude[m] / b.floor();
            }
        }
        // Mean of 40 Rayleigh ratios: 1 +- 0.52/sqrt(40) = 1 +- 0.08.
        let mean = ratio / (s.bins.len() * MODES) as f64;
        assert!((mean - 1.0).abs() < 0.25, "mean A/floor {mean}");
        let sum = s.summary(100);
        for m in 0..MODES {
            assert!(
                sum.power_excess[m].abs() < 4.0,
                "Z_{} {}",
                m + 1,
                sum.power_excess[m]
            );
        }
    }

    #[test]
    fn a_bar_is_m2_dominant_and_coherent() {
        // 1 + 0.2 cos 2 phi: A_2 = 0.1 in every bin, psi_2 = 0.
        let p = disk(200_000, 0.2, 8);
        let s = azimuthal_spectrum(&p, [2.0, 2.0], &edges(), 0.0);
        for b in &s.bins[2..] {
            assert!((b.amplitude[1] - 0.1).abs() < 5.0 * b.floor(), "{b:?}");
        }
        let sum = s.summary(100);
        assert_eq!(sum.dominant_m(), 2);
        assert!(sum.coherence[1] > 0.9, "{sum:?}");
        assert!(sum.power_excess[1] > 100.0, "{sum:?}");
    }
}
