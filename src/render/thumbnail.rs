//! Face-on previews of the explorer's clouds for the console (CPU): each cloud's
//! particles counted on a square of pixels in x-y about its own centre of mass, all
//! clouds at one scale and one logarithmic range (three decades below the densest
//! pixel of any of them), through the dome's colormap. So, as on the dome, equal
//! column densities look the same in every preview. The scale (the caller's: the
//! explorer reads the runs' r50 from their diagnostics samples): the square is four
//! half-mass radii across, of the most compact cloud (the smallest r50), so the inner
//! disk, where the arms grow (r ≲ 0.3 once the cloud has collapsed), fills it rather
//! than the halo, and a cloud that stayed more diffuse (a large δ keeps its random
//! motions as pressure) overflows its square at the same scale instead of shrinking the
//! others'; at the start it shows the whole sphere.

use rayon::prelude::*;

use super::colormap::lut_rgba8;
use super::explorer::CloudSlice;
use super::settings::Colormap;

/// Decades of column density the previews span below their common maximum.
pub const PREVIEW_DECADES: f32 = 3.0;
/// Half the preview's side, in half-mass radii.
pub const HALF_WIDTH_IN_R50: f32 = 2.0;

/// A face-on preview image of one cloud (RGBA8, row-major from the top, +y up).
#[derive(Clone, Debug, PartialEq)]
pub struct Thumbnail {
    /// Width and height, pixels.
    pub size_px: [usize; 2],
    /// Pixels.
    pub rgba: Vec<u8>,
    /// Half-width of the square shown, length units (the same for every cloud).
    pub half_width: f32,
}

/// The previews of `clouds` (slices of the combined position arrays), each a square
/// `2 × half_width` across about its cloud's centre of mass, `size_px` pixels a side,
/// in `colormap`.
pub fn face_on_thumbnails(
    x: &[f32],
    y: &[f32],
    clouds: &[CloudSlice],
    half_width: f32,
    size_px: usize,
    colormap: Colormap,
) -> Vec<Thumbnail> {
    let size_px = size_px.max(8);
    let half_width = half_width.clamp(1e-3, 1e6);
    let centres: Vec<[f32; 2]> = clouds
        .iter()
        .map(|c| centre_xy(&x[c.range.clone()], &y[c.range.clone()]))
        .collect();
    let counts: Vec<Vec<u32>> = clouds
        .par_iter()
        .zip(&centres)
        .map(|(c, &[cx, cy])| {
            let mut grid = vec![0u32; size_px * size_px];
            let scale = size_px as f32 / (2.0 * half_width);
            for i in c.range.clone() {
                let u = ((x[i] - cx) + half_width) * scale;
                let v = (half_width - (y[i] - cy)) * scale;
                if u >= 0.0 && v >= 0.0 && (u as usize) < size_px && (v as usize) < size_px {
                    grid[v as usize * size_px + u as usize] += 1;
                }
            }
            grid
        })
        .collect();
    let top = counts.iter().flatten().copied().max().unwrap_or(0).max(1) as f32;
    let lut = lut_rgba8(colormap);
    let lo = top.log10() - PREVIEW_DECADES;
    counts
        .into_iter()
        .map(|grid| {
            let mut rgba = Vec::with_capacity(grid.len() * 4);
            for n in grid {
                if n == 0 {
                    rgba.extend_from_slice(&[0, 0, 0, 255]);
                    continue;
                }
                let t = ((n as f32).log10() - lo) / PREVIEW_DECADES;
                let k = ((t.clamp(0.0, 1.0) * 255.0).round() as usize).min(255);
                rgba.extend_from_slice(&lut[4 * k..4 * k + 4]);
            }
            Thumbnail {
                size_px: [size_px, size_px],
                rgba,
                half_width,
            }
        })
        .collect()
}

fn centre_xy(x: &[f32], y: &[f32]) -> [f32; 2] {
    let n = x.len().max(1) as f64;
    let sx: f64 = x.iter().map(|&v| f64::from(v)).sum();
    let sy: f64 = y.iter().map(|&v| f64::from(v)).sum();
    [(sx / n) as f32, (sy / n) as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two equal clouds at different places give equal previews; a cloud twice as
    /// dense is brighter at its centre.
    #[test]
    fn equal_clouds_give_equal_previews() {
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut clouds = Vec::new();
        for (k, (offset, copies)) in [(0.0f32, 1), (5.0, 1), (-3.0, 2)].iter().enumerate() {
            let start = x.len();
            for _ in 0..*copies {
                for i in 0..40 {
                    for j in 0..40 {
                        x.push(offset + (i as f32 - 19.5) * 0.05);
                        y.push(2.0 * offset + (j as f32 - 19.5) * 0.05);
                    }
                }
            }
            clouds.push(CloudSlice {
                label: format!("{k}"),
                range: start..x.len(),
            });
        }
        let t = face_on_thumbnails(&x, &y, &clouds, 1.0, 32, Colormap::Inferno);
        assert_eq!(t.len(), 3);
        assert_eq!(t[0], t[1], "equal clouds, equal previews");
        let centre = |im: &Thumbnail| {
            let i = (16 * 32 + 16) * 4;
            u32::from(im.rgba[i]) + u32::from(im.rgba[i + 1]) + u32::from(im.rgba[i + 2])
        };
        assert!(
            centre(&t[2]) > centre(&t[0]),
            "twice the column density is brighter"
        );
    }
}
