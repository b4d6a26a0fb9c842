//! The dome renderer: particles as gaussian sprites through an angular fisheye
//! (domemaster) or a perspective projection, additive HDR accumulation, tone map.
//!
//! Depends on wgpu, not on any window or UI crate. The app creates one
//! [`DomeRenderer`] for its output format, uploads particles with
//! [`DomeRenderer::upload_particles`], sets [`DomeSettings`], and calls
//! [`DomeRenderer::render`] with any texture view. Conventions are in
//! `docs/rendering.md`.

pub mod colormap;
pub mod error;
pub mod gpu;
pub mod panorama;
pub mod projection;
pub mod projection360;
pub mod renderer;
pub mod settings;
pub mod shaders;
pub mod synthetic;
pub mod target;
pub mod warp;

pub use error::RenderError;
pub use gpu::GpuContext;
pub use projection::{Scene, ViewGeometry};
pub use renderer::{DomeRenderer, ParticleSet, preferred_hdr_format};
pub use settings::{ColorQuantity, ColorRange, Colormap, DomeSettings, Projection, SettingError};
pub use target::{OffscreenTarget, format_for_bit_depth};

use crate::sim::Simulation;

/// Fills `out` with the raw colour quantity of every particle of `sim`: the density of
/// its cell, its speed, or nothing for [`ColorQuantity::Fixed`] (`out` is cleared).
pub fn color_quantity_of(sim: &Simulation, quantity: ColorQuantity, out: &mut Vec<f32>) {
    match quantity {
        ColorQuantity::Density => sim.particle_cell_density(out),
        ColorQuantity::Speed => {
            let p = sim.particles();
            renderer::speeds(&p.vx, &p.vy, &p.vz, out);
        }
        ColorQuantity::Fixed => out.clear(),
    }
}
