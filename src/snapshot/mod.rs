//! Snapshots in the GADGET-4 / SWIFT HDF5 layout: restart files of this simulation and
//! playback of snapshot sequences written by GADGET-4, SWIFT, AREPO (or h5py).
//!
//! - [`write_snapshot`]: one file per snapshot, written to a temporary name and renamed,
//!   with `Header`, `PartType0/{Coordinates, Velocities, Masses, ParticleIDs, Density}` and
//!   the group [`VPLANET_GROUP`] that makes the file a complete restart file.
//! - [`read_restart`]: the preset and the [`crate::sim::Checkpoint`] back from such a file;
//!   [`crate::sim::Simulation::restore`] then continues bit-identically.
//! - [`read_snapshot`]: any GADGET-style snapshot, one or several files
//!   (`snap_000.0.hdf5`, `snap_000.1.hdf5`, ...), particle types 0..=5, with a
//!   deterministic [`Subsample`] for big files.
//! - [`write_ics`]: the initial conditions of a preset for SWIFT or GADGET-4 (their IC
//!   layout, a parameter file, a README; docs/big-runs.md).
//! - [`Playback`]: a sequence of snapshots as positions at any time (interpolated between
//!   consecutive snapshots, matched by `ParticleIDs`); [`SnapshotSource`] is the
//!   exporter's [`crate::export::FrameSource`] over it.
//!
//! See docs/snapshots.md for the layout, the conventions and the choices made.

use std::path::PathBuf;

mod error;
mod ics;
mod playback;
mod read;
mod write;

pub use error::SnapshotError;
pub use ics::{
    IC_FILE_NAME, IcCode, IcFiles, IcFrame, IcOptions, README_NAME, RESOLUTION_ETA,
    SWIFT_ISOTHERMAL_GAMMA, check_ics_preset, gadget4_config, gadget4_param, gas_state, ic_frame,
    readme, swift_yml, write_ics,
};
pub use playback::{
    DEFAULT_PARTICLE_BUDGET, Playback, PlaybackFrame, PlaybackOptions, SnapshotSource,
    type_color_coordinate,
};
pub use read::{
    IC_GROUP, IcProvenance, PartTypeData, ReadOptions, RestartState, Snapshot, find_snapshots,
    read_header, read_ic_provenance, read_restart, read_snapshot, snapshot_files,
};
pub use write::{WriteOptions, snapshot_file_name, write_snapshot, write_snapshot_at};

/// Number of GADGET particle types (`PartType0` ..= `PartType5`).
pub const NUM_TYPES: usize = 6;
/// GADGET particle type of gas.
pub const TYPE_GAS: u8 = 0;
/// GADGET particle type of (high-resolution) dark matter.
pub const TYPE_DARK_MATTER: u8 = 1;
/// GADGET particle type of stars.
pub const TYPE_STARS: u8 = 4;
/// The group holding this project's own restart data.
pub const VPLANET_GROUP: &str = "VirtualPlanetarium";
/// Version of the [`VPLANET_GROUP`] contents. 2: snapshots at output times between
/// steps (`OutputTime`, `StepCoordinates`); version 1 files (always at a step's time)
/// are read as before. 3: the ideal gas's per-particle `ThermalState` and
/// `ThermalVariable` (and `PartType0/InternalEnergy`); older files of ideal-gas runs
/// cannot be restarted (they lack it), those of the other models read as before.
pub const FORMAT_VERSION: u32 = 3;

/// Gravitational constant, cgs (cm^3 g^-1 s^-2).
pub const G_CGS: f64 = 6.674_30e-8;
/// One parsec in cm.
pub const PARSEC_CM: f64 = 3.085_677_581e18;
/// One solar mass in g.
pub const SOLAR_MASS_G: f64 = 1.988_92e33;

/// The unit system of a snapshot (GADGET names: `UnitLength_in_cm`, `UnitMass_in_g`,
/// `UnitVelocity_in_cm_per_s`). The time unit is length / velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// Code length unit in cm.
    pub length_cm: f64,
    /// Code mass unit in g.
    pub mass_g: f64,
    /// Code velocity unit in cm/s.
    pub velocity_cm_per_s: f64,
}

impl Units {
    /// The units this simulation writes: it is dimensionless with G = 1, so one length
    /// and one mass unit fix the velocity unit `sqrt(G M / L)`. Defaults: 1 pc, 1 Msun
    /// (velocity unit 65.6 m/s, time unit 14.9 Myr).
    pub fn gravity_one(length_cm: f64, mass_g: f64) -> Self {
        Self {
            length_cm,
            mass_g,
            velocity_cm_per_s: (G_CGS * mass_g / length_cm).sqrt(),
        }
    }

    /// Code time unit in seconds.
    pub fn time_s(&self) -> f64 {
        self.length_cm / self.velocity_cm_per_s
    }

    /// Whether all three are finite and positive.
    pub fn is_valid(&self) -> bool {
        [self.length_cm, self.mass_g, self.velocity_cm_per_s]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0)
    }
}

impl Default for Units {
    fn default() -> Self {
        Self::gravity_one(PARSEC_CM, SOLAR_MASS_G)
    }
}

/// The `Header` group of a snapshot file.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Particles of each type in this file.
    pub num_part_this_file: [u64; NUM_TYPES],
    /// Particles of each type in the whole snapshot (all files; `NumPart_Total` plus
    /// `NumPart_Total_HighWord << 32` where the latter is present).
    pub num_part_total: [u64; NUM_TYPES],
    /// Mass of every particle of a type; 0: per-particle `Masses` in the file.
    pub mass_table: [f64; NUM_TYPES],
    /// Simulation time (the scale factor in cosmological runs).
    pub time: f64,
    /// Redshift (0 where absent).
    pub redshift: f64,
    /// Box sides (`BoxSize` scalar in GADGET, three values in SWIFT; 0: not periodic).
    pub box_size: [f64; 3],
    /// Files of this snapshot.
    pub num_files_per_snapshot: u32,
    /// Units from the file's attributes (`Header`, then `Parameters` (GADGET-4), then
    /// `Units` (SWIFT)), where present.
    pub units: Option<Units>,
    /// Whether the file says its box is periodic: SWIFT's `Parameters` attribute
    /// `InitialConditions:periodic`, or `VirtualPlanetariumICs/Periodic` of `vplanet ics`;
    /// `None` where neither is present (then a positive `BoxSize` means periodic).
    pub periodic: Option<bool>,
    /// Where [`Self::time`] came from.
    pub time_source: TimeSource,
}

/// Where a header's time came from.
#[derive(Clone, Debug, PartialEq)]
pub enum TimeSource {
    /// `Header/Time`.
    Header,
    /// No `Header/Time` (initial conditions written for SWIFT, which takes its start
    /// time from the parameter file): the start time of this parameter file beside it
    /// (`time_begin` of SWIFT's YAML, `TimeBegin` of GADGET's `param.txt`).
    ParameterFile(PathBuf),
    /// No `Header/Time` and no parameter file beside it: read as t = 0.
    Zero,
}

impl Header {
    /// Total particles of the types in `types`.
    pub fn total_of(&self, types: &[u8]) -> u64 {
        types
            .iter()
            .filter_map(|&t| self.num_part_total.get(usize::from(t)))
            .sum()
    }
}

/// A deterministic subsample by particle ID: a particle is kept when
/// `splitmix64(id) < keep_below`. The same IDs are kept in every snapshot of a
/// sequence, so interpolation by ID stays consistent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Subsample {
    /// Hash threshold (`u64::MAX`: keep all).
    pub keep_below: u64,
}

impl Subsample {
    /// Keep every particle.
    pub const ALL: Self = Self {
        keep_below: u64::MAX,
    };

    /// Keeps about `budget` of `total` particles.
    pub fn for_budget(budget: u64, total: u64) -> Self {
        if total <= budget {
            return Self::ALL;
        }
        let fraction = budget as f64 / total as f64;
        Self {
            keep_below: (fraction * u64::MAX as f64) as u64,
        }
    }

    /// Whether every particle is kept.
    pub fn keeps_all(&self) -> bool {
        self.keep_below == u64::MAX
    }

    /// Whether the particle `id` is kept.
    pub fn keeps(&self, id: u64) -> bool {
        self.keeps_all() || splitmix64(id) < self.keep_below
    }
}

/// The SplitMix64 finaliser: a well-mixed 64-bit hash of a particle ID.
pub fn splitmix64(id: u64) -> u64 {
    let mut z = id.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
