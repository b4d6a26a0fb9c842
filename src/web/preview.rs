//! The dome preview of the page: frames read back by the frame loop (at most one a
//! second, only while anyone watches) are shrunk to at most [`PREVIEW_MAX_PX`] a side
//! and encoded as PNG on the thread `vplanet-web-preview`, never on the frame loop.

use std::sync::{Arc, Mutex};

/// Longest side of the preview, pixels.
pub const PREVIEW_MAX_PX: u32 = 512;

/// One dome image as read back: RGBA8, sRGB-encoded, rows top first.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewFrame {
    /// The pixels, `4 * width * height` bytes.
    pub rgba: Vec<u8>,
    /// Width and height, pixels.
    pub size_px: [u32; 2],
}

/// The newest encoded preview.
#[derive(Clone, Debug, Default)]
pub(super) struct Preview {
    /// Its number (1, 2, ...).
    pub seq: u64,
    /// The PNG file.
    pub png: Arc<Vec<u8>>,
}

/// Shared between the encoder (writer) and the server (reader).
pub(super) type PreviewBoard = Arc<Mutex<Preview>>;

/// `frame` shrunk by a whole factor (box average of the encoded values) so that its
/// longer side is at most `max_px`; returned as it is when it fits.
pub fn downscale(frame: &PreviewFrame, max_px: u32) -> PreviewFrame {
    let [w, h] = frame.size_px;
    let factor = w.max(h).div_ceil(max_px.max(1)).max(1);
    if factor == 1 {
        return frame.clone();
    }
    let (ow, oh) = (w / factor, h / factor);
    let mut rgba = Vec::with_capacity((ow * oh * 4) as usize);
    let n = factor * factor;
    for oy in 0..oh {
        for ox in 0..ow {
            let mut sum = [0u32; 4];
            for y in oy * factor..(oy + 1) * factor {
                let row = (y * w) as usize * 4;
                for x in ox * factor..(ox + 1) * factor {
                    let p = row + x as usize * 4;
                    for (c, s) in sum.iter_mut().enumerate() {
                        *s += u32::from(frame.rgba[p + c]);
                    }
                }
            }
            rgba.extend(sum.map(|s| ((s + n / 2) / n) as u8));
        }
    }
    PreviewFrame {
        rgba,
        size_px: [ow, oh],
    }
}

/// PNG of an RGBA8 frame (fast compression: a preview is replaced every second).
fn encode(frame: &PreviewFrame) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, frame.size_px[0], frame.size_px[1]);
    e.set_color(png::ColorType::Rgba);
    e.set_depth(png::BitDepth::Eight);
    e.set_compression(png::Compression::Fast);
    e.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut w = e.write_header()?;
    w.write_image_data(&frame.rgba)?;
    w.finish()?;
    Ok(out)
}

/// The encoder thread: one frame at a time from `frames` (a bounded(1) channel: a
/// frame offered while one is being encoded is dropped), until the channel closes.
pub(super) fn spawn_encoder(
    frames: crossbeam_channel::Receiver<PreviewFrame>,
    board: PreviewBoard,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("vplanet-web-preview".into())
        .spawn(move || {
            for frame in frames {
                let small = downscale(&frame, PREVIEW_MAX_PX);
                // A frame that cannot be encoded (a size of 0) is skipped.
                if let Ok(png) = encode(&small)
                    && let Ok(mut b) = board.lock()
                {
                    b.seq += 1;
                    b.png = Arc::new(png);
                }
            }
        })
}
