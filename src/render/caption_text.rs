//! Caption text rasterised on the CPU: the embedded Ubuntu Light font (egui's
//! default proportional font, from `epaint_default_fonts`; Latin, Greek and Cyrillic),
//! laid out by `ab_glyph`, into a two-channel bitmap: R the text's coverage, G a soft
//! dark halo around it (the outline that keeps white text legible on bright gas).
//!
//! The bitmap has a fixed resolution ([`CAP_PX`] pixels of capital height), whatever
//! the caption's size on the dome; the GPU pass samples it through a mip chain.

use ab_glyph::{Font, FontRef, ScaleFont, point};

/// Capital-letter height in the bitmap, pixels: a 3° caption on a 4096 px 180° dome is
/// 68 px high, so text is sampled at about one texel per pixel at the largest size.
pub const CAP_PX: f32 = 64.0;
/// Faux bold: the light face's strokes (≈ 5 px at [`CAP_PX`]) are widened by this many
/// pixels on each side (a max filter), so they stay visible on small previews.
const BOLD_PX: usize = 2;
/// Gaussian sigma of the halo, as a fraction of the capital height.
const HALO_SIGMA_CAP: f32 = 0.08;
/// Halo strength: the blurred coverage times this, clamped to 1, is the halo's alpha.
const HALO_GAIN: f32 = 2.5;
/// Line spacing, in capital heights (Ubuntu's own line height is about 1.7).
const LINE_SPACING_CAP: f32 = 1.6;

/// A rasterised caption: `size_px[0] × size_px[1]` texels of (text, halo), rows from the
/// top.
#[derive(Clone, Debug, PartialEq)]
pub struct CaptionBitmap {
    /// Width and height, texels.
    pub size_px: [u32; 2],
    /// Capital height, texels (the caption's angular size refers to it).
    pub cap_px: f32,
    /// Row-major (text coverage, halo alpha), 0..=255.
    pub texels: Vec<[u8; 2]>,
}

fn font() -> FontRef<'static> {
    // The bytes are a valid font shipped with epaint (its own tests load them).
    FontRef::try_from_slice(epaint_default_fonts::UBUNTU_LIGHT)
        .expect("epaint's embedded Ubuntu Light font parses")
}

/// Capital height of `font` in font units (the outline of `H`).
fn cap_height_units(font: &FontRef<'_>) -> f32 {
    font.outline(font.glyph_id('H'))
        .map(|o| o.bounds.max.y - o.bounds.min.y)
        .filter(|h| *h > 0.0)
        .unwrap_or(0.7 * font.units_per_em().unwrap_or(1000.0))
}

/// Rasterises `text` (lines split at `\n`, each centred) with capitals [`CAP_PX`] high,
/// scaled down where the bitmap would be wider than `max_side_px` (the device's texture
/// limit).
pub fn rasterise(text: &str, max_side_px: u32) -> CaptionBitmap {
    let font = font();
    let scale_for = |cap: f32| cap * font.height_unscaled() / cap_height_units(&font);
    let width_of = |cap: f32, line: &str| {
        let sf = font.as_scaled(scale_for(cap));
        let mut x = 0.0;
        let mut prev = None;
        for c in line.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                x += sf.kern(p, id);
            }
            x += sf.h_advance(id);
            prev = Some(id);
        }
        x
    };
    let lines: Vec<&str> = text.split('\n').collect();
    let pad = |cap: f32| (cap * HALO_SIGMA_CAP * 3.0).ceil() + BOLD_PX as f32 + 2.0;
    let mut cap = CAP_PX;
    let widest = lines
        .iter()
        .map(|l| width_of(cap, l))
        .fold(0.0f32, f32::max);
    let limit = max_side_px.max(64) as f32;
    if widest + 2.0 * pad(cap) > limit {
        cap *= (limit - 2.0 * pad(cap)).max(1.0) / widest.max(1.0);
    }
    let sf = font.as_scaled(scale_for(cap));
    let line_px = cap * LINE_SPACING_CAP;
    let p = pad(cap);
    let widest = lines
        .iter()
        .map(|l| width_of(cap, l))
        .fold(0.0f32, f32::max);
    let w = ((widest + 2.0 * p).ceil() as u32).clamp(1, limit as u32);
    // Lines of LINE_SPACING_CAP capitals; the first baseline sits so that the block's
    // capitals and descenders are centred in their line.
    let h = ((line_px * lines.len() as f32 + 2.0 * p).ceil() as u32).clamp(1, limit as u32);
    let mut text_cov = vec![0.0f32; (w * h) as usize];
    for (i, line) in lines.iter().enumerate() {
        let x0 = (w as f32 - width_of(cap, line)) * 0.5;
        // Capitals centred in the line, slightly raised for the descenders.
        let baseline = p + line_px * i as f32 + 0.5 * line_px + 0.5 * cap - 0.1 * cap;
        let mut x = x0;
        let mut prev = None;
        for c in line.chars() {
            let id = font.glyph_id(c);
            if let Some(pr) = prev {
                x += sf.kern(pr, id);
            }
            let glyph = id.with_scale_and_position(sf.scale(), point(x, baseline));
            x += sf.h_advance(id);
            prev = Some(id);
            let Some(outlined) = font.outline_glyph(glyph) else {
                continue;
            };
            let b = outlined.px_bounds();
            outlined.draw(|gx, gy, c| {
                let px = b.min.x as i64 + i64::from(gx);
                let py = b.min.y as i64 + i64::from(gy);
                if (0..i64::from(w)).contains(&px) && (0..i64::from(h)).contains(&py) {
                    let k = (py as u32 * w + px as u32) as usize;
                    text_cov[k] = (text_cov[k] + c).min(1.0);
                }
            });
        }
    }
    let (w_us, h_us) = (w as usize, h as usize);
    let bold = max_filter(&text_cov, w_us, h_us, BOLD_PX);
    let halo = gaussian_blur(&bold, w_us, h_us, cap * HALO_SIGMA_CAP);
    let to8 = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    let texels = bold
        .iter()
        .zip(&halo)
        .map(|(&t, &g)| [to8(t), to8(g * HALO_GAIN)])
        .collect();
    CaptionBitmap {
        size_px: [w, h],
        cap_px: cap,
        texels,
    }
}

/// Separable max filter of radius `r` texels.
fn max_filter(src: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let mut tmp = vec![0.0f32; src.len()];
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            tmp[y * w + x] = src[y * w + a..=y * w + b]
                .iter()
                .fold(0.0, |m, &v| m.max(v));
        }
    }
    let mut out = vec![0.0f32; src.len()];
    for y in 0..h {
        let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
        for x in 0..w {
            out[y * w + x] = (a..=b).fold(0.0f32, |m, yy| m.max(tmp[yy * w + x]));
        }
    }
    out
}

/// Separable gaussian blur (sigma in texels, cut at 3 sigma; zero outside).
fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let r = (sigma * 3.0).ceil().max(1.0) as i64;
    let kernel: Vec<f32> = (-r..=r)
        .map(|i| (-0.5 * (i as f32 / sigma.max(0.3)).powi(2)).exp())
        .collect();
    let norm: f32 = kernel.iter().sum();
    let pass = |src: &[f32], along_x: bool| {
        let mut out = vec![0.0f32; src.len()];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut s = 0.0;
                for (k, wgt) in kernel.iter().enumerate() {
                    let d = k as i64 - r;
                    let (sx, sy) = if along_x { (x + d, y) } else { (x, y + d) };
                    if (0..w as i64).contains(&sx) && (0..h as i64).contains(&sy) {
                        s += wgt * src[(sy * w as i64 + sx) as usize];
                    }
                }
                out[(y * w as i64 + x) as usize] = s / norm;
            }
        }
        out
    };
    pass(&pass(src, true), false)
}

/// The mip chain of `bitmap` (2 × 2 box filter, the last level 1 × 1), level 0 first.
pub fn mip_chain(bitmap: &CaptionBitmap) -> Vec<([u32; 2], Vec<[u8; 2]>)> {
    let mut levels = vec![(bitmap.size_px, bitmap.texels.clone())];
    loop {
        let ([w, h], src) = levels.last().expect("level 0 exists");
        if *w == 1 && *h == 1 {
            break;
        }
        let (nw, nh) = ((*w / 2).max(1), (*h / 2).max(1));
        let mut out = Vec::with_capacity((nw * nh) as usize);
        for y in 0..nh {
            for x in 0..nw {
                let mut s = [0u32; 2];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let sx = (2 * x + dx).min(*w - 1);
                    let sy = (2 * y + dy).min(*h - 1);
                    let t = src[(sy * *w + sx) as usize];
                    s[0] += u32::from(t[0]);
                    s[1] += u32::from(t[1]);
                }
                out.push([((s[0] + 2) / 4) as u8, ((s[1] + 2) / 4) as u8]);
            }
        }
        levels.push(([nw, nh], out));
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Capitals come out [`CAP_PX`] high (within the faux bold's 2 × 2 px and a pixel
    /// of antialiasing), and a longer text is proportionally wider.
    #[test]
    fn capitals_have_the_documented_height() {
        let b = rasterise("H", 8192);
        let [w, h] = b.size_px;
        let rows: Vec<u32> = (0..h)
            .filter(|&y| (0..w).any(|x| b.texels[(y * w + x) as usize][0] > 127))
            .collect();
        let height = (rows.last().unwrap() - rows.first().unwrap() + 1) as f32;
        let expect = CAP_PX + 2.0 * BOLD_PX as f32;
        assert!(
            (height - expect).abs() <= 1.5,
            "H is {height} px, expected {expect}"
        );
        let empty = rasterise("", 8192).size_px[0] as f32;
        let one = rasterise("HHHH", 8192).size_px[0] as f32 - empty;
        let two = rasterise("HHHHHHHH", 8192).size_px[0] as f32 - empty;
        assert!((two / one - 2.0).abs() < 0.02, "{one} {two}");
    }

    /// Greek (the δ tour's captions) has glyphs: δ draws ink, and a halo surrounds it.
    #[test]
    fn greek_draws_and_has_a_halo() {
        let b = rasterise("δ", 8192);
        let ink = b.texels.iter().filter(|t| t[0] > 127).count();
        let halo_only = b.texels.iter().filter(|t| t[0] == 0 && t[1] > 64).count();
        assert!(ink > 200, "δ drew {ink} texels");
        assert!(halo_only > ink / 4, "halo {halo_only} around {ink}");
    }

    /// A text too wide for the texture limit is scaled down to fit.
    #[test]
    fn wide_text_fits_the_limit() {
        let b = rasterise(&"W".repeat(200), 2048);
        assert!(b.size_px[0] <= 2048, "{:?}", b.size_px);
        assert!(b.cap_px < CAP_PX);
        let mips = mip_chain(&b);
        assert_eq!(mips.last().unwrap().0, [1, 1]);
    }
}
