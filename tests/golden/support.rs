//! Shared helpers of the render and export tests (included with `#[path]`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use vplanet::render::{GpuContext, OffscreenTarget};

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

/// Compares `actual` with the reference PNG `tests/golden/NAME.png`.
///
/// Passes when the mean absolute difference over all channels is at most `max_mean`
/// (in 8-bit code values) and at most `max_bad_fraction` of the pixels differ by more
/// than 16 code values in some channel. `BLESS=1` rewrites the reference; a missing
/// reference is written and the test fails (commit it). On failure writes
/// `target/test-images/NAME.actual.png` and `NAME.difference.png` (|diff| × 8).
pub fn compare_golden(
    name: &str,
    size: [u32; 2],
    actual: &[u8],
    max_mean: f64,
    max_bad_fraction: f64,
) {
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    if std::env::var_os("BLESS").is_some() {
        save_rgba8(&reference, size, actual);
        eprintln!("blessed {}", reference.display());
        return;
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
    let mut sum = 0u64;
    let mut bad = 0usize;
    let mut diff = Vec::with_capacity(actual.len());
    for (a, e) in actual.chunks_exact(4).zip(expected.chunks_exact(4)) {
        let mut worst = 0u8;
        for c in 0..3 {
            let d = a[c].abs_diff(e[c]);
            sum += u64::from(d);
            worst = worst.max(d);
            diff.push(d.saturating_mul(8));
        }
        diff.push(255);
        if worst > 16 {
            bad += 1;
        }
    }
    let pixels = (size[0] * size[1]) as f64;
    let mean = sum as f64 / (pixels * 3.0);
    let bad_fraction = bad as f64 / pixels;
    eprintln!("golden {name}: mean |diff| {mean:.4}, pixels off by >16: {bad_fraction:.5}");
    if mean > max_mean || bad_fraction > max_bad_fraction {
        let dir = out_dir();
        save_rgba8(&dir.join(format!("{name}.actual.png")), size, actual);
        save_rgba8(&dir.join(format!("{name}.difference.png")), size, &diff);
        panic!(
            "{name} differs from its reference: mean {mean:.4} (max {max_mean}), bad fraction \
             {bad_fraction:.5} (max {max_bad_fraction}); see {} (re-bless with BLESS=1)",
            dir.display()
        );
    }
}
