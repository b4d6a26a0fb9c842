//! How each texture format the renderer writes or reads is encoded: the one place that
//! decides whether the hardware or the shader applies the sRGB curve, and how strongly an
//! output is dithered.
//!
//! Every pass writes sRGB-encoded colour. Into an sRGB format the shader hands linear
//! values and the hardware encodes; into a linear format (8-bit, 16-bit, float) the
//! shader encodes itself. 8-bit outputs are dithered by one code value so gradients do
//! not band; 16-bit and float outputs are not dithered.

use crate::render::RenderError;

/// Who applies the sRGB curve to a texture's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SrgbBy {
    /// The hardware (an sRGB format): the shader sees linear values.
    Hardware,
    /// The shader (a linear format holding sRGB-encoded values).
    Shader,
}

impl SrgbBy {
    /// Who applies the curve for `format`: the hardware for an sRGB format, else the
    /// shader.
    pub fn for_format(format: wgpu::TextureFormat) -> Self {
        if format.is_srgb() {
            SrgbBy::Hardware
        } else {
            SrgbBy::Shader
        }
    }

    /// 1 where the shader must apply the curve, 0 where the hardware does (the flag as
    /// the shaders' constants carry it).
    pub fn shader_flag(self) -> u32 {
        u32::from(self == SrgbBy::Shader)
    }
}

/// How a pass writes an output format.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputEncoding {
    /// Who encodes sRGB.
    pub srgb: SrgbBy,
    /// Dither amplitude in output units (one 8-bit code value; 0 for 16-bit and float).
    pub dither: f32,
}

/// The encoding of an output format every pass can draw into: `Rgba8UnormSrgb` /
/// `Bgra8UnormSrgb` (windows, 8-bit export), `Rgba8Unorm` / `Bgra8Unorm`,
/// `Rgba16Unorm`, `Rgba16Float`, `Rgba32Float`; other formats are refused.
pub fn output_encoding(format: wgpu::TextureFormat) -> Result<OutputEncoding, RenderError> {
    use wgpu::TextureFormat as F;
    let dither = match format {
        F::Rgba8UnormSrgb | F::Bgra8UnormSrgb | F::Rgba8Unorm | F::Bgra8Unorm => 1.0 / 255.0,
        F::Rgba16Unorm | F::Rgba16Float | F::Rgba32Float => 0.0,
        other => return Err(RenderError::UnsupportedFormat(other)),
    };
    Ok(OutputEncoding {
        srgb: SrgbBy::for_format(format),
        dither,
    })
}

/// Who decodes sRGB when a pass samples an image the renderer drew (the warp's
/// domemaster): the hardware for an sRGB format, the shader for `Rgba16Float` holding
/// sRGB-encoded values (what the renderer writes for the warp and the 360° faces);
/// other formats are refused.
pub fn source_decoding(format: wgpu::TextureFormat) -> Result<SrgbBy, RenderError> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba8UnormSrgb | F::Bgra8UnormSrgb | F::Rgba16Float => Ok(SrgbBy::for_format(format)),
        other => Err(RenderError::UnsupportedFormat(other)),
    }
}

/// Refuses an HDR accumulation format other than `Rgba16Float` and `Rgba32Float`.
pub fn check_hdr_format(format: wgpu::TextureFormat) -> Result<(), RenderError> {
    match format {
        wgpu::TextureFormat::Rgba16Float | wgpu::TextureFormat::Rgba32Float => Ok(()),
        other => Err(RenderError::UnsupportedFormat(other)),
    }
}
