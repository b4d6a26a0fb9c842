//! The convolution of a zero-padded [`Fft3`] (the isolated solver): the same line
//! transforms as the general path, in an order that keeps the arrays between the passes
//! at the size of the unpadded block.
//!
//! The general path's pass A transforms along z and y, so its array `b` holds the padded
//! y axis (`2h` rows per kz), and pass B hands pass C the padded y axis too. Here:
//! - A, per x-slab (x < h_x): real transform along z of every line, blocked transpose
//!   to `b = [x][kz][y]`, y < h_y: the non-zero half of the padded y axis only.
//! - B, per kz-plane: gather `[x][y]` from `b` (contiguous rows), half-line transform
//!   along y, transpose to `[y][x]`, half-line transform along x, multiply by the
//!   Green's function, inverse along x, transpose back, inverse along y, keep y < h_y
//!   into `d = [kz][x][y]`, x < h_x. Both transposes are in cache (the plane is 1 MB at
//!   128^3).
//! - C, per x-slab: as the general path (transpose to `[y][kz]`, inverse real
//!   transform along z, the wanted block into the output).
//!
//! `b` and `d` are half the size of the general path's (17 MB each at 128^3, not
//! 34 MB), so the solve moves 68 MB less through memory. Each line meets the same plan
//! on the same values as before, so the bits are those of the general path's order.

use std::time::Instant;

use rayon::prelude::*;

use super::{Fft3, PassClock, PoissonTimes, cmul, group_len, huge_zeroed, transpose};

impl Fft3 {
    /// [`Fft3::convolve`] of a [`Fft3::padded`] transform: `input` and `output` are the
    /// `h_x x h_y x extent[2]` blocks at the origin.
    pub(super) fn convolve_padded(
        &mut self,
        input: &[f32],
        extent_in: [usize; 3],
        table: &[f32],
        output: &mut [f32],
        extent_out: [usize; 3],
    ) -> PoissonTimes {
        let [nx, ny, nz] = self.n;
        let nzc = self.nzc;
        let [ex, ey, ez] = extent_in;
        let [ox, oy, oz] = extent_out;
        let [hx, hy] = [0, 1].map(|d| self.half.as_ref().map_or(0, |half| half[d].h));
        assert!(
            hx > 0 && ex == hx && ey == hy && ox == hx && oy == hy,
            "a padded transform convolves blocks of half its size"
        );
        assert!(ez <= nz && oz <= nz && input.len() == ex * ey * ez);
        assert!(output.len() == ox * oy * oz && table.len() == self.table_len());
        // Buffers for passes A and B (before `half` is borrowed); pass C makes its own.
        let groups = [ex, nzc].map(|n| n.div_ceil(group_len(n)));
        self.ensure_work(groups[0].max(groups[1]));
        let t0 = Instant::now();

        // Pass A, per x-slab: z, then the slab to [kz][y], y below h_y only.
        self.forward_zy(input, extent_in, ey, false);
        let t1 = Instant::now();

        // Pass B, per kz-plane: y, x, multiply, inverse x, inverse y.
        let plane = ox * oy;
        if self.d.len() < nzc * plane {
            self.d = huge_zeroed(nzc * plane);
        }
        let clock = PassClock::default();
        let group = group_len(nzc);
        let b = &self.b;
        let Some([half_x, half_y]) = self.half.as_ref() else {
            unreachable!("checked above")
        };
        self.d[..nzc * plane]
            .par_chunks_mut(group * plane)
            .zip(table.par_chunks(group * (hy + 1) * (hx + 1)))
            .zip(self.work.par_iter_mut())
            .enumerate()
            .for_each(|(g, ((planes, greens), w))| {
                let (c, e, scratch) = (&mut w.c, &mut w.e[..ex * ny], &mut w.scratch);
                let planes = planes.chunks_exact_mut(plane);
                let greens = greens.chunks_exact((hy + 1) * (hx + 1));
                for (j, (d, green)) in planes.zip(greens).enumerate() {
                    let kz = g * group + j;
                    let s0 = Instant::now();
                    for (x, row) in e.chunks_exact_mut(ny).enumerate() {
                        let at = (x * nzc + kz) * ey;
                        row[..ey].copy_from_slice(&b[at..at + ey]);
                    }
                    half_y.split(e);
                    half_y.forward.process_with_scratch(e, scratch);
                    transpose(e, ny, ex, ny, c, nx);
                    half_x.split(c);
                    half_x.forward.process_with_scratch(c, scratch);
                    let s1 = Instant::now();
                    for (pos, row) in c.chunks_exact_mut(nx).enumerate() {
                        // Row `pos` holds mode ky = 2k + p (parity order); its
                        // multipliers are those of |ky|.
                        let ky = 2 * (pos % hy) + pos / hy;
                        let my = ky.min(ny - ky);
                        fold_x(row, &green[my * (hx + 1)..(my + 1) * (hx + 1)]);
                    }
                    let s2 = Instant::now();
                    half_x.inverse.process_with_scratch(c, scratch);
                    half_x.merge(c);
                    transpose(c, nx, ny, ox, e, ny);
                    half_y.inverse.process_with_scratch(e, scratch);
                    // The wanted y < h_y straight into `d` (oy = h_y).
                    half_y.merge_into(e, d);
                    clock.record([s0, s1, s2, Instant::now()]);
                }
            });

        // Pass C, per x-slab of the output: as the general path, from the compact `d`.
        let t2 = Instant::now();
        self.inverse_z(oy, output, extent_out);
        clock.times([t0, t1, t2, Instant::now()])
    }
}

/// Multiplies a parity-ordered line of `2h` modes (`[even | odd]`, mode `2k + p` at
/// `p h + k`) by its folded table row (`Fft3::padded_table`: the even modes `2j`,
/// `j <= h/2`, then the odd modes `2j + 1`, `j < ceil(h/2)`). Mode `2k` takes the
/// multiplier of `2 min(k, h - k)` and mode `2k + 1` that of `2 min(k, h - 1 - k) + 1`:
/// each half reads its part of the row forwards, then backwards.
fn fold_x(line: &mut [rustfft::num_complex::Complex32], row: &[f32]) {
    let h = line.len() / 2;
    let (even, odd) = line.split_at_mut(h);
    let (te, to) = row.split_at(h / 2 + 1);
    let (fe, fo) = (te.len(), to.len());
    cmul::scale(&mut even[..fe], te);
    cmul::scale_reversed(&mut even[fe..], &te[1..h - fe + 1]);
    cmul::scale(&mut odd[..fo], to);
    cmul::scale_reversed(&mut odd[fo..], &to[..h - fo]);
}
