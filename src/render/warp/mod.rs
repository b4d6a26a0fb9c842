//! Spherical-mirror warp (Paul Bourke's mesh format): the domemaster drawn through a
//! mesh onto a projector's image.
//!
//! - [`mesh`]: the `.data` file format, parsed and checked (file:line errors).
//! - [`mirror`]: a mesh computed from the mirror set-up's geometry.
//! - the GPU pass, [`WarpPass`], is [`crate::render::pass::warp`].
//!
//! The standard 16:9 set-up ([`mirror::MirrorSetup::default`], 1920x1080-shaped) ships
//! as `assets/warp/mirror-16x9.data`, embedded ([`STANDARD_16X9`]).

pub mod mesh;
pub mod mirror;

pub use crate::render::pass::warp::WarpPass;
pub use mesh::{MeshError, WarpMesh, WarpNode};
pub use mirror::{MirrorSetup, MirrorSetupError};

/// The standard 16:9 spherical-mirror mesh (`assets/warp/mirror-16x9.data`), written by
/// `vplanet warp-mesh --nodes 64x36 --aspect 16:9` with the default set-up.
pub const STANDARD_16X9: &str = include_str!("../../../assets/warp/mirror-16x9.data");

/// Name by which `--warp` selects [`STANDARD_16X9`] instead of a file.
pub const STANDARD_16X9_NAME: &str = "mirror-16x9";

/// Loads `--warp NAME_OR_FILE`: the built-in [`STANDARD_16X9_NAME`] or a `.data` file.
pub fn load_mesh(name_or_path: &str) -> Result<WarpMesh, MeshError> {
    if name_or_path == STANDARD_16X9_NAME {
        WarpMesh::parse(
            STANDARD_16X9,
            std::path::Path::new("assets/warp/mirror-16x9.data"),
        )
    } else {
        WarpMesh::load(std::path::Path::new(name_or_path))
    }
}
