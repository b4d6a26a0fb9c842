//! Colormaps baked into a 256-texel lookup table.

use super::settings::Colormap;

/// Number of texels in the lookup texture.
pub const LUT_SIZE: u32 = 256;

/// The colormap as `LUT_SIZE` sRGB-encoded RGBA8 texels (alpha 255), sampled at texel
/// centres `(i + 0.5) / LUT_SIZE` so that linear filtering on the GPU reproduces the map.
pub fn lut_rgba8(map: Colormap) -> Vec<u8> {
    let gradient = match map {
        Colormap::Viridis => colorous::VIRIDIS,
        Colormap::Magma => colorous::MAGMA,
        Colormap::Inferno => colorous::INFERNO,
    };
    let mut out = Vec::with_capacity(LUT_SIZE as usize * 4);
    for i in 0..LUT_SIZE {
        let t = (f64::from(i) + 0.5) / f64::from(LUT_SIZE);
        let c = gradient.eval_continuous(t);
        out.extend_from_slice(&[c.r, c.g, c.b, 255]);
    }
    out
}
