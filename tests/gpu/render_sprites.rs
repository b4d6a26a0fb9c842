//! The sprite paths (`DomeSettings::sprites`): the compute splat and the CPU splat
//! against the triangles, their reference, on every scene kind the renderer draws (the two golden
//! scenes, emission in a fixed colour, a 360° fisheye's stretched rim, footprints large
//! enough for the workgroup path); frames identical run to run; the fallback to the
//! triangles where the device cannot hold the sums, and the words that say so.
//!
//! Tolerances. With an f32 HDR target both paths sum the same footprints at the same
//! pixel centres, the triangles in floats in the rasteriser's order, the compute path in
//! fixed point (2^-31 of the brightest possible peak): measured on lavapipe at most one
//! code value apart on every scene. Allowed: no pixel more than 2 code values apart
//! (the rasteriser's sub-pixel snapping of the corners and its own `exp` may round a
//! pixel the other way), and the picture's meaning within
//! [`PictureTolerance::CONFORMING`]. The CPU path with its coarse sums (the default,
//! `coarse_sprites`) draws each wide sprite within 1 % of its peak of the full-resolution
//! gaussian (docs/rendering.md, "Coarse sums"): measured at most 3 code values from the
//! triangles; allowed 4 (the 1 % in the sRGB mid-tones is 1-2 code values, on top of the
//! full-resolution path's 2), and the same picture meaning. With an f16 target (GL llvmpipe; GPUs without
//! float32 blending) the triangles lose the small increments in dense regions
//! (`render_golden::f16_accumulation_stays_near_f32`) while the compute path rounds only
//! its exact sum once: there the compute path is held to the f32 golden references, the
//! triangles' own f32 picture.

use crate::support;

use support::{PictureMeaning, PictureTolerance};
use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::{ColorQuantity, DomeRenderer, DomeSettings, GpuContext, Scene, SpritePath};

const SIZE: [u32; 2] = [256, 256];

/// A renderer with the golden cloud (20,000 particles) uploaded.
fn renderer(gpu: &GpuContext) -> DomeRenderer {
    let cloud = SyntheticCloud::new(20_000, 3, 0.5, 3.2);
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.set_scene(Scene::from_box_size([3.2; 3]));
    r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
        .unwrap();
    r
}

fn render(
    gpu: &GpuContext,
    r: &mut DomeRenderer,
    settings: &DomeSettings,
    path: SpritePath,
) -> Vec<u8> {
    render_with(gpu, r, settings, path, true)
}

/// [`render`] with the CPU path's coarse sums on or off.
fn render_with(
    gpu: &GpuContext,
    r: &mut DomeRenderer,
    settings: &DomeSettings,
    path: SpritePath,
    coarse_sprites: bool,
) -> Vec<u8> {
    r.set_settings(DomeSettings {
        sprites: path,
        coarse_sprites,
        ..settings.clone()
    })
    .unwrap();
    support::render_rgba8(gpu, r, SIZE)
}

/// The golden scenes (as `render_golden.rs` draws them) and three more.
fn scenes() -> Vec<(&'static str, DomeSettings)> {
    let fisheye = support::golden_fisheye();
    let perspective = support::golden_perspective();
    vec![
        ("fisheye", fisheye.clone()),
        ("perspective", perspective.clone()),
        // One channel carrying the frame's colour.
        (
            "fixed colour",
            DomeSettings {
                color_quantity: ColorQuantity::Fixed,
                ..perspective
            },
        ),
        // The cloud on the horizon of a 360° fisheye: sprites stretched across the
        // radius by θ / sin θ.
        (
            "360 rim",
            DomeSettings {
                aperture_deg: 360.0,
                tilt_deg: 90.0,
                framing_radius_deg: 30.0,
                ..fisheye.clone()
            },
        ),
        // σ ≈ 4-25 px: every footprint's box is over 256 pixels (the workgroup path).
        (
            "large footprints",
            DomeSettings {
                sprite_size_deg: 3.0,
                ..fisheye
            },
        ),
    ]
}

/// Pixels whose largest channel difference exceeds `limit`, and the largest difference.
fn pixel_differences(a: &[u8], b: &[u8], limit: u8) -> (usize, u8) {
    let mut over = 0;
    let mut max = 0;
    for (p, q) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
        max = max.max(d);
        if d > limit {
            over += 1;
        }
    }
    (over, max)
}

fn lit_pixels(a: &[u8]) -> usize {
    a.chunks_exact(4)
        .filter(|p| p[..3].iter().any(|&c| c > 8))
        .count()
}

#[test]
fn compute_matches_the_triangles_on_every_scene() {
    let gpu = support::gpu();
    let mut r = renderer(&gpu);
    let f32_hdr = r.hdr_format() == wgpu::TextureFormat::Rgba32Float;
    let mut failures = Vec::new();
    let variants = [
        (SpritePath::Compute, false, 2),
        (SpritePath::Cpu, false, 2),
        (SpritePath::Cpu, true, 4),
    ];
    for (name, settings, (path, coarse, limit)) in scenes()
        .into_iter()
        .flat_map(|(n, s)| variants.map(|v| (n, s.clone(), v)))
    {
        let compute = render_with(&gpu, &mut r, &settings, path, coarse);
        assert_eq!(r.sprites_in_use(&gpu.device, SIZE).path, path, "{name}");
        let name = if coarse {
            format!("{name} ({path:?}, coarse)")
        } else {
            format!("{name} ({path:?})")
        };
        let name = name.as_str();
        let triangles = render(&gpu, &mut r, &settings, SpritePath::Triangles);
        let dir = support::out_dir();
        let file = name.replace([' ', '(', ')'], "");
        support::save_rgba8(&dir.join(format!("sprites-{file}.png")), SIZE, &compute);
        support::save_rgba8(
            &dir.join(format!("sprites-{file}-triangles.png")),
            SIZE,
            &triangles,
        );
        assert!(
            lit_pixels(&compute) > 800,
            "{name}: only {} lit pixels: nothing to compare",
            lit_pixels(&compute)
        );
        let got = PictureMeaning::of(SIZE, &compute);
        if f32_hdr {
            let (over, max) = pixel_differences(&compute, &triangles, limit);
            eprintln!("{name}: largest difference {max} code values");
            if over > 0 {
                failures.push(format!(
                    "{name}: {over} pixels differ by more than {limit} (max {max})"
                ));
            }
            let want = PictureMeaning::of(SIZE, &triangles);
            for d in got.differences(&want, &PictureTolerance::CONFORMING) {
                failures.push(format!("{name}: {d}"));
            }
        } else if let Some(golden) = ["fisheye", "perspective"]
            .into_iter()
            .find(|g| name.starts_with(&format!("{g} (")))
        {
            let want = support::reference_meaning(golden, SIZE);
            for d in got.differences(&want, &PictureTolerance::CONFORMING) {
                failures.push(format!(
                    "{name} (f16 target) against its f32 reference: {d}"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Integer sums do not depend on the order the threads add in: the same frame twice is
/// the same to the bit, also after another frame has used the sums.
#[test]
fn compute_frames_are_identical_run_to_run() {
    let gpu = support::gpu();
    let mut r = renderer(&gpu);
    for (name, settings) in scenes() {
        for path in [SpritePath::Compute, SpritePath::Cpu] {
            let a = render(&gpu, &mut r, &settings, path);
            let b = render(&gpu, &mut r, &settings, path);
            assert!(a == b, "{name}: two {path:?} frames differ");
        }
    }
}

/// `auto` picks the compute path on a GPU and the triangles on a software adapter, and
/// says so; an explicit choice is kept.
#[test]
fn sprites_in_use_follows_the_settings_and_the_adapter() {
    let gpu = support::gpu();
    let mut r = renderer(&gpu);
    let software = gpu.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
    for (asked, want) in [
        (SpritePath::Compute, SpritePath::Compute),
        (SpritePath::Cpu, SpritePath::Cpu),
        (SpritePath::Triangles, SpritePath::Triangles),
        (
            SpritePath::Auto,
            if software {
                SpritePath::Cpu
            } else {
                SpritePath::Compute
            },
        ),
    ] {
        r.set_settings(DomeSettings {
            sprites: asked,
            ..DomeSettings::default()
        })
        .unwrap();
        let used = r.sprites_in_use(&gpu.device, SIZE);
        assert_eq!(used.path, want, "{asked:?}: {used}");
        if asked == SpritePath::Auto {
            let words = if software {
                "software adapter"
            } else {
                "GPU adapter"
            };
            assert!(used.to_string().contains(words), "{used}");
        }
    }
}

/// On a device whose storage buffers cannot hold a frame's sums the triangles draw it,
/// the picture is theirs to the bit, and the renderer says what was missing.
#[test]
fn a_device_too_small_for_the_sums_draws_triangles() {
    let gpu = support::gpu();
    // 256² × 1 channel × 8 bytes = 512 KiB of sums; allow 256 KiB.
    let mut limits = gpu.adapter.limits();
    limits.max_storage_buffer_binding_size = 256 * 1024;
    let (device, queue) = pollster::block_on(gpu.adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("small storage buffers"),
        required_features: gpu.device.features(),
        required_limits: limits,
        ..Default::default()
    }))
    .expect("a device with smaller limits");
    let small = GpuContext {
        queue,
        device,
        adapter: gpu.adapter.clone(),
        instance: gpu.instance.clone(),
    };
    let cloud = SyntheticCloud::new(2_000, 3, 0.5, 3.2);
    let mut r = DomeRenderer::new(
        &small.device,
        &small.queue,
        wgpu::TextureFormat::Rgba8UnormSrgb,
    )
    .unwrap();
    r.set_scene(Scene::from_box_size([3.2; 3]));
    r.upload_particles(&small.device, &small.queue, &cloud.particle_set())
        .unwrap();
    let settings = DomeSettings::default();
    let compute = render(&small, &mut r, &settings, SpritePath::Compute);
    let used = r.sprites_in_use(&small.device, SIZE);
    assert_eq!(used.path, SpritePath::Triangles, "{used}");
    let words = used.to_string();
    assert!(
        words.contains("256x256") && words.contains("524288") && words.contains("262144"),
        "{words}"
    );
    let triangles = render(&small, &mut r, &settings, SpritePath::Triangles);
    assert!(lit_pixels(&triangles) > 500);
    assert!(
        compute == triangles,
        "the fallback is not the triangles' picture"
    );
}
