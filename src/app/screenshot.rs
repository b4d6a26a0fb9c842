//! `--screenshot-dir`: the console's own image and the dome image as PNGs, on the last
//! frame (with `--exit-after-frames`) or on exit.

use std::path::Path;

use super::AppError;
use super::gpu::{DomeImage, save_png};
use super::surface::Gpu;
use crate::render::{OffscreenTarget, read_texture_rgba8};

/// Writes `console.png` (from `console`, the console's paint jobs rendered offscreen)
/// and `dome.png` (the dome image, when there is one) into `dir`, creating it.
pub fn save(
    gpu: &Gpu,
    dir: &Path,
    console: &OffscreenTarget,
    dome: Option<&DomeImage>,
) -> Result<(), AppError> {
    std::fs::create_dir_all(dir).map_err(|source| AppError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let px = console.read_rgba8(&gpu.device, &gpu.queue)?;
    save_png(&dir.join("console.png"), console.size_px(), px)?;
    if let Some(image) = dome {
        let px = read_texture_rgba8(&gpu.device, &gpu.queue, &image.texture)?;
        save_png(&dir.join("dome.png"), image.size_px, px)?;
    }
    Ok(())
}
