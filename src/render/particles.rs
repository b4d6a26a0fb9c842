//! The particle data the renderer draws ([`ParticleSet`]) and its packing into GPU
//! instances: the colour coordinate, the density-adaptive sprite size and the
//! automatic colour range.

use bytemuck::{Pod, Zeroable};

use super::RenderError;
use super::settings::{ColorQuantity, DomeSettings};

/// One particle as the vertex shader sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct Instance {
    /// World position.
    pub(super) position: [f32; 3],
    /// Colour coordinate (scaled quantity).
    pub(super) color: f32,
    /// Sprite size relative to the base size; negative for a particle in an empty cell
    /// (off the grid of an isolated run): the emission look draws it at |size|, the
    /// column-density look leaves it out.
    pub(super) size: f32,
}

/// Bytes per [`Instance`].
pub(super) const INSTANCE_STRIDE: u64 = std::mem::size_of::<Instance>() as u64;

/// Largest density-adaptive enlargement of a sprite.
pub const MAX_ADAPTIVE_SCALE: f32 = 6.0;

/// The particles to draw, as borrowed structure-of-arrays slices (world units).
#[derive(Clone, Copy, Debug)]
pub struct ParticleSet<'a> {
    /// Positions along x.
    pub x: &'a [f32],
    /// Positions along y.
    pub y: &'a [f32],
    /// Positions along z.
    pub z: &'a [f32],
    /// The raw colour quantity per particle (cell density or speed, as chosen by
    /// [`DomeSettings::color_quantity`]); `None` draws every particle at the bottom of
    /// the colormap (or in the fixed colour).
    pub quantity: Option<&'a [f32]>,
    /// Density of each particle's cell (any unit), for density-adaptive sprite sizes
    /// ([`DomeSettings::adaptive_sprites`]); `None` gives every sprite the base size.
    pub density: Option<&'a [f32]>,
    /// GADGET particle type of each particle (snapshots). When given, each type is drawn
    /// in its own colour ([`type_color_coordinate`] on the range 0..1) instead of by
    /// `quantity`, unless the colour is fixed.
    pub particle_type: Option<&'a [u8]>,
}

/// Where a GADGET particle type sits on the colormap (0..1), so each type has its own
/// colour (inferno: dark matter, type 1, violet; gas, type 0, orange; stars, type 4,
/// pale yellow; any other type in between).
pub fn type_color_coordinate(ptype: u8) -> f32 {
    match ptype {
        1 => 0.30,
        0 => 0.62,
        4 => 0.97,
        _ => 0.45,
    }
}

impl<'a> ParticleSet<'a> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// Checks the lengths of `particles` and packs them into `staging` with the colour
/// coordinate and sprite size of `settings`. Returns the particle count.
pub(super) fn pack_instances(
    particles: &ParticleSet<'_>,
    settings: &DomeSettings,
    staging: &mut Vec<Instance>,
) -> Result<usize, RenderError> {
    let n = particles.x.len();
    if particles.y.len() != n
        || particles.z.len() != n
        || particles.quantity.is_some_and(|q| q.len() != n)
        || particles.density.is_some_and(|d| d.len() != n)
        || particles.particle_type.is_some_and(|t| t.len() != n)
    {
        return Err(RenderError::ParticleLengths {
            x: n,
            y: particles.y.len(),
            z: particles.z.len(),
            quantity: particles.quantity.map(<[f32]>::len),
        });
    }
    let quantity = settings.color_quantity;
    let adaptive = settings.adaptive_sprites;
    // Sprite scale (ρ_median / ρ)^(1/3): the spacing of particles relative to the
    // typical spacing, like an SPH smoothing length.
    let reference = match (adaptive, particles.density) {
        (true, Some(d)) => median_positive(d),
        _ => None,
    };
    staging.clear();
    staging.reserve(n);
    staging.extend((0..n).map(|i| {
        let color = match particles.particle_type {
            Some(t) if quantity != ColorQuantity::Fixed => type_color_coordinate(t[i]),
            _ => particles.quantity.map_or(0.0, |q| quantity.scaled(q[i])),
        };
        let size = match (reference, particles.density) {
            (Some(r), Some(d)) if d[i] > 0.0 => (r / d[i]).cbrt().clamp(1.0, MAX_ADAPTIVE_SCALE),
            (Some(_), Some(_)) => -MAX_ADAPTIVE_SCALE,
            (None, Some(d)) if d[i] <= 0.0 => -1.0,
            _ => 1.0,
        };
        Instance {
            position: [particles.x[i], particles.y[i], particles.z[i]],
            color,
            size,
        }
    }));
    Ok(n)
}

/// 1st and 99.5th percentile of the colour coordinate, from at most 65,536 evenly
/// strided samples (deterministic). Widened when degenerate.
pub(super) fn auto_range(particles: &[Instance]) -> (f32, f32) {
    if particles.is_empty() {
        return (0.0, 1.0);
    }
    let stride = particles.len().div_ceil(65_536);
    let mut v: Vec<f32> = particles
        .iter()
        .step_by(stride)
        .map(|p| p.color)
        .filter(|q| q.is_finite())
        .collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_unstable_by(f32::total_cmp);
    let at = |f: f32| v[((v.len() - 1) as f32 * f).round() as usize];
    let (lo, hi) = (at(0.01), at(0.995));
    if hi - lo > 1e-6 * lo.abs().max(1.0) {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

/// Median of the positive values of `v` (strided sample of at most 65,536).
fn median_positive(v: &[f32]) -> Option<f32> {
    let stride = v.len().div_ceil(65_536).max(1);
    let mut s: Vec<f32> = v
        .iter()
        .step_by(stride)
        .copied()
        .filter(|d| *d > 0.0 && d.is_finite())
        .collect();
    if s.is_empty() {
        return None;
    }
    let mid = s.len() / 2;
    let (_, m, _) = s.select_nth_unstable_by(mid, f32::total_cmp);
    Some(*m)
}
