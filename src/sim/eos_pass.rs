//! The equation-of-state pass of the isothermal and adiabatic gas, one x-slab at a
//! time: the deposited `[w, w v]` of each cell become `[rho, v]`, the density grid gets
//! `rho`, and the slab's peak density, thermal energy and peak squared sound speed are
//! gathered.
//!
//! For the isothermal gas, where the CPU has AVX2, eight cells at a time: the two
//! divisions per occupied cell were most of the pass (about 4 ms of a 1M-particle,
//! 128^3 step on two cores). Each lane does the scalar code's IEEE operations, the
//! maxima are order-free, and the thermal energy (a sum, whose order matters) is still
//! added cell by cell in order, so the results are the scalar pass's bits. Blocks with
//! a cell the fast path does not cover (a non-finite density, a negative or NaN weight)
//! go through the scalar code.

use super::Eos;

/// What the pass needs besides the cells.
#[derive(Clone, Copy)]
pub(super) struct EosPass {
    pub eos: Eos,
    /// Density per unit deposit weight.
    pub to_density: f32,
    /// Mass per unit deposit weight (the particle mass).
    pub cell_mass: f64,
    /// Cells per row (`nz`).
    pub row_len: usize,
}

/// Running statistics of a slab.
#[derive(Default)]
struct Stats {
    max_density: f64,
    thermal: f64,
    max_c2: f64,
    /// A cell with a non-finite density and no positive weight was seen.
    bad: bool,
}

impl EosPass {
    /// Converts the slab `gas` (`[w, w vx, w vy, w vz]` per cell) in place, writes the
    /// density (and, unless isothermal, the pressure), and sets `rows[r]` for every row
    /// of the slab that holds a cell with a bit set afterwards (the next deposit then
    /// zeroes only those: the others are all +0). Returns the peak density (NaN when a
    /// cell's density is not finite), the thermal energy and the peak `c^2`.
    pub fn slab(
        &self,
        gas: &mut [[f32; 4]],
        density: &mut [f32],
        pressure: &mut [f32],
        rows: &mut [bool],
    ) -> (f64, f64, f64) {
        let mut st = Stats::default();
        rows.fill(false);
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if let Eos::Isothermal { temperature } = self.eos
            && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: AVX2 is present (checked).
            done = unsafe { self.isothermal_avx2(temperature, gas, density, rows, &mut st) };
        }
        for c in done..gas.len() {
            self.cell(&mut gas[c], &mut density[c], &mut pressure[c], &mut st);
            self.mark(&gas[c..=c], c, rows);
        }
        let max_density = if st.bad { f64::NAN } else { st.max_density };
        (max_density, st.thermal, st.max_c2)
    }

    /// One cell, in scalar code.
    #[inline]
    fn cell(&self, g: &mut [f32; 4], d: &mut f32, pr: &mut f32, st: &mut Stats) {
        let eos = self.eos;
        let w = g[0];
        let rho = w * self.to_density;
        *d = rho;
        let pc = eos.pressure(rho);
        if !matches!(eos, Eos::Isothermal { .. }) {
            *pr = pc;
        }
        if w > 0.0 {
            let inv = 1.0 / w;
            *g = [rho, g[1] * inv, g[2] * inv, g[3] * inv];
            st.max_density = st.max_density.max(rho as f64);
            st.thermal += w as f64 * self.cell_mass * eos.specific_energy(rho);
            st.max_c2 = st.max_c2.max((eos.gamma() * pc / rho) as f64);
        } else if !rho.is_finite() {
            *g = [rho, g[1] * 0.0, g[2] * 0.0, g[3] * 0.0];
            st.bad = true;
        }
        // (w = 0: no particle weight reached the cell, so its momentum is +0 as well,
        // and the cell already holds what the conversion [0 to_density, 0 / 0 -> 0]
        // would write: not storing it keeps the cache line clean.)
    }

    /// Sets the row flag of `cells` (starting at cell `first` of the slab) if any of
    /// their bits is set.
    #[inline]
    fn mark(&self, cells: &[[f32; 4]], first: usize, rows: &mut [bool]) {
        if cells.iter().flatten().any(|v| v.to_bits() != 0) {
            self.mark_rows(first, cells.len(), rows);
        }
    }

    /// Sets the flags of the rows that cells `first..first + n` of the slab lie in.
    #[inline]
    fn mark_rows(&self, first: usize, n: usize, rows: &mut [bool]) {
        let last = (first + n - 1) / self.row_len;
        for r in &mut rows[first / self.row_len..=last] {
            *r = true;
        }
    }

    /// The isothermal pass over whole blocks of eight cells; returns the number of
    /// cells done (the rest is the caller's).
    ///
    /// # Safety
    /// The CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn isothermal_avx2(
        &self,
        temperature: f32,
        gas: &mut [[f32; 4]],
        density: &mut [f32],
        rows: &mut [bool],
        st: &mut Stats,
    ) -> usize {
        use std::arch::x86_64::*;

        let blocks = gas.len().min(density.len()) / 8;
        let gamma = self.eos.gamma();
        let (to_density, t, gm) = (
            _mm256_set1_ps(self.to_density),
            _mm256_set1_ps(temperature),
            _mm256_set1_ps(gamma),
        );
        let (zero, one, inf) = (
            _mm256_setzero_ps(),
            _mm256_set1_ps(1.0),
            _mm256_set1_ps(f32::INFINITY),
        );
        // The transposes below leave the cells in lane order 0 2 4 6 1 3 5 7; this
        // puts lane i's natural cell back at i.
        let natural = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
        let (mut max_rho, mut max_c2) = (zero, zero);
        let (mut w8, mut rho8) = ([0.0f32; 8], [0.0f32; 8]);
        for k in 0..blocks {
            let cells = &mut gas[8 * k..8 * k + 8];
            let p = cells.as_mut_ptr() as *mut f32;
            // SAFETY: `cells` is 8 cells of 4 f32 (32 values), read and written as four
            // unaligned registers of 8; `density[8k..8k + 8]` is in bounds (`blocks`).
            unsafe {
                let r = [0, 8, 16, 24].map(|o| _mm256_loadu_ps(p.add(o)));
                let t0 = _mm256_unpacklo_ps(r[0], r[1]);
                let t1 = _mm256_unpackhi_ps(r[0], r[1]);
                let t2 = _mm256_unpacklo_ps(r[2], r[3]);
                let t3 = _mm256_unpackhi_ps(r[2], r[3]);
                let w = _mm256_shuffle_ps(t0, t2, 0x44);
                let mx = _mm256_shuffle_ps(t0, t2, 0xEE);
                let my = _mm256_shuffle_ps(t1, t3, 0x44);
                let mz = _mm256_shuffle_ps(t1, t3, 0xEE);
                let rho = _mm256_mul_ps(w, to_density);
                let occupied = _mm256_cmp_ps(w, zero, _CMP_GT_OQ);
                let finite = _mm256_cmp_ps(rho, inf, _CMP_LT_OQ);
                let empty = _mm256_cmp_ps(w, zero, _CMP_EQ_OQ);
                let covered = _mm256_or_ps(_mm256_and_ps(occupied, finite), empty);
                if _mm256_movemask_ps(covered) != 0xFF {
                    // The scalar code, for these eight cells in order.
                    for (c, cell) in cells.iter_mut().enumerate() {
                        let mut unused = 0.0;
                        self.cell(cell, &mut density[8 * k + c], &mut unused, st);
                    }
                    self.mark(cells, 8 * k, rows);
                    continue;
                }
                let rho_natural = _mm256_permutevar8x32_ps(rho, natural);
                _mm256_storeu_ps(density.as_mut_ptr().add(8 * k), rho_natural);
                let mask = _mm256_movemask_ps(occupied);
                if mask == 0 {
                    // Nothing stored: the cells keep what was loaded.
                    let bits = _mm256_castps_si256(_mm256_or_ps(
                        _mm256_or_ps(r[0], r[1]),
                        _mm256_or_ps(r[2], r[3]),
                    ));
                    if _mm256_testz_si256(bits, bits) == 0 {
                        self.mark_rows(8 * k, 8, rows);
                    }
                    continue;
                }
                // An occupied cell holds rho > 0.
                self.mark_rows(8 * k, 8, rows);
                // Occupied lanes: [rho, m / w] (m * (1 / w), as the scalar code).
                let inv = _mm256_div_ps(one, w);
                let lanes = [
                    _mm256_blendv_ps(w, rho, occupied),
                    _mm256_blendv_ps(mx, _mm256_mul_ps(mx, inv), occupied),
                    _mm256_blendv_ps(my, _mm256_mul_ps(my, inv), occupied),
                    _mm256_blendv_ps(mz, _mm256_mul_ps(mz, inv), occupied),
                ];
                let u0 = _mm256_unpacklo_ps(lanes[0], lanes[1]);
                let u1 = _mm256_unpackhi_ps(lanes[0], lanes[1]);
                let u2 = _mm256_unpacklo_ps(lanes[2], lanes[3]);
                let u3 = _mm256_unpackhi_ps(lanes[2], lanes[3]);
                _mm256_storeu_ps(p, _mm256_shuffle_ps(u0, u2, 0x44));
                _mm256_storeu_ps(p.add(8), _mm256_shuffle_ps(u0, u2, 0xEE));
                _mm256_storeu_ps(p.add(16), _mm256_shuffle_ps(u1, u3, 0x44));
                _mm256_storeu_ps(p.add(24), _mm256_shuffle_ps(u1, u3, 0xEE));
                // Peaks: rho, and gamma (T rho) / rho; `max(x, acc)` keeps `acc` where
                // x is NaN, as f64::max does in the scalar code.
                max_rho = _mm256_max_ps(_mm256_and_ps(rho, occupied), max_rho);
                let c2 = _mm256_div_ps(_mm256_mul_ps(gm, _mm256_mul_ps(t, rho)), rho);
                max_c2 = _mm256_max_ps(_mm256_and_ps(c2, occupied), max_c2);
                // The thermal energy in cell order, as the scalar sum.
                _mm256_storeu_ps(w8.as_mut_ptr(), _mm256_permutevar8x32_ps(w, natural));
                _mm256_storeu_ps(rho8.as_mut_ptr(), rho_natural);
            }
            for (w, rho) in w8.iter().zip(&rho8) {
                if *w > 0.0 {
                    st.thermal += *w as f64 * self.cell_mass * self.eos.specific_energy(*rho);
                }
            }
        }
        let (mut peak_rho, mut peak_c2) = ([0.0f32; 8], [0.0f32; 8]);
        // SAFETY: two registers of 8 f32 into arrays of 8.
        unsafe {
            _mm256_storeu_ps(peak_rho.as_mut_ptr(), max_rho);
            _mm256_storeu_ps(peak_c2.as_mut_ptr(), max_c2);
        }
        for (r, c) in peak_rho.iter().zip(&peak_c2) {
            st.max_density = st.max_density.max(*r as f64);
            st.max_c2 = st.max_c2.max(*c as f64);
        }
        8 * blocks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slab of every kind of cell the pass meets: occupied (small to huge weights),
    /// empty, -0, and the damaged ones (NaN, infinite, negative weights), in a length
    /// that leaves a scalar tail; blocks without damaged cells take the vector path.
    fn slab(n: usize, damaged: bool) -> Vec<[f32; 4]> {
        let mut s = 0x9e37_79b9u32;
        let mut next = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            s
        };
        (0..n)
            .map(|i| {
                let r = next();
                let m = |k: u32| ((r >> k) & 0xff) as f32 / 37.0 - 3.0;
                let w = match r % 11 {
                    0..=3 => 0.0,
                    4 => -0.0,
                    5 => 3.0e37,
                    6 => 1.0e-30,
                    _ => (r >> 12) as f32 / 4096.0 + 0.01,
                };
                let w = match (damaged && i % 97 == 13, i % 3) {
                    (true, 0) => f32::NAN,
                    (true, 1) => f32::INFINITY,
                    (true, _) => -1.5,
                    _ => w,
                };
                if (600..900).contains(&i) || (1200..1300).contains(&i) && i != 1250 {
                    // Empty stretches (whole rows), one with a lone -0 weight.
                    [0.0, 0.0, 0.0, 0.0]
                } else if w > 0.0 || w.is_nan() {
                    [w, m(3) * w, m(9) * w, m(17) * w]
                } else {
                    [w, 0.0, 0.0, 0.0]
                }
            })
            .collect()
    }

    #[test]
    fn the_isothermal_vector_pass_gives_the_scalar_bits() {
        #[cfg(target_arch = "x86_64")]
        assert!(
            std::arch::is_x86_feature_detected!("avx2"),
            "this CPU has no AVX2: the vector pass cannot be tested here"
        );
        let pass = EosPass {
            eos: Eos::Isothermal { temperature: 0.37 },
            to_density: 12.5,
            cell_mass: 1.0e-6,
            // Not a multiple of 8: blocks straddle rows.
            row_len: 12,
        };
        for damaged in [false, true] {
            let n = 8 * 300 + 5;
            let mut gas = slab(n, damaged);
            let mut want = gas.clone();
            let (mut d, mut dw) = (vec![0.0f32; n], vec![0.0f32; n]);
            let (mut pr, mut pw) = (vec![0.0f32; n], vec![0.0f32; n]);
            let mut rows = vec![true; n.div_ceil(12)];
            gas[1250][0] = -0.0;
            want[1250][0] = -0.0;
            let got = pass.slab(&mut gas, &mut d, &mut pr, &mut rows);
            let mut st = Stats::default();
            for c in 0..n {
                pass.cell(&mut want[c], &mut dw[c], &mut pw[c], &mut st);
            }
            // Sound: every row with a bit set is flagged.
            let nonzero = |c: &[[f32; 4]]| c.iter().flatten().any(|v| v.to_bits() != 0);
            for (r, cells) in want.chunks(12).enumerate() {
                assert!(!nonzero(cells) || rows[r], "row {r} is not flagged");
            }
            // Tight to the granularity of the pass: a row is flagged only when a block
            // of eight it shares (or, in the tail, one of its cells) has a bit set.
            let mut want_rows = vec![false; rows.len()];
            let blocks = n / 8;
            for k in 0..blocks {
                if nonzero(&want[8 * k..8 * k + 8]) {
                    want_rows[8 * k / 12..=(8 * k + 7) / 12].fill(true);
                }
            }
            for c in 8 * blocks..n {
                if nonzero(&want[c..=c]) {
                    want_rows[c / 12] = true;
                }
            }
            assert_eq!(rows, want_rows, "row flags, damaged: {damaged}");
            let empty = want_rows.iter().filter(|r| !**r).count();
            assert!(empty >= 30, "{empty} empty rows: the flags are not tested");
            let bits = |v: &[[f32; 4]]| -> Vec<[u32; 4]> {
                v.iter().map(|c| c.map(f32::to_bits)).collect()
            };
            assert_eq!(bits(&gas), bits(&want), "cells, damaged: {damaged}");
            let b = |v: &[f32]| -> Vec<u32> { v.iter().map(|x| x.to_bits()).collect() };
            assert_eq!(b(&d), b(&dw), "density, damaged: {damaged}");
            assert_eq!(b(&pr), b(&pw), "pressure, damaged: {damaged}");
            let peak = if st.bad { f64::NAN } else { st.max_density };
            assert_eq!(
                got.0.to_bits(),
                peak.to_bits(),
                "peak density, damaged: {damaged}"
            );
            assert_eq!(
                got.1.to_bits(),
                st.thermal.to_bits(),
                "thermal, damaged: {damaged}"
            );
            assert_eq!(
                got.2.to_bits(),
                st.max_c2.to_bits(),
                "peak c^2, damaged: {damaged}"
            );
            assert_eq!(got.0.is_nan(), damaged, "a damaged slab reports a NaN peak");
        }
    }
}
