//! The names of a run's choices: the code behind its data, the readings, kernels,
//! surfaces and reconstructions as tags, CSVs, flags and preset overrides spell them,
//! and the run tag read back into its [`RunSpec`].

use strum::VariantArray;

use super::{DEFAULT_SEED, PAPER_BOX, RunSpec};
use crate::sim::config::{DispersionMode, KernelKind, Reconstruction, Surface};

/// The code behind a run's data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RunCode {
    /// This simulation (`vplanet reproduce` ran it).
    #[default]
    Vplanet,
    /// SWIFT's snapshots of initial conditions from `vplanet ics --for swift`.
    Swift,
    /// GADGET-4's snapshots of initial conditions from `vplanet ics --for gadget4`.
    Gadget4,
}

impl RunCode {
    /// The tag suffix and `--code` value (`vplanet` adds no suffix).
    pub fn name(self) -> &'static str {
        match self {
            Self::Vplanet => "vplanet",
            Self::Swift => "swift",
            Self::Gadget4 => "gadget4",
        }
    }

    /// The code named `name` (`vplanet`, `swift`, `gadget4`).
    pub fn parse(name: &str) -> Option<Self> {
        [Self::Vplanet, Self::Swift, Self::Gadget4]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

// The names below are the ones serde reads in presets (`snake_case`, the same rule strum
// applies to the same variants; `tests` below checks the two agree for every variant).

/// The name of a reading of delta in run tags, CSVs, flags and preset overrides.
pub fn reading_name(reading: DispersionMode) -> &'static str {
    reading.into()
}

/// The reading named `name` (as [`reading_name`] writes it; case-insensitive).
pub fn parse_reading(name: &str) -> Option<DispersionMode> {
    name.trim().parse().ok()
}

/// The name of a kernel in run tags, CSVs, flags and preset overrides.
pub fn kernel_name(kernel: KernelKind) -> &'static str {
    kernel.into()
}

/// The name of a surface flux, as `simulation.surface` spells it.
pub fn surface_name(surface: Surface) -> &'static str {
    surface.into()
}

/// The surface flux named `name` (as [`surface_name`] writes it; case-insensitive).
pub fn parse_surface(name: &str) -> Option<Surface> {
    name.trim().parse().ok()
}

/// The name of a reconstruction, as `simulation.reconstruction` spells it.
pub fn reconstruction_name(r: Reconstruction) -> &'static str {
    r.into()
}

/// The reconstruction named `name` (as [`reconstruction_name`] writes it;
/// case-insensitive).
pub fn parse_reconstruction(name: &str) -> Option<Reconstruction> {
    name.trim().parse().ok()
}

/// The kernel named `name` (as [`kernel_name`] writes it; case-insensitive).
pub fn parse_kernel(name: &str) -> Option<KernelKind> {
    name.trim().parse().ok()
}

/// The allowed names of an enum's variants, for error messages: "a, b or c".
pub fn allowed_names<T: VariantArray + Copy + Into<&'static str>>() -> String {
    let names: Vec<&'static str> = T::VARIANTS.iter().map(|&v| v.into()).collect();
    crate::words::or_list(&names)
}

/// Parses a run directory name written by [`RunSpec::tag`] (the end time and snapshot
/// interval are not in the name: they are set from the run's data by [`discover`]).
pub fn parse_tag(tag: &str) -> Option<RunSpec> {
    let mut it = tag.split('-');
    let reading = parse_reading(it.next()?)?;
    let delta = it.next()?.strip_prefix('d')?.parse().ok()?;
    let particles = it.next()?.strip_prefix('n')?.parse().ok()?;
    let kernel = parse_kernel(it.next()?)?;
    let grid = it.next()?.strip_prefix('g')?.parse().ok()?;
    let mut rest: Vec<&str> = it.collect();
    let code = match rest.last().and_then(|t| RunCode::parse(t)) {
        Some(c) if c != RunCode::Vplanet => {
            rest.pop();
            c
        }
        _ => RunCode::Vplanet,
    };
    let seed = match rest.last().and_then(|t| t.strip_prefix('s')) {
        Some(n) => {
            let n = n.parse().ok()?;
            rest.pop();
            n
        }
        None => DEFAULT_SEED,
    };
    let levels = match rest.last().and_then(|t| t.strip_prefix("lv")) {
        Some(n) => {
            let n = n.parse().ok()?;
            rest.pop();
            n
        }
        None => 0,
    };
    let mut take = |suffix: &str| {
        let found = rest.last() == Some(&suffix);
        if found {
            rest.pop();
        }
        found
    };
    let linear = take("lin");
    let literal = take("lit");
    let isolated = take("iso");
    let box_size = match rest.as_slice() {
        [l] => l.strip_prefix('L')?.parse().ok()?,
        [] => PAPER_BOX,
        _ => return None,
    };
    Some(RunSpec {
        delta,
        reading,
        particles,
        kernel,
        grid,
        box_size,
        isolated,
        levels,
        surface: if literal {
            Surface::Literal
        } else {
            Surface::Vacuum
        },
        reconstruction: if linear {
            Reconstruction::Linear
        } else {
            Reconstruction::Constant
        },
        until: 0.0,
        snapshot_every: 0.0,
        diag_every: 10,
        seed,
        code,
    })
}
