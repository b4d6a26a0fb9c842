//! PNG encoding and crash-safe writing of one frame.

use std::io::Write;
use std::path::Path;

use super::ExportError;

/// Pixels read back from the renderer.
#[derive(Clone, Debug)]
pub enum Pixels {
    /// RGBA8, sRGB-encoded.
    Rgba8(Vec<u8>),
    /// RGBA16, sRGB-encoded.
    Rgba16(Vec<u16>),
    /// Linear light and column density, (R, G, B, Σ) f32 (EXR frames).
    Linear(Vec<f32>),
}

/// Encodes `pixels` (`size_px` square or not) as an RGB PNG (alpha dropped; 8 or
/// 16 bit, sRGB chunk, fast deflate). Deterministic: the same pixels give the same bytes.
pub fn encode_png(frame: u64, size_px: [u32; 2], pixels: &Pixels) -> Result<Vec<u8>, ExportError> {
    let png_err = |source| ExportError::Png { frame, source };
    let (rgb, depth): (Vec<u8>, png::BitDepth) = match pixels {
        Pixels::Rgba8(v) => (
            v.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
            png::BitDepth::Eight,
        ),
        Pixels::Rgba16(v) => (
            v.chunks_exact(4)
                .flat_map(|p| {
                    let [r0, r1] = p[0].to_be_bytes();
                    let [g0, g1] = p[1].to_be_bytes();
                    let [b0, b1] = p[2].to_be_bytes();
                    [r0, r1, g0, g1, b0, b1]
                })
                .collect(),
            png::BitDepth::Sixteen,
        ),
        Pixels::Linear(_) => {
            return Err(ExportError::Exr {
                frame,
                message: "linear frames are written as EXR, not PNG".into(),
            });
        }
    };
    let mut out = Vec::with_capacity(rgb.len() / 4);
    {
        let mut enc = png::Encoder::new(&mut out, size_px[0], size_px[1]);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(depth);
        enc.set_compression(png::Compression::Fast);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header().map_err(png_err)?;
        w.write_image_data(&rgb).map_err(png_err)?;
        w.finish().map_err(png_err)?;
    }
    Ok(out)
}

/// Writes `bytes` to `temp`, flushes it to disk, then renames it to `path`: a reader
/// (or a resumed export) sees either no file or the complete file, never a torn one.
pub fn write_atomically(temp: &Path, path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExportError::Io { path: p, source }
    };
    let mut f = std::fs::File::create(temp).map_err(io(temp))?;
    f.write_all(bytes).map_err(io(temp))?;
    f.sync_all().map_err(io(temp))?;
    drop(f);
    std::fs::rename(temp, path).map_err(io(path))
}
