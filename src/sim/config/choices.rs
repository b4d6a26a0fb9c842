//! The named choices of a preset (`model`, `kernel`, `boundary`, `surface`, ...): each
//! an enum whose serde name (presets) is its strum name (CLI flags, run tags, CSV
//! columns), snake_case.

use serde::{Deserialize, Serialize};
use strum::{EnumString, IntoStaticStr, VariantArray};

/// Which physics: gravity only, or gravity plus gas pressure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// Pressureless (stars, collisionless gas): eqs. (1)-(9).
    Kinetic,
    /// Isothermal gas, p = T rho (eqs. (10)-(16), gamma = 1).
    Isothermal,
    /// Adiabatic gas, p = S rho^gamma.
    Adiabatic,
    /// Ideal gas with an energy equation: every particle carries its entropy function
    /// A = p / rho^gamma, the flux's dissipation heats it (`docs/method.md`).
    Ideal,
}

/// Mass-assignment kernel; forces are interpolated back with the same kernel.
#[derive(
    Clone,
    Copy,
    Default,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    IntoStaticStr,
    EnumString,
    VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case", ascii_case_insensitive)]
pub enum KernelKind {
    /// Nearest grid point (the paper's eq. 5).
    #[default]
    Ngp,
    /// Cloud in cell (linear).
    Cic,
    /// Triangular-shaped cloud (quadratic).
    Tsc,
}

/// Green's function of the FFT Poisson solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GreenKind {
    /// The paper's eq. (6): inverse of the compact 27-point Laplacian (sign corrected).
    Paper27,
    /// The continuum -4 pi G / k^2.
    Continuous,
}

/// Boundary condition of the gravity solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Periodic box (the paper's choice); the mean density does not gravitate.
    Periodic,
    /// Isolated system in vacuum (zero-padded FFT with -G/r); particles that leave the
    /// grid are not wrapped (see `docs/method.md`).
    Isolated,
}

/// Pressure on the coarse levels around an isolated grid (`simulation.levels`).
#[derive(
    Clone,
    Copy,
    Default,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    IntoStaticStr,
    EnumString,
    VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case", ascii_case_insensitive)]
pub enum LevelPressure {
    /// None: gas off the simulation grid is pressureless, and the grid's face is a
    /// vacuum surface for its own gas (the default: measured closest to a grid with
    /// no face at the automatic level cells, 8 fine cells at level 1; `docs/method.md`).
    #[default]
    None,
    /// The first-order acoustic flux on every coarse level, from the density and
    /// momentum of all the gas the level holds (the finer levels' by restriction), with
    /// a vacuum surface and a density floor for sparse cells, and the fine grid's face
    /// seeing the gas just outside it. Closer than `none` where level 1's cells are
    /// twice the fine grid's; at the automatic 8 fine cells it piles gas up just
    /// outside the face (`docs/method.md`).
    Flux,
}

/// Pressure at a face with an empty cell on one side (the cloud's surface).
#[derive(
    Clone,
    Copy,
    Default,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    IntoStaticStr,
    EnumString,
    VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case", ascii_case_insensitive)]
pub enum Surface {
    /// No pressure through a face touching an empty cell: the face forces telescope and
    /// momentum is conserved to round-off.
    #[default]
    Vacuum,
    /// The paper's eq. (14) as printed, with the empty cell entering as rho = 0, u = 0,
    /// p = 0: the face carries p_L / 2 plus a velocity term that drags the edge gas.
    /// Momentum is not conserved (`docs/method.md`).
    Literal,
}

/// How the gas state is carried from cell centres to faces for the pressure flux.
#[derive(
    Clone,
    Copy,
    Default,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    IntoStaticStr,
    EnumString,
    VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case", ascii_case_insensitive)]
pub enum Reconstruction {
    /// Piecewise constant: the cell values themselves (the paper's first-order flux).
    #[default]
    Constant,
    /// Piecewise linear with a slope limiter (`limiter`), second order in smooth flow.
    Linear,
}

/// Slope limiter of the linear reconstruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Limiter {
    /// minmod(a, b): the most diffusive TVD limiter.
    Minmod,
    /// van Leer's harmonic mean 2ab / (a + b) (ab > 0).
    VanLeer,
    /// Monotonized central: minmod((a + b)/2, 2a, 2b), the least diffusive.
    Mc,
}

/// What each particle of the ideal gas carries (`docs/method.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdealVariable {
    /// The entropy function A = p / rho^gamma: it only ever grows (by the flux's
    /// dissipation), exactly; the energy is conserved up to the discretisation error of
    /// the pressure work against the grid density.
    Entropy,
    /// The specific internal energy u, changed by the work of the face pressures (the
    /// conservative `P* u*` energy flux): total energy is conserved up to the time-step
    /// error; a particle's entropy is not followed exactly.
    Energy,
}

/// Which initial conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialKind {
    /// Uniform sphere with rotation and velocity dispersion (the paper's problem).
    RotatingSphere,
    /// Uniform sphere at rest (rotation and dispersion ignored).
    ColdSphere,
    /// Uniform medium with a plane-wave perturbation along x, quiet (lattice) start.
    PlaneWave,
    /// Periodic shock tube along x: `density`, `pressure` for 1/4 <= x/L < 3/4,
    /// `density_right`, `pressure_right` elsewhere, at rest (two mirror-image Riemann
    /// problems; `model = "ideal"`).
    ShockTube,
    /// Sedov point explosion: a uniform lattice of `density` and `pressure`, with
    /// `energy` given to the particles within `radius` of the centre (`model = "ideal"`).
    Sedov,
}

/// Rotation of the sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rotation {
    /// Rigid rotation about z with Omega = sqrt(G M / R^3) (Keplerian speed at the edge).
    Keplerian,
    /// No rotation.
    None,
}

/// How the dispersion `delta` is read.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    IntoStaticStr,
    EnumString,
    VariantArray,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case", ascii_case_insensitive)]
pub enum DispersionMode {
    /// 1D Gaussian sigma = delta (code velocity units; the circular speed at the
    /// edge of the paper's sphere is 1).
    Absolute,
    /// sigma = delta times the local rotation speed Omega * sqrt(x^2 + y^2).
    Relative,
}

/// Velocity field of the plane wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WaveMode {
    /// Velocity of a wave travelling towards +x at the linear-theory phase speed.
    Traveling,
    /// At rest (a standing wave: two travelling waves).
    Standing,
    /// The Jeans growing mode (requires k below k_J; otherwise an error).
    Growing,
}
