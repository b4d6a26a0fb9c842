//! Shared helpers of the render tests (included with `#[path]`).
// Each `render_*` test binary compiles its own copy of this module and uses a different
// subset of it (`render_caps.rs` only `gpu`), so each would warn about the rest; every
// item here has a user in some binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use vplanet::render::{
    CameraMode, Colormap, DomeSettings, GpuContext, Look, OffscreenTarget, Projection,
};

/// The golden fisheye's settings (`tests/golden/fisheye.png`): column density, tilt 20°.
pub fn golden_fisheye() -> DomeSettings {
    DomeSettings {
        sprite_size_deg: 0.5,
        tilt_deg: 20.0,
        ..DomeSettings::default()
    }
}

/// The golden perspective's settings (`tests/golden/perspective.png`): emission in
/// magma, logarithmic, box camera.
pub fn golden_perspective() -> DomeSettings {
    DomeSettings {
        projection: Projection::Perspective,
        distance_box_sides: 0.8,
        sprite_size_deg: 0.4,
        colormap: Colormap::Magma,
        log_scaling: true,
        look: Look::Emission,
        camera: CameraMode::Box,
        ..DomeSettings::default()
    }
}

/// Opens the GPU or fails loudly: these tests never skip silently.
pub fn gpu() -> GpuContext {
    match GpuContext::new_headless() {
        Ok(g) => g,
        Err(e) => panic!(
            "GPU tests need an adapter; install Mesa's software Vulkan driver \
             (`apt-get install mesa-vulkan-drivers`). Error: {e}"
        ),
    }
}

/// Folder for images written by tests (actual / difference / previews).
pub fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-images");
    std::fs::create_dir_all(&dir).expect("create target/test-images");
    dir
}

/// Writes RGBA8 pixels as a PNG.
pub fn save_rgba8(path: &Path, size: [u32; 2], rgba: &[u8]) {
    let file = std::fs::File::create(path).expect("create png");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size[0], size[1]);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().expect("png header");
    w.write_image_data(rgba).expect("png data");
}

/// Reads a PNG as RGBA8.
pub fn load_rgba8(path: &Path) -> ([u32; 2], Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).expect("open png"),
    ));
    let mut reader = dec.read_info().expect("png info");
    let mut buf = vec![0; reader.output_buffer_size().expect("png size")];
    let info = reader.next_frame(&mut buf).expect("png frame");
    buf.truncate(info.buffer_size());
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf,
        png::ColorType::Rgb => buf
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        other => panic!("unexpected png colour type {other:?}"),
    };
    ([info.width, info.height], rgba)
}

/// Renders with `renderer` into a fresh RGBA8 sRGB target and reads it back.
pub fn render_rgba8(
    gpu: &GpuContext,
    renderer: &mut vplanet::render::DomeRenderer,
    size: [u32; 2],
) -> Vec<u8> {
    let target = OffscreenTarget::new(&gpu.device, size, wgpu::TextureFormat::Rgba8UnormSrgb)
        .expect("offscreen target");
    renderer
        .render(&gpu.device, &gpu.queue, target.view(), size)
        .expect("render");
    target
        .read_rgba8(&gpu.device, &gpu.queue)
        .expect("readback")
}

/// Linear-light luminance of an sRGB8 pixel.
pub fn luminance(p: &[u8]) -> f32 {
    let lin = |c: u8| {
        let c = f32::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(p[0]) + 0.7152 * lin(p[1]) + 0.0722 * lin(p[2])
}

/// Renders into an `Rgba16Float` target (no dither, ~11-bit precision) and returns
/// linear-light RGB per pixel, decoded from sRGB.
pub fn render_linear(
    gpu: &GpuContext,
    renderer: &mut vplanet::render::DomeRenderer,
    size: [u32; 2],
) -> Vec<[f32; 3]> {
    let target = OffscreenTarget::new(&gpu.device, size, wgpu::TextureFormat::Rgba16Float)
        .expect("offscreen target");
    renderer
        .render(&gpu.device, &gpu.queue, target.view(), size)
        .expect("render");
    let v = target
        .read_rgba16(&gpu.device, &gpu.queue)
        .expect("readback");
    let lin = |c: u16| {
        let c = f32::from(c) / 65535.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    v.chunks_exact(4)
        .map(|p| [lin(p[0]), lin(p[1]), lin(p[2])])
        .collect()
}

/// The reference image `tests/golden/NAME.png` (of `size`), or `None` after `BLESS=1`
/// rewrote it with `actual`. A missing reference is written and the test fails.
fn reference_image(name: &str, size: [u32; 2], actual: &[u8]) -> Option<Vec<u8>> {
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    if std::env::var_os("BLESS").is_some() {
        save_rgba8(&reference, size, actual);
        eprintln!("blessed {}", reference.display());
        return None;
    }
    if !reference.exists() {
        save_rgba8(&reference, size, actual);
        panic!(
            "no reference image {}: written now, look at it and commit it",
            reference.display()
        );
    }
    let (ref_size, expected) = load_rgba8(&reference);
    assert_eq!(ref_size, size, "reference {name} has another size");
    Some(expected)
}

/// What a dome picture means, measured in linear light: how much light there is, where
/// it lands (centroid, spread), how it falls off from the image centre and how it is
/// shared between the quadrants. Two renders of the same scene on any conforming
/// rasteriser agree on these within small stated tolerances
/// ([`PictureTolerance::CONFORMING`]), while their exact pixel values need not (sub-pixel
/// coverage rules, the HDR format's rounding and transcendental functions differ between
/// drivers).
#[derive(Clone, Debug)]
pub struct PictureMeaning {
    /// Σ linear luminance over all pixels.
    pub total: f64,
    /// Luminance-weighted centroid, pixels from the top-left corner.
    pub centroid_px: [f64; 2],
    /// Luminance-weighted rms distance from the centroid, pixels.
    pub rms_radius_px: f64,
    /// Fraction of the light in each of [`RINGS`] rings of equal width about the image
    /// centre, out to the half of the shorter side (the fisheye's rim).
    pub rings: Vec<f64>,
    /// Fraction of the light in the quadrants (top-left, top-right, bottom-left,
    /// bottom-right).
    pub quadrants: [f64; 4],
}

/// Rings of [`PictureMeaning::rings`].
pub const RINGS: usize = 8;

impl PictureMeaning {
    /// Measures RGBA8 sRGB pixels of a `size` image.
    pub fn of(size: [u32; 2], rgba: &[u8]) -> Self {
        let [w, h] = size;
        let (cx, cy) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
        let rim = cx.min(cy);
        let mut total = 0.0;
        let (mut sx, mut sy, mut sxx) = (0.0, 0.0, 0.0);
        let mut rings = [0.0; RINGS];
        let mut quadrants = [0.0; 4];
        for (i, p) in rgba.chunks_exact(4).enumerate() {
            let l = f64::from(luminance(p));
            if l == 0.0 {
                continue;
            }
            let x = (i as u32 % w) as f64 + 0.5;
            let y = (i as u32 / w) as f64 + 0.5;
            total += l;
            sx += l * x;
            sy += l * y;
            sxx += l * (x * x + y * y);
            let r = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() / rim;
            rings[((r * RINGS as f64) as usize).min(RINGS - 1)] += l;
            quadrants[usize::from(x >= cx) + 2 * usize::from(y >= cy)] += l;
        }
        let norm = total.max(f64::MIN_POSITIVE);
        let centroid_px = [sx / norm, sy / norm];
        let rms_radius_px = (sxx / norm - centroid_px[0].powi(2) - centroid_px[1].powi(2))
            .max(0.0)
            .sqrt();
        Self {
            total,
            centroid_px,
            rms_radius_px,
            rings: rings.iter().map(|v| v / norm).collect(),
            quadrants: quadrants.map(|v| v / norm),
        }
    }

    /// What differs from `reference` by more than `tol`, one line each (empty: none).
    pub fn differences(&self, reference: &Self, tol: &PictureTolerance) -> Vec<String> {
        let mut out = Vec::new();
        let ratio = self.total / reference.total.max(f64::MIN_POSITIVE);
        if (ratio - 1.0).abs() > tol.brightness_ratio {
            out.push(format!(
                "total light {ratio:.4} × the reference (allowed ±{})",
                tol.brightness_ratio
            ));
        }
        let shift = ((self.centroid_px[0] - reference.centroid_px[0]).powi(2)
            + (self.centroid_px[1] - reference.centroid_px[1]).powi(2))
        .sqrt();
        if shift > tol.centroid_px {
            out.push(format!(
                "centroid moved {shift:.3} px: {:?} vs {:?} (allowed {})",
                self.centroid_px, reference.centroid_px, tol.centroid_px
            ));
        }
        let spread = self.rms_radius_px / reference.rms_radius_px.max(f64::MIN_POSITIVE);
        if (spread - 1.0).abs() > tol.spread_ratio {
            out.push(format!(
                "rms radius {spread:.4} × the reference (allowed ±{})",
                tol.spread_ratio
            ));
        }
        for (k, (a, e)) in self.rings.iter().zip(&reference.rings).enumerate() {
            if (a - e).abs() > tol.share {
                out.push(format!(
                    "ring {k}: {a:.4} of the light, reference {e:.4} (allowed ±{})",
                    tol.share
                ));
            }
        }
        for (k, (a, e)) in self.quadrants.iter().zip(&reference.quadrants).enumerate() {
            if (a - e).abs() > tol.share {
                out.push(format!(
                    "quadrant {k}: {a:.4} of the light, reference {e:.4} (allowed ±{})",
                    tol.share
                ));
            }
        }
        out
    }
}

/// How far a picture's meaning may move from its reference.
#[derive(Clone, Copy, Debug)]
pub struct PictureTolerance {
    /// |total / reference − 1|.
    pub brightness_ratio: f64,
    /// Centroid shift, pixels.
    pub centroid_px: f64,
    /// |rms radius / reference − 1|.
    pub spread_ratio: f64,
    /// Absolute change of a ring's or a quadrant's share of the light.
    pub share: f64,
}

impl PictureTolerance {
    /// Between conforming rasterisers drawing with the same HDR format, for the 256²
    /// goldens. Measured: GL llvmpipe and Vulkan lavapipe (both on f16) agree on every
    /// quantity to 1e-6 although their pixels differ; the tolerances are sized to hold
    /// on rasterisers that round further apart and still catch a changed picture
    /// (`meaning_catches_a_changed_picture`).
    ///
    /// - brightness ±3 %: dither, coverage rules and transcendental functions move
    ///   single pixels by a code value, the sum of 65,536 far less; a 10 % exposure
    ///   change moves it by more.
    /// - centroid 0.5 px: coverage rules move single sprites by a fraction of a pixel
    ///   but the centroid of 20,000 by far less; at 256² the fisheye has 0.7° per pixel,
    ///   so a 2° tilt error (~3 px) fails.
    /// - spread ±1.5 % and shares ±0.01: a sprite-size or projection change (sprites
    ///   2× wider, aperture 190° instead of 180°) moves these by several times more.
    pub const CONFORMING: Self = Self {
        brightness_ratio: 0.03,
        centroid_px: 0.5,
        spread_ratio: 0.015,
        share: 0.01,
    };
}

/// Compares `actual` with the reference PNG `tests/golden/NAME.png` by what the
/// picture means ([`PictureMeaning`] within `tol`), not by its exact pixel values, which
/// belong to one rasteriser. The reference stays a picture for people: on failure
/// `target/test-images/NAME.actual.png` and `NAME.difference.png` (|diff| × 8) are
/// written beside it. `BLESS=1` rewrites the reference; a missing reference is written
/// and the test fails (commit it).
pub fn compare_meaning(name: &str, size: [u32; 2], actual: &[u8], tol: &PictureTolerance) {
    let Some(expected) = reference_image(name, size, actual) else {
        return;
    };
    let got = PictureMeaning::of(size, actual);
    let want = PictureMeaning::of(size, &expected);
    eprintln!("golden {name}: {got:?}\n  reference {want:?}");
    let differences = got.differences(&want, tol);
    if !differences.is_empty() {
        let dir = out_dir();
        save_rgba8(&dir.join(format!("{name}.actual.png")), size, actual);
        let diff: Vec<u8> = actual
            .chunks_exact(4)
            .zip(expected.chunks_exact(4))
            .flat_map(|(a, e)| {
                [
                    a[0].abs_diff(e[0]).saturating_mul(8),
                    a[1].abs_diff(e[1]).saturating_mul(8),
                    a[2].abs_diff(e[2]).saturating_mul(8),
                    255,
                ]
            })
            .collect();
        save_rgba8(&dir.join(format!("{name}.difference.png")), size, &diff);
        panic!(
            "{name} means something else than its reference:\n  {}\nsee {} (re-bless with \
             BLESS=1)",
            differences.join("\n  "),
            dir.display()
        );
    }
}

/// The [`PictureMeaning`] of the reference `tests/golden/NAME.png`.
pub fn reference_meaning(name: &str, size: [u32; 2]) -> PictureMeaning {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    let (ref_size, rgba) = load_rgba8(&path);
    assert_eq!(ref_size, size, "reference {name} has another size");
    PictureMeaning::of(size, &rgba)
}
