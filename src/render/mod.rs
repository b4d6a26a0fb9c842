//! The dome renderer: particles as gaussian sprites through an angular fisheye
//! (domemaster) or a perspective projection, additive HDR accumulation, tone map.
//!
//! Depends on wgpu, not on any window or UI crate. The app creates one
//! [`DomeRenderer`] for its output format, uploads particles with
//! [`DomeRenderer::upload_particles`], sets [`DomeSettings`], and calls
//! [`DomeRenderer::render`] with any texture view. Conventions are in
//! `docs/rendering.md`.

pub mod camera;
pub mod caps;
pub mod caption;
pub mod caption_text;
pub mod colormap;
pub mod error;
pub mod explorer;
pub mod exposure;
pub mod gpu;
pub mod output;
pub mod particles;
pub mod pass;
pub mod projection;
pub mod projection360;
pub mod renderer;
pub mod settings;
pub mod shaders;
pub mod synthetic;
pub mod target;
pub mod thumbnail;
pub mod warp;

pub use pass::panorama;

pub use camera::{CameraPose, CloudFrame};
pub use caption::{CaptionFrame, CaptionSpec};
pub use error::RenderError;
pub use exposure::{ColumnRange, LiveSmoothing};
pub use gpu::{AdapterChoice, GpuContext};
pub use particles::ParticleSet;
pub use projection::{FixedView, Scene, ViewGeometry};
pub use renderer::{DomeRenderer, SpritesInUse, preferred_hdr_format};
pub use settings::{
    CameraMode, ColorQuantity, ColorRange, Colormap, DomeSettings, Look, Projection, SettingError,
    SpritePath, ViewAxis,
};
pub use target::{OffscreenTarget, format_for_bit_depth, read_texture_rgba8};
