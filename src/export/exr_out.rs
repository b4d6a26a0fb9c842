//! OpenEXR frames (`--format exr`, `exr-float`): the dome's linear light before the tone
//! curve and the column density, for a compositor to grade.
//!
//! Channels `R`, `G`, `B`: linear light (in the emission look the emission before the
//! tone curve, unbounded; in the column-density look the colour table's colour of the
//! frame, linear). Channel `Sigma`: the column density, mass per steradian with the
//! cloud's mass 1 (docs/rendering.md). ZIP compression in scan-line blocks, written in
//! increasing line order on one thread: the same pixels give the same bytes.

use exr::prelude::*;

use super::ExportError;

/// The samples of an EXR frame (`--format exr` is half).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExrSamples {
    /// 16-bit half floats (11 significant bits): the compositing default.
    Half,
    /// 32-bit floats.
    Float,
}

/// The name of the column-density channel.
pub const SIGMA_CHANNEL: &str = "Sigma";

/// Encodes `size_px` pixels of (R, G, B, Σ) f32 values, rows top first, as an EXR file.
pub fn encode_exr(
    frame: u64,
    size_px: [u32; 2],
    rgb_sigma: &[f32],
    samples: ExrSamples,
) -> std::result::Result<Vec<u8>, ExportError> {
    let [w, h] = size_px.map(|v| v as usize);
    if rgb_sigma.len() != w * h * 4 {
        return Err(ExportError::Exr {
            frame,
            message: format!(
                "{} samples for a {w}x{h} frame of 4 channels",
                rgb_sigma.len()
            ),
        });
    }
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let at = move |p: Vec2<usize>| {
        let i = (p.y() * w + p.x()) * 4;
        [
            rgb_sigma[i],
            rgb_sigma[i + 1],
            rgb_sigma[i + 2],
            rgb_sigma[i + 3],
        ]
    };
    let mut out = std::io::Cursor::new(Vec::new());
    let result = match samples {
        ExrSamples::Float => {
            let channels = SpecificChannels::build()
                .with_channel("R")
                .with_channel("G")
                .with_channel("B")
                .with_channel(SIGMA_CHANNEL)
                .with_pixel_fn(|p| {
                    let [r, g, b, s] = at(p);
                    (r, g, b, s)
                });
            Image::from_encoded_channels((w, h), encoding, channels)
                .write()
                .non_parallel()
                .to_buffered(&mut out)
        }
        ExrSamples::Half => {
            let channels = SpecificChannels::build()
                .with_channel("R")
                .with_channel("G")
                .with_channel("B")
                .with_channel(SIGMA_CHANNEL)
                .with_pixel_fn(|p| {
                    let [r, g, b, s] = at(p).map(f16::from_f32);
                    (r, g, b, s)
                });
            Image::from_encoded_channels((w, h), encoding, channels)
                .write()
                .non_parallel()
                .to_buffered(&mut out)
        }
    };
    result.map_err(|e| ExportError::Exr {
        frame,
        message: e.to_string(),
    })?;
    Ok(out.into_inner())
}

/// What an EXR frame holds, as read back: its size, its channels' names in the file's
/// order with their sample type, and the (R, G, B, Σ) values as f32.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrFrame {
    /// Width and height, pixels.
    pub size_px: [u32; 2],
    /// Whether the samples are half floats (else 32-bit floats).
    pub half: bool,
    /// R, G, B, Σ per pixel, rows top first.
    pub rgb_sigma: Vec<f32>,
}

/// Reads an EXR frame this exporter wrote (every block decoded, so a torn file fails).
pub fn read_exr(bytes: &[u8]) -> std::result::Result<ExrFrame, String> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("R")
        .required("G")
        .required("B")
        .required(SIGMA_CHANNEL)
        .collect_pixels(
            |size,
             channels: &(
                ChannelDescription,
                ChannelDescription,
                ChannelDescription,
                ChannelDescription,
            )| {
                (
                    size,
                    channels.0.sample_type == SampleType::F16,
                    vec![0.0f32; size.width() * size.height() * 4],
                )
            },
            |(size, _, v): &mut (Vec2<usize>, bool, Vec<f32>),
             p: Vec2<usize>,
             (r, g, b, s): (f32, f32, f32, f32)| {
                let i = (p.y() * size.width() + p.x()) * 4;
                v[i..i + 4].copy_from_slice(&[r, g, b, s]);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let (size, half, rgb_sigma) = image.layer_data.channel_data.pixels;
    Ok(ExrFrame {
        size_px: [size.width() as u32, size.height() as u32],
        half,
        rgb_sigma,
    })
}
