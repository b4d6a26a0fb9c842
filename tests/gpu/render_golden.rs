//! Golden images: 256² renders of a fixed seeded particle set, fisheye and perspective,
//! against `tests/golden/*.png`, compared by what the picture means.
//!
//! The pass/fail is [`support::PictureMeaning`]: total light, where it lands (centroid,
//! rms spread), its radial profile and its share per quadrant, within
//! [`support::PictureTolerance::CONFORMING`] (each tolerance justified there). Those hold
//! on any conforming rasteriser and with either HDR format; exact pixel values do not
//! (GL llvmpipe and Vulkan lavapipe differed by more than 16 code values in 1.9 % of the
//! fisheye's pixels, mostly where the f16 and f32 accumulation round differently).
//! `meaning_catches_a_changed_picture` shows the tolerances still catch small changes
//! of tilt, exposure, sprite size and aperture. Byte identity is checked where it holds:
//! two renders on the same adapter. The PNGs stay as pictures for people; re-bless with
//! `BLESS=1 cargo test`.

use crate::support;

use support::{PictureMeaning, PictureTolerance};
use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::{DomeRenderer, DomeSettings, GpuContext, Scene, SpritePath};

const SIZE: [u32; 2] = [256, 256];

/// Renders the golden cloud with `settings`; `hdr`: force this HDR accumulation format
/// (`None`: the renderer's choice for the device).
fn render(gpu: &GpuContext, settings: DomeSettings, hdr: Option<wgpu::TextureFormat>) -> Vec<u8> {
    render_by(gpu, settings, hdr).0
}

/// As [`render`], with the sprite path that drew it.
fn render_by(
    gpu: &GpuContext,
    settings: DomeSettings,
    hdr: Option<wgpu::TextureFormat>,
) -> (Vec<u8>, SpritePath) {
    let cloud = SyntheticCloud::new(20_000, 3, 0.5, 3.2);
    let output = wgpu::TextureFormat::Rgba8UnormSrgb;
    let mut r = match hdr {
        None => DomeRenderer::new(&gpu.device, &gpu.queue, output).unwrap(),
        Some(f) => DomeRenderer::with_hdr_format(&gpu.device, &gpu.queue, output, f).unwrap(),
    };
    if let Some(f) = hdr {
        assert_eq!(r.hdr_format(), f);
    }
    r.set_scene(Scene::from_box_size([3.2; 3]));
    r.set_settings(settings).unwrap();
    r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
        .unwrap();
    let path = r.sprites_in_use(&gpu.device, SIZE).path;
    (support::render_rgba8(gpu, &mut r, SIZE), path)
}

use support::{golden_fisheye as fisheye, golden_perspective as perspective};

/// The reference of `name` for an HDR format and sprite path: `NAME-f16.png` for the
/// triangles blended in f16, `NAME.png` for everything else (the triangles in f32; the
/// compute and CPU paths, whose fixed-point sums are rounded once into any format).
/// Blending in f16 draws a measurably different picture in the column-density look
/// (`f16_accumulation_stays_near_f32`), so it has its own reference, and any rasteriser
/// must match the one of the path it runs.
fn reference_name(name: &str, hdr: wgpu::TextureFormat, path: SpritePath) -> String {
    match (hdr, path) {
        (wgpu::TextureFormat::Rgba16Float, SpritePath::Triangles) => format!("{name}-f16"),
        _ => name.to_string(),
    }
}

fn golden(name: &str, settings: DomeSettings, hdr: Option<wgpu::TextureFormat>) {
    let gpu = support::gpu();
    let (a, path) = render_by(&gpu, settings.clone(), hdr);
    // Byte identity where it holds: the same adapter, twice.
    let b = render(&gpu, settings, hdr);
    assert!(
        a == b,
        "{name}: two renders on {} differ",
        gpu.adapter_summary()
    );
    let format = hdr.unwrap_or_else(|| vplanet::render::preferred_hdr_format(&gpu.device));
    support::compare_meaning(
        &reference_name(name, format, path),
        SIZE,
        &a,
        &PictureTolerance::CONFORMING,
    );
}

/// The f16 path against the f32 reference: how far apart the two pictures are, bounded
/// so that it cannot silently grow. Measured (lavapipe forced to f16, and GL llvmpipe,
/// which agree to 1e-6): the fisheye's total light 1.22 × the f32 picture's, its rms
/// radius 1.035 ×, 0.022 of the light moved from ring 1 to ring 2; the perspective
/// within [`PictureTolerance::CONFORMING`]. Half floats carry 11 significant bits, so in
/// the cloud's dense core, where thousands of sprites overlap, the small increments of
/// each sprite round away: the core's column density comes out low, the range's top
/// (a high percentile of it) with it, and every pixel brighter (docs/rendering.md,
/// "Adapters"). Bounds: brightness +30 %, spread 5 %, shares 0.03, centroid 0.5 px.
#[test]
fn f16_accumulation_stays_near_f32() {
    let gpu = support::gpu();
    let tol = PictureTolerance {
        brightness_ratio: 0.30,
        centroid_px: 0.5,
        spread_ratio: 0.05,
        share: 0.03,
    };
    for (name, settings) in [("fisheye", fisheye()), ("perspective", perspective())] {
        let settings = triangles(settings);
        let f16 = render(&gpu, settings, Some(wgpu::TextureFormat::Rgba16Float));
        let got = PictureMeaning::of(SIZE, &f16);
        let want = support::reference_meaning(name, SIZE);
        let d = got.differences(&want, &tol);
        assert!(d.is_empty(), "{name}, f16 against f32: {d:?}");
    }
}

/// `settings` drawn by the triangles (the f16 references are theirs).
fn triangles(settings: DomeSettings) -> DomeSettings {
    DomeSettings {
        sprites: SpritePath::Triangles,
        ..settings
    }
}

/// The compute and CPU paths into an f16 target: their sums are rounded once, so they
/// draw the f32 picture, not the f16 triangles' one.
#[test]
fn sums_into_f16_draw_the_f32_reference() {
    for path in [SpritePath::Compute, SpritePath::Cpu] {
        for (name, settings) in [("fisheye", fisheye()), ("perspective", perspective())] {
            let settings = DomeSettings {
                sprites: path,
                ..settings
            };
            golden(name, settings, Some(wgpu::TextureFormat::Rgba16Float));
        }
    }
}

#[test]
fn golden_fisheye() {
    golden("fisheye", fisheye(), None);
}

#[test]
fn golden_perspective() {
    golden("perspective", perspective(), None);
}

/// The f16 HDR path, as a GPU without float32 blending (and every GL adapter) gets it,
/// forced on this adapter through the renderer's construction, against the f16
/// references within the same tolerances.
#[test]
fn golden_fisheye_f16_accumulation() {
    golden(
        "fisheye",
        triangles(fisheye()),
        Some(wgpu::TextureFormat::Rgba16Float),
    );
}

#[test]
fn golden_perspective_f16_accumulation() {
    golden(
        "perspective",
        triangles(perspective()),
        Some(wgpu::TextureFormat::Rgba16Float),
    );
}

/// The tolerances are not so loose that a changed picture passes: a 2° tilt, 10 % more
/// exposure, sprites twice as wide and a 190° aperture each fail against the fisheye
/// reference, while the unchanged render passes.
#[test]
fn meaning_catches_a_changed_picture() {
    let gpu = support::gpu();
    let tol = PictureTolerance::CONFORMING;
    let base = PictureMeaning::of(SIZE, &render(&gpu, fisheye(), None));
    assert!(base.differences(&base, &tol).is_empty());
    let changed = [
        (
            "tilt 22°",
            DomeSettings {
                tilt_deg: 22.0,
                ..fisheye()
            },
        ),
        (
            "exposure × 1.1",
            DomeSettings {
                exposure: fisheye().exposure * 1.1,
                ..fisheye()
            },
        ),
        (
            "sprites × 2",
            DomeSettings {
                sprite_size_deg: 1.0,
                ..fisheye()
            },
        ),
        (
            "aperture 190°",
            DomeSettings {
                aperture_deg: 190.0,
                ..fisheye()
            },
        ),
    ];
    for (what, settings) in changed {
        let m = PictureMeaning::of(SIZE, &render(&gpu, settings, None));
        let d = m.differences(&base, &tol);
        eprintln!("{what}: {d:?}");
        assert!(!d.is_empty(), "{what} passes as the same picture: {m:?}");
    }
}
