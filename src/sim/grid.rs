//! The uniform periodic grid: shape, cell size and indexing.

/// Shape of the N_x x N_y x N_z grid with one cell size h on every axis.
///
/// Cell (i, j, k) covers `[i h, (i+1) h) x [j h, (j+1) h) x [k h, (k+1) h)`; storage is
/// x-major (`k` fastest), so an x-slab (`ny * nz` cells) is contiguous.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridShape {
    /// Cells along x, y, z.
    pub cells: [usize; 3],
    /// Cell size h (code length).
    pub cell_size: f32,
}

impl GridShape {
    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.cells[0] * self.cells[1] * self.cells[2]
    }

    /// True for a grid without cells (never produced by a validated preset).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Cells in one x-slab.
    pub fn slab_len(&self) -> usize {
        self.cells[1] * self.cells[2]
    }

    /// Flat index of cell (i, j, k).
    #[inline(always)]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.cells[1] + j) * self.cells[2] + k
    }

    /// Box side lengths (n_d h).
    pub fn box_lengths(&self) -> [f32; 3] {
        self.cells.map(|n| n as f32 * self.cell_size)
    }

    /// Cell volume h^3.
    pub fn cell_volume(&self) -> f32 {
        self.cell_size * self.cell_size * self.cell_size
    }

    /// NGP cell index of a position in `[0, L)`; positions that round to L land in the
    /// last cell.
    #[inline(always)]
    pub fn cell_of(&self, x: f32, y: f32, z: f32) -> usize {
        let inv_h = 1.0 / self.cell_size;
        let c = |v: f32, n: usize| ((v * inv_h) as usize).min(n - 1);
        self.index(
            c(x, self.cells[0]),
            c(y, self.cells[1]),
            c(z, self.cells[2]),
        )
    }
}

/// Wraps `i` in `[-n, 2n)` into `[0, n)`.
#[inline(always)]
pub(crate) fn wrap(i: isize, n: usize) -> usize {
    let n = n as isize;
    (if i < 0 {
        i + n
    } else if i >= n {
        i - n
    } else {
        i
    }) as usize
}

/// The shortest periodic image of the separation `d` in a box of side `side`: `d`
/// shifted by a whole number of sides into `[-side/2, side/2]`. Interpolating between
/// two states along it moves a particle the short way across the periodic boundary
/// (the live show's keyframes and snapshot playback both use it).
pub fn minimum_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}
