//! The field beyond the outermost level: the monopole and quadrupole of its mass about
//! its centre of mass, Phi = -G (M / r + x.Q.x / (2 r^5)).

use super::Level;

/// Monopole and quadrupole of a mass distribution about its centre of mass.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Multipole {
    mass: f64,
    centre: [f64; 3],
    /// Traceless quadrupole sum m (3 x_i x_j - r^2 delta_ij) about `centre`.
    quadrupole: [[f64; 3]; 3],
}

impl Multipole {
    /// `[a_x, a_y, a_z, Phi]` at `p`: Phi = -G (M / r + x.Q.x / (2 r^5)).
    pub(super) fn field_at(&self, g: f64, p: [f32; 3]) -> [f32; 4] {
        let x: [f64; 3] = std::array::from_fn(|d| p[d] as f64 - self.centre[d]);
        let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        if r2 == 0.0 || self.mass == 0.0 {
            return [0.0; 4];
        }
        let r = r2.sqrt();
        let q = &self.quadrupole;
        let qx: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| q[i][j] * x[j]).sum());
        let xqx: f64 = (0..3).map(|i| x[i] * qx[i]).sum();
        let (r3, r5, r7) = (r2 * r, r2 * r2 * r, r2 * r2 * r2 * r);
        let a: [f64; 3] = std::array::from_fn(|i| {
            g * (-self.mass * x[i] / r3 + qx[i] / r5 - 2.5 * xqx * x[i] / r7)
        });
        let phi = -g * (self.mass / r + 0.5 * xqx / r5);
        [a[0] as f32, a[1] as f32, a[2] as f32, phi as f32]
    }
}

impl Multipole {
    /// The monopole and quadrupole of `level`'s mass (the outermost level's; nothing
    /// without levels).
    pub(super) fn of_level(level: Option<&Level>) -> Self {
        let Some(level) = level else {
            return Self::default();
        };
        let h = level.shape.cell_size as f64;
        let volume = h * h * h;
        let [nx, ny, nz] = level.shape.cells;
        let centre_of = |i: usize, j: usize, k: usize| -> [f64; 3] {
            [
                level.origin[0] as f64 + (i as f64 + 0.5) * h,
                level.origin[1] as f64 + (j as f64 + 0.5) * h,
                level.origin[2] as f64 + (k as f64 + 0.5) * h,
            ]
        };
        let (mut mass, mut first) = (0.0f64, [0.0f64; 3]);
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    let m = level.all[level.shape.index(i, j, k)] as f64 * volume;
                    let c = centre_of(i, j, k);
                    mass += m;
                    for d in 0..3 {
                        first[d] += m * c[d];
                    }
                }
            }
        }
        if mass <= 0.0 {
            return Multipole::default();
        }
        let centre = first.map(|f| f / mass);
        let mut quadrupole = [[0.0f64; 3]; 3];
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    let m = level.all[level.shape.index(i, j, k)] as f64 * volume;
                    if m == 0.0 {
                        continue;
                    }
                    let c = centre_of(i, j, k);
                    let x: [f64; 3] = std::array::from_fn(|d| c[d] - centre[d]);
                    let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
                    for a in 0..3 {
                        for b in 0..3 {
                            let delta = if a == b { r2 } else { 0.0 };
                            quadrupole[a][b] += m * (3.0 * x[a] * x[b] - delta);
                        }
                    }
                }
            }
        }
        Multipole {
            mass,
            centre,
            quadrupole,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quadrupole_field_is_minus_the_gradient_of_its_potential() {
        let m = Multipole {
            mass: 1.3,
            centre: [0.1, -0.2, 0.3],
            quadrupole: [[0.4, 0.1, -0.05], [0.1, -0.1, 0.2], [-0.05, 0.2, -0.3]],
        };
        let p = [2.0f32, 1.5, -1.0];
        let f = m.field_at(1.0, p);
        for d in 0..3 {
            let e = 1e-2f32;
            let (mut a, mut b) = (p, p);
            a[d] += e;
            b[d] -= e;
            let numeric = -(m.field_at(1.0, a)[3] - m.field_at(1.0, b)[3]) / (2.0 * e);
            assert!(
                (numeric - f[d]).abs() < 1e-4 * f[d].abs().max(1e-2),
                "{d}: {numeric} vs {}",
                f[d]
            );
        }
    }
}
