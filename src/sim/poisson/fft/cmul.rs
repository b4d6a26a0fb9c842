//! Element-wise complex products of the convolution: the twiddles of the half-line
//! transforms and the multiplication by the Green's function. Where the CPU has AVX,
//! four complex f32 per register, with the scalar code's IEEE operations (products,
//! then one add or subtract each, never fused; the two products of an imaginary part
//! are added in the other order, which IEEE addition does not distinguish), so the
//! bits are those of the scalar loops. LLVM left the scalar loops unvectorised (the
//! interleaved re/im layout).

use rustfft::num_complex::Complex32;

/// `out[j] = a[j] * w[j]`.
pub(super) fn twiddle(a: &[Complex32], w: &[Complex32], out: &mut [Complex32]) {
    let n = a.len().min(w.len()).min(out.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX is present (checked); every index read or written is below `n`,
        // the length of all three slices' common prefix; `out` does not overlap `a` or
        // `w` (an exclusive and two shared borrows).
        done = unsafe { avx::twiddle(a.as_ptr(), w.as_ptr(), out.as_mut_ptr(), n) };
    }
    for j in done..n {
        out[j] = a[j] * w[j];
    }
}

/// `acc[j] += a[j] * conj(w[j])`.
pub(super) fn add_twiddled_conj(acc: &mut [Complex32], a: &[Complex32], w: &[Complex32]) {
    let n = a.len().min(w.len()).min(acc.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        let p = acc.as_mut_ptr();
        // SAFETY: as in `twiddle`; `acc` is read and written at the same index only.
        done = unsafe { avx::add_twiddled_conj(p, p, a.as_ptr(), w.as_ptr(), n) };
    }
    for j in done..n {
        acc[j] += a[j] * w[j].conj();
    }
}

/// `out[j] = b[j] + a[j] * conj(w[j])` (`add_twiddled_conj` into another buffer).
pub(super) fn sum_twiddled_conj(
    b: &[Complex32],
    a: &[Complex32],
    w: &[Complex32],
    out: &mut [Complex32],
) {
    let n = a.len().min(w.len()).min(b.len()).min(out.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: as in `twiddle` (`out` overlaps none of the three inputs).
        done = unsafe {
            avx::add_twiddled_conj(b.as_ptr(), out.as_mut_ptr(), a.as_ptr(), w.as_ptr(), n)
        };
    }
    for j in done..n {
        out[j] = b[j] + a[j] * w[j].conj();
    }
}

/// `v[j] *= m[j]` (a real multiplier per complex value).
pub(super) fn scale(v: &mut [Complex32], m: &[f32]) {
    let n = v.len().min(m.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: as in `twiddle`.
        done = unsafe { avx::scale(v.as_mut_ptr(), m.as_ptr(), n) };
    }
    for j in done..n {
        v[j] *= m[j];
    }
}

/// `v[j] *= m[m.len() - 1 - j]` (`m` read backwards; `m` at least as long as `v`).
pub(super) fn scale_reversed(v: &mut [Complex32], m: &[f32]) {
    let n = v.len();
    assert!(
        m.len() >= n,
        "scale_reversed: {} multipliers for {n} values",
        m.len()
    );
    let m = &m[m.len() - n..];
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: as in `twiddle` (`m` has exactly `n` values now).
        done = unsafe { avx::scale_reversed(v.as_mut_ptr(), m.as_ptr(), n) };
    }
    for j in done..n {
        v[j] *= m[n - 1 - j];
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::{
        __m256, _mm_loadu_ps, _mm_shuffle_ps, _mm_unpackhi_ps, _mm_unpacklo_ps, _mm256_addsub_ps,
        _mm256_loadu_ps, _mm256_movehdup_ps, _mm256_moveldup_ps, _mm256_mul_ps, _mm256_permute_ps,
        _mm256_set_m128, _mm256_set1_ps, _mm256_storeu_ps, _mm256_xor_ps,
    };

    use rustfft::num_complex::Complex32;

    /// `(a.re w.re, a.im w.re)` and `(a.im w.im, a.re w.im)` of four complex values.
    #[inline]
    #[target_feature(enable = "avx")]
    fn products(a: __m256, w: __m256) -> (__m256, __m256) {
        let re = _mm256_mul_ps(a, _mm256_moveldup_ps(w));
        let swapped = _mm256_permute_ps(a, 0b1011_0001);
        (re, _mm256_mul_ps(swapped, _mm256_movehdup_ps(w)))
    }

    /// The first `n / 4 * 4` values of `super::twiddle`; returns that count.
    ///
    /// # Safety
    /// AVX is present; `a`, `w` readable and `out` writable for `n` values; `out`
    /// overlaps neither.
    #[target_feature(enable = "avx")]
    pub unsafe fn twiddle(
        a: *const Complex32,
        w: *const Complex32,
        out: *mut Complex32,
        n: usize,
    ) -> usize {
        let (a, w, out) = (a as *const f32, w as *const f32, out as *mut f32);
        let n4 = n / 4 * 4;
        for j in (0..n4).step_by(4) {
            // SAFETY: values j..j + 4 < n of each slice (the caller's bounds).
            unsafe {
                let (p, q) = products(_mm256_loadu_ps(a.add(2 * j)), _mm256_loadu_ps(w.add(2 * j)));
                // (a.re w.re - a.im w.im, a.im w.re + a.re w.im)
                _mm256_storeu_ps(out.add(2 * j), _mm256_addsub_ps(p, q));
            }
        }
        n4
    }

    /// The first `n / 4 * 4` values of `super::add_twiddled_conj` (`acc` both `b` and
    /// `out`) and `super::sum_twiddled_conj`: `out[j] = b[j] + a[j] conj(w[j])`;
    /// returns that count.
    ///
    /// # Safety
    /// AVX is present; `b`, `a`, `w` readable and `out` writable for `n` values; `out`
    /// overlaps `a` and `w` not at all and `b` only index for index (the same pointer).
    #[target_feature(enable = "avx")]
    pub unsafe fn add_twiddled_conj(
        b: *const Complex32,
        out: *mut Complex32,
        a: *const Complex32,
        w: *const Complex32,
        n: usize,
    ) -> usize {
        let (b, out, a, w) = (
            b as *const f32,
            out as *mut f32,
            a as *const f32,
            w as *const f32,
        );
        let sign = _mm256_set1_ps(-0.0);
        let n4 = n / 4 * 4;
        for j in (0..n4).step_by(4) {
            // SAFETY: values j..j + 4 < n of each pointer (the caller's bounds).
            unsafe {
                let (p, q) = products(_mm256_loadu_ps(a.add(2 * j)), _mm256_loadu_ps(w.add(2 * j)));
                // a conj(w) = (a.re w.re + a.im w.im, a.im w.re - a.re w.im): num-complex's
                // (a.re w.re - a.im (-w.im), a.re (-w.im) + a.im w.re), exactly.
                let prod = _mm256_addsub_ps(p, _mm256_xor_ps(q, sign));
                let sum = std::arch::x86_64::_mm256_add_ps(_mm256_loadu_ps(b.add(2 * j)), prod);
                _mm256_storeu_ps(out.add(2 * j), sum);
            }
        }
        n4
    }

    /// The first `n / 4 * 4` values of `super::scale_reversed` (for `m` of exactly `n`
    /// values); returns that count.
    ///
    /// # Safety
    /// AVX is present; `v` readable and writable and `m` readable for `n` values.
    #[target_feature(enable = "avx")]
    pub unsafe fn scale_reversed(v: *mut Complex32, m: *const f32, n: usize) -> usize {
        let v = v as *mut f32;
        let n4 = n / 4 * 4;
        for j in (0..n4).step_by(4) {
            // SAFETY: values j..j + 4 < n of `v`, and n - 4 - j .. n - j of `m`.
            unsafe {
                let q = _mm_loadu_ps(m.add(n - 4 - j));
                // (m[n-1-j], m[n-2-j], m[n-3-j], m[n-4-j])
                let r = _mm_shuffle_ps(q, q, 0b0001_1011);
                let pairs = _mm256_set_m128(_mm_unpackhi_ps(r, r), _mm_unpacklo_ps(r, r));
                let x = _mm256_mul_ps(_mm256_loadu_ps(v.add(2 * j)), pairs);
                _mm256_storeu_ps(v.add(2 * j), x);
            }
        }
        n4
    }

    /// The first `n / 4 * 4` values of `super::scale`; returns that count.
    ///
    /// # Safety
    /// AVX is present; `v` readable and writable and `m` readable for `n` values.
    #[target_feature(enable = "avx")]
    pub unsafe fn scale(v: *mut Complex32, m: *const f32, n: usize) -> usize {
        let v = v as *mut f32;
        let n4 = n / 4 * 4;
        for j in (0..n4).step_by(4) {
            // SAFETY: values j..j + 4 < n of each slice (the caller's bounds).
            unsafe {
                let q = _mm_loadu_ps(m.add(j));
                let pairs = _mm256_set_m128(_mm_unpackhi_ps(q, q), _mm_unpacklo_ps(q, q));
                let x = _mm256_mul_ps(_mm256_loadu_ps(v.add(2 * j)), pairs);
                _mm256_storeu_ps(v.add(2 * j), x);
            }
        }
        n4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values that exercise every sign, zeros of both signs, subnormals and large
    /// magnitudes, in a length that leaves a scalar remainder.
    fn values(seed: u32, n: usize) -> Vec<Complex32> {
        let special = [0.0, -0.0, 1e-40, -3.5e-39, 1.0, -2.5, 3.0e30, -7.0e-20];
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            if s.is_multiple_of(7) {
                special[(s >> 8) as usize % special.len()]
            } else {
                (s >> 8) as f32 / (1 << 23) as f32 - 1.0
            }
        };
        (0..n).map(|_| Complex32::new(next(), next())).collect()
    }

    fn bits(v: &[Complex32]) -> Vec<(u32, u32)> {
        v.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
    }

    #[test]
    fn the_vector_products_give_the_scalar_bits() {
        // Without AVX both sides are the scalar loop: a pass would be a skip counted as a
        // pass. The CI machine has AVX, so this is an error there.
        #[cfg(target_arch = "x86_64")]
        assert!(
            std::arch::is_x86_feature_detected!("avx"),
            "this CPU has no AVX: the vector products cannot be tested here"
        );
        let n = 1031;
        let (a, w) = (values(1, n), values(2, n));
        let mut out = vec![Complex32::new(0.0, 0.0); n];
        twiddle(&a, &w, &mut out);
        let expect: Vec<_> = a.iter().zip(&w).map(|(a, w)| a * w).collect();
        assert_eq!(bits(&out), bits(&expect));

        let mut acc = values(3, n);
        let expect: Vec<_> = acc
            .iter()
            .zip(a.iter().zip(&w))
            .map(|(s, (a, w))| s + a * w.conj())
            .collect();
        let before = acc.clone();
        add_twiddled_conj(&mut acc, &a, &w);
        assert_eq!(bits(&acc), bits(&expect));
        let mut out = vec![Complex32::new(0.0, 0.0); n];
        sum_twiddled_conj(&before, &a, &w, &mut out);
        assert_eq!(bits(&out), bits(&expect));

        let m: Vec<f32> = values(4, n).iter().map(|c| c.re).collect();
        let mut v = a.clone();
        scale(&mut v, &m);
        let expect: Vec<_> = a.iter().zip(&m).map(|(a, m)| a * m).collect();
        assert_eq!(bits(&v), bits(&expect));

        // Backwards, with a longer `m` (its last `n` values are used).
        let long: Vec<f32> = values(5, n + 3).iter().map(|c| c.im).collect();
        let mut v = a.clone();
        scale_reversed(&mut v, &long);
        let expect: Vec<_> = a
            .iter()
            .enumerate()
            .map(|(j, a)| a * long[n + 3 - 1 - j])
            .collect();
        assert_eq!(bits(&v), bits(&expect));
    }
}
