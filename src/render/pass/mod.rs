//! The renderer's passes, one file each. A pass owns its pipeline, bind-group layout,
//! bind groups and constants; it is built for its target format (`new(&Gpu, …,
//! format)`; the blit, which the window builds per surface format, from the device
//! alone) and records its work into a command encoder (`record(&self, encoder, …)`).
//!
//! The dome passes ([`DomePass`]: [`sprites`] (triangles, or the compute path of
//! [`splat`]), [`exposure`], [`tonemap`]) run inside
//! [`crate::render::DomeRenderer`] over its HDR targets, in the order of its pass list,
//! phase by phase ([`Phase`]); [`caption`] is the caption layer the tone map composites.
//! The passes after the renderer take its output image: [`warp`] (a spherical-mirror
//! mesh), [`panorama`] (360° frames from six faces) and [`blit`] (the dome image onto a
//! window surface).

pub mod blit;
pub mod caption;
pub mod exposure;
mod frame;
pub mod panorama;
pub mod splat;
mod splat_cpu;
pub mod sprites;
pub mod tonemap;
pub mod warp;

pub use frame::{
    Bindings, ColormapLut, DomePass, Formats, Frame, HdrTarget, ParticleBuffer, Phase, Prepare,
    Shared,
};
