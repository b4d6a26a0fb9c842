//! Errors of the renderer.

use super::settings::SettingError;

/// Everything that can go wrong while setting up or running the dome renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU adapter (hardware or software) could be opened.
    #[error(
        "no GPU adapter available ({0}). To render without a GPU install Mesa's software \
         drivers: `apt-get install mesa-vulkan-drivers` (Vulkan lavapipe; or libegl1 + \
         libgl1-mesa-dri for GL llvmpipe). WGPU_BACKEND=vulkan|gl selects a backend."
    )]
    NoAdapter(String),
    /// `--adapter` names no adapter there is.
    #[error(
        "no adapter matches --adapter {choice}; adapters found: {found} (see `vplanet adapters`)"
    )]
    NoSuchAdapter {
        /// The choice.
        choice: String,
        /// The adapters there are, one per entry.
        found: String,
    },
    /// An output needs a capability the adapter lacks.
    #[error(
        "the {output} output cannot run on {adapter}: it needs {missing}. Choose another \
         adapter (`vplanet adapters` lists what runs where; `--adapter NAME|INDEX` or \
         WGPU_BACKEND=vulkan|gl) or another output"
    )]
    Unsupported {
        /// The output (`vplanet adapters`' name).
        output: &'static str,
        /// The adapter.
        adapter: String,
        /// The missing capability.
        missing: String,
    },
    /// The adapter refused to open a device.
    #[error("could not open the GPU device: {0}")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A shader could not be composed.
    #[error("shader: {0}")]
    Shader(String),
    /// A view setting is out of range.
    #[error(transparent)]
    Settings(#[from] SettingError),
    /// The particle arrays have different lengths.
    #[error("particle arrays differ in length: x {x}, y {y}, z {z}, quantity {quantity:?}")]
    ParticleLengths {
        /// Length of x.
        x: usize,
        /// Length of y.
        y: usize,
        /// Length of z.
        z: usize,
        /// Length of the colour quantity, when given.
        quantity: Option<usize>,
    },
    /// A render target larger than the device allows.
    #[error("render target {width}x{height} exceeds the device limit {max} per side")]
    TargetTooLarge {
        /// Requested width, pixels.
        width: u32,
        /// Requested height, pixels.
        height: u32,
        /// Device limit, pixels.
        max: u32,
    },
    /// A format the renderer cannot draw into or read back.
    #[error("unsupported texture format {0:?}")]
    UnsupportedFormat(wgpu::TextureFormat),
    /// Mapping the readback buffer failed.
    #[error("reading the frame back from the GPU failed: {0}")]
    Readback(String),
}
