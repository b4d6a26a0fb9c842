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

/// Where `--warp` takes its mesh from: the built-in mesh by name, or a `.data` file.
/// Written to files as `--warp` takes it (a string).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(into = "String", from = "String")]
pub enum WarpSource {
    /// The built-in standard 16:9 mesh ([`STANDARD_16X9`], named [`STANDARD_16X9_NAME`]).
    Standard16x9,
    /// A Paul Bourke `.data` mesh file.
    File(std::path::PathBuf),
}

impl WarpSource {
    /// `--warp NAME_OR_FILE`: the built-in mesh's name, otherwise a path.
    pub fn from_arg(arg: &str) -> Self {
        if arg == STANDARD_16X9_NAME {
            Self::Standard16x9
        } else {
            Self::File(arg.into())
        }
    }

    /// Reads and checks the mesh (file:line errors).
    pub fn load(&self) -> Result<WarpMesh, MeshError> {
        match self {
            Self::Standard16x9 => WarpMesh::parse(
                STANDARD_16X9,
                std::path::Path::new("assets/warp/mirror-16x9.data"),
            ),
            Self::File(path) => WarpMesh::load(path),
        }
    }
}

impl From<String> for WarpSource {
    fn from(arg: String) -> Self {
        Self::from_arg(&arg)
    }
}

impl From<WarpSource> for String {
    fn from(source: WarpSource) -> Self {
        source.to_string()
    }
}

impl std::str::FromStr for WarpSource {
    type Err = std::convert::Infallible;

    fn from_str(arg: &str) -> Result<Self, Self::Err> {
        Ok(Self::from_arg(arg))
    }
}

/// As `--warp` takes it: the built-in mesh's name or the file's path.
impl std::fmt::Display for WarpSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Standard16x9 => f.write_str(STANDARD_16X9_NAME),
            Self::File(path) => write!(f, "{}", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{STANDARD_16X9_NAME, WarpSource};

    #[test]
    fn warp_source_reads_and_writes_as_the_flag_takes_it() {
        assert_eq!(
            WarpSource::from_arg(STANDARD_16X9_NAME),
            WarpSource::Standard16x9
        );
        let file = WarpSource::from_arg("meshes/dome.data");
        assert_eq!(file, WarpSource::File("meshes/dome.data".into()));
        for source in [WarpSource::Standard16x9, file] {
            let text = source.to_string();
            assert_eq!(WarpSource::from_arg(&text), source);
            let json = serde_json::to_string(&source).unwrap();
            assert_eq!(json, format!("\"{text}\""));
            assert_eq!(serde_json::from_str::<WarpSource>(&json).unwrap(), source);
        }
    }
}
