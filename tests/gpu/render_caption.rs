//! Captions on the dome on the real GPU pipeline (Mesa's lavapipe): where
//! the caption lights pixels against the CPU model of its geometry, its curvature near
//! the horizon, opacity / fade 0, and a show export that shows it from its key on.

use crate::support;

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;
use vplanet::export::{ExportControl, ExportOptions, SyntheticSource, run_export_with_source};
use vplanet::render::caption_text::{CaptionBitmap, rasterise};
use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::{CaptionSpec, DomeRenderer, DomeSettings, Projection, Scene};
use vplanet::show::{Base, Show, parse::parse};

fn renderer(gpu: &vplanet::render::GpuContext, settings: DomeSettings) -> DomeRenderer {
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.set_scene(Scene::from_box_size([2.0; 3]));
    r.set_settings(settings).unwrap();
    r
}

/// The red channel (white text: all channels equal) of an RGBA8 image, 0..=1.
fn red(rgba: &[u8]) -> Vec<f32> {
    rgba.chunks_exact(4)
        .map(|p| f32::from(p[0]) / 255.0)
        .collect()
}

/// Bilinear sample of the bitmap's text coverage at texture coordinates (s, t).
fn ink_at(b: &CaptionBitmap, st: [f32; 2]) -> f32 {
    let [w, h] = b.size_px;
    let x = (st[0] * w as f32 - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (st[1] * h as f32 - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let t = |x: u32, y: u32| f32::from(b.texels[(y * w + x) as usize][0]) / 255.0;
    (t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx) * (1.0 - fy)
        + (t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx) * fy
}

/// The CPU model of the caption: per pixel, the text coverage where the pixel centre's
/// direction (the CPU inverse projection) meets the sign (`CaptionPlane`, the plane the
/// renderer uses), sampled from the CPU bitmap.
fn predicted_ink(r: &DomeRenderer, spec: &CaptionSpec, size: [u32; 2]) -> Vec<f32> {
    let geo = r.geometry(size);
    let plane = r.caption_plane().expect("a caption is set");
    let bitmap = rasterise(&spec.text, 8192);
    let mut out = vec![0.0; (size[0] * size[1]) as usize];
    for y in 0..size[1] {
        for x in 0..size[0] {
            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            if let Some(st) = geo
                .direction_from_pixel(p)
                .and_then(|d| plane.texture_coordinates(d))
            {
                out[(y * size[0] + x) as usize] = ink_at(&bitmap, st);
            }
        }
    }
    out
}

/// Weighted centroid (pixel centres) of `w` over the pixels where `keep(x, y)`, and the
/// total weight.
fn centroid(w: &[f32], size: [u32; 2], keep: impl Fn(u32, u32) -> bool) -> (Vec2, f32) {
    let (mut s, mut sum) = (Vec2::ZERO, 0.0);
    for y in 0..size[1] {
        for x in 0..size[0] {
            let v = w[(y * size[0] + x) as usize];
            if v > 0.0 && keep(x, y) {
                s += v * Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                sum += v;
            }
        }
    }
    (s / sum.max(1e-12), sum)
}

fn save(name: &str, size: [u32; 2], rgba: &[u8]) {
    support::save_rgba8(&support::out_dir().join(name), size, rgba);
}

const SIZE: [u32; 2] = [768, 768];

/// A caption at (alt 35°, az 40°) lights pixels around where the CPU model predicts:
/// the ink centroid within 0.6 px of the prediction, the total ink within 5 %. The GPU
/// samples box-filtered mip levels (about level 1 here: 7° capitals are 30 px against
/// the bitmap's 64 texels; a 2 × 2 box of an odd-sized level is off by up to half a
/// texel of the level below, about 0.5 px on screen) and the 8-bit output rounds; the
/// CPU model samples level 0 bilinearly. Measured on lavapipe: 0.36 px and +1.1 % ink
/// (fisheye), 0.19 px and +0.4 % (perspective). Nothing is lit on the opposite half of
/// the dome (every byte 0 there), and the halo darkens, never lights. The same in the
/// perspective view.
#[test]
fn caption_lands_where_the_geometry_predicts() {
    let gpu = support::gpu();
    let mut r = renderer(&gpu, DomeSettings::default());
    let spec = CaptionSpec {
        size_deg: 7.0,
        ..CaptionSpec::new("Sagittarius δ", 35.0, 40.0)
    };
    r.set_caption(Some(&spec)).unwrap();
    let rgba = support::render_rgba8(&gpu, &mut r, SIZE);
    save("caption-placement.png", SIZE, &rgba);
    let got = red(&rgba);
    let want = predicted_ink(&r, &spec, SIZE);
    let (cg, sg) = centroid(&got, SIZE, |_, _| true);
    let (cw, sw) = centroid(&want, SIZE, |_, _| true);
    eprintln!("fisheye: centroid {cg} vs model {cw}, ink {sg} vs {sw}");
    assert!(sw > 2000.0, "the model predicts ink: {sw}");
    assert!(
        (cg - cw).length() < 0.6,
        "centroid {cg} vs predicted {cw} (ink {sg} vs {sw})"
    );
    assert!((sg / sw - 1.0).abs() < 0.05, "ink {sg} vs predicted {sw}");
    // The opposite side: az 220°, i.e. the half-plane of the image facing away from
    // the caption's azimuth through the centre.
    let az = 40f32.to_radians();
    let toward = Vec2::new(az.sin(), az.cos());
    let c = Vec2::new(SIZE[0] as f32, SIZE[1] as f32) * 0.5;
    for y in 0..SIZE[1] {
        for x in 0..SIZE[0] {
            let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - c;
            if p.dot(toward) < 0.0 {
                let i = ((y * SIZE[0] + x) * 4) as usize;
                assert_eq!(&rgba[i..i + 3], &[0, 0, 0], "lit at ({x}, {y})");
            }
        }
    }
    // White text: every lit pixel is grey (R = G = B).
    assert!(rgba.chunks_exact(4).all(|p| p[0] == p[1] && p[1] == p[2]));

    // The same caption in the perspective view, which looks along the camera's
    // forward direction (tilt 55: alt 35°, az 0 on the dome): the dome-fixed caption
    // is where the dome shows it relative to that direction, 5° to its right.
    let mut p = renderer(
        &gpu,
        DomeSettings {
            projection: Projection::Perspective,
            perspective_fov_deg: 60.0,
            ..DomeSettings::default()
        },
    );
    let spec = CaptionSpec {
        size_deg: 4.0,
        ..CaptionSpec::new("Sagittarius δ", 35.0, 5.0)
    };
    p.set_caption(Some(&spec)).unwrap();
    let rgba = support::render_rgba8(&gpu, &mut p, SIZE);
    save("caption-perspective.png", SIZE, &rgba);
    let (cg, sg) = centroid(&red(&rgba), SIZE, |_, _| true);
    let (cw, sw) = centroid(&predicted_ink(&p, &spec, SIZE), SIZE, |_, _| true);
    eprintln!("perspective: centroid {cg} vs model {cw}, ink {sg} vs {sw}");
    assert!(sw > 2000.0, "the model predicts ink: {sw}");
    assert!((cg - cw).length() < 0.6, "perspective: {cg} vs {cw}");
    assert!((sg / sw - 1.0).abs() < 0.05, "perspective ink {sg} vs {sw}");
    assert!(
        cw.x > SIZE[0] as f32 * 0.5 + 20.0,
        "right of the forward direction: {cw}"
    );
}

/// The 360° equirect frame (six 90° perspective faces, resampled) shows a dome-fixed
/// caption where the fisheye shows it relative to the camera's forward direction: a
/// caption at alt 35°, az 56° (tilt 55°: forward is alt 35°, az 0), at about 44° of
/// longitude in the camera frame, straddles the front and right faces' edge at 45°, and its ink centroid is within 1 px of the CPU model's
/// (the 0.6 px of the direct views plus the panorama's bilinear resampling, symmetric
/// but a second 8-bit rounding; measured 0.51 px), the ink total within 5 % (+2.9 %).
/// (The text is slanted in this frame: the dome's horizontal seen 44° to the right of a
/// camera pitched 35° up.)
#[test]
fn the_equirect_frame_shows_the_caption_across_a_face_edge() {
    use vplanet::render::caption::caption_plane;
    use vplanet::render::panorama::{FACE_FORMAT, PanoramaKind, PanoramaPass};
    use vplanet::render::projection360::equirect_direction_from_pixel;
    let gpu = support::gpu();
    let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT).unwrap();
    r.set_scene(Scene::from_box_size([2.0; 3]));
    let settings = DomeSettings::default();
    r.set_settings(settings.clone()).unwrap();
    let spec = CaptionSpec {
        size_deg: 6.0,
        ..CaptionSpec::new("Edge", 35.0, 56.0)
    };
    r.set_caption(Some(&spec)).unwrap();
    let kind = PanoramaKind::Equirect;
    let size = kind.frame_size(512);
    let mut pass =
        PanoramaPass::new(&gpu.gpu(), kind, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let target = vplanet::render::OffscreenTarget::new(
        &gpu.device,
        size,
        wgpu::TextureFormat::Rgba8UnormSrgb,
    )
    .unwrap();
    pass.render(&gpu.device, &gpu.queue, &mut r, target.view(), size)
        .unwrap();
    let rgba = target.read_rgba8(&gpu.device, &gpu.queue).unwrap();
    save("caption-equirect.png", size, &rgba);
    // The model: the faces' perspective frame is the camera frame of the equirect.
    let bitmap = rasterise(&spec.text, 8192);
    let face_settings = DomeSettings {
        projection: Projection::Perspective,
        ..settings
    };
    let plane = caption_plane(&spec, bitmap.size_px, bitmap.cap_px, &face_settings);
    let fsize = Vec2::new(size[0] as f32, size[1] as f32);
    let mut want = vec![0.0; (size[0] * size[1]) as usize];
    for y in 0..size[1] {
        for x in 0..size[0] {
            let d = equirect_direction_from_pixel(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), fsize);
            if let Some(st) = plane.texture_coordinates(d) {
                want[(y * size[0] + x) as usize] = ink_at(&bitmap, st);
            }
        }
    }
    let (cg, sg) = centroid(&red(&rgba), size, |_, _| true);
    let (cw, sw) = centroid(&want, size, |_, _| true);
    eprintln!("equirect: centroid {cg} vs model {cw}, ink {sg} vs {sw}");
    assert!(sw > 200.0, "the model predicts ink: {sw}");
    // The face edge at 45° to the right of forward: the caption lies on both sides.
    let edge_x = fsize.x * (0.5 + 45.0 / 360.0);
    let (_, left) = centroid(&want, size, |x, _| (x as f32) < edge_x);
    let (_, right) = centroid(&want, size, |x, _| (x as f32) >= edge_x);
    assert!(
        left > 0.2 * sw && right > 0.2 * sw,
        "straddles: {left} | {right}"
    );
    assert!((cg - cw).length() < 1.0, "equirect: {cg} vs {cw}");
    assert!((sg / sw - 1.0).abs() < 0.05, "equirect ink {sg} vs {sw}");
}

/// A long caption just above the front horizon (alt 8°, az 0: the bottom of the
/// domemaster) is curved in the domemaster: its two ends are higher in the image than
/// its middle. The sign is flat, so its text line is a great circle through the centre
/// direction, tangent to the circle of constant altitude there; the rendered sagitta
/// (the middle's y minus the mean of the ends' y, ink centroids of the left, middle and
/// right 12 % of the text) matches the CPU model's to 1 px (about the 0.6 px of the
/// centroids above, for a difference of two; measured 50.10 vs 50.15 px), and it is far from 0 (a straight line) and below the sagitta of the
/// circle of constant altitude 8° through the same ends.
#[test]
fn a_horizontal_caption_near_the_horizon_is_curved() {
    let gpu = support::gpu();
    let settings = DomeSettings {
        tilt_deg: 0.0,
        ..DomeSettings::default()
    };
    let mut r = renderer(&gpu, settings);
    let spec = CaptionSpec {
        size_deg: 4.0,
        ..CaptionSpec::new("H".repeat(22), 8.0, 0.0)
    };
    r.set_caption(Some(&spec)).unwrap();
    let rgba = support::render_rgba8(&gpu, &mut r, SIZE);
    save("caption-horizon.png", SIZE, &rgba);
    let got = red(&rgba);
    let want = predicted_ink(&r, &spec, SIZE);
    let lit_x: Vec<u32> = (0..SIZE[0])
        .filter(|&x| (0..SIZE[1]).any(|y| want[(y * SIZE[0] + x) as usize] > 0.5))
        .collect();
    let (x0, x1) = (lit_x[0] as f32, *lit_x.last().unwrap() as f32);
    let span = x1 - x0;
    assert!(span > 300.0, "a long caption: {span} px");
    let sagitta = |w: &[f32]| {
        let band = |a: f32, b: f32| centroid(w, SIZE, |x, _| (a..b).contains(&(x as f32))).0.y;
        let k = 0.12 * span;
        let left = band(x0, x0 + k);
        let right = band(x1 - k, x1 + 1.0);
        let mid = band(0.5 * (x0 + x1) - 0.5 * k, 0.5 * (x0 + x1) + 0.5 * k);
        (mid - 0.5 * (left + right), left, right)
    };
    let (s_got, l, rr) = sagitta(&got);
    let (s_want, _, _) = sagitta(&want);
    // The circle of constant altitude through the ends: a circle about the image
    // centre, so the middle would be at the ends' radius.
    let c = Vec2::new(SIZE[0] as f32, SIZE[1] as f32) * 0.5;
    let end = Vec2::new(x0 + 0.06 * span, 0.5 * (l + rr)) - c;
    let s_alt_circle = end.length() - end.y;
    eprintln!("sagitta: rendered {s_got} px, model {s_want}, altitude circle {s_alt_circle}");
    assert!(
        (s_got - s_want).abs() < 1.0,
        "sagitta {s_got} px vs the model's {s_want}"
    );
    assert!(s_got > 10.0, "curved: sagitta {s_got} px");
    // The two differ by the altitude the great circle loses towards the ends
    // (sin alt = sin 8° · cos φ: 1.9° at φ = 40°, about 8 px here; measured 6.3 px).
    assert!(
        s_alt_circle - s_got > 3.0,
        "a great circle, not the altitude circle ({s_alt_circle} px)"
    );
}

/// Opacity 0 leaves the frame byte-identical to no caption (a cloud behind it), fade 0
/// leaves it black (every byte 0), and opacity 1 changes it (so the test can fail).
#[test]
fn opacity_and_fade_zero_draw_nothing() {
    let gpu = support::gpu();
    let cloud = SyntheticCloud::new(20_000, 5, 0.0, 2.0);
    let settings = DomeSettings {
        tilt_deg: 0.0,
        ..DomeSettings::default()
    };
    let mut r = renderer(&gpu, settings.clone());
    r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
        .unwrap();
    let size = [256, 256];
    let plain = support::render_rgba8(&gpu, &mut r, size);
    let spec = CaptionSpec::new("OVER THE CORE", 90.0, 0.0);
    r.set_caption(Some(&CaptionSpec {
        opacity: 0.0,
        ..spec.clone()
    }))
    .unwrap();
    assert!(
        support::render_rgba8(&gpu, &mut r, size) == plain,
        "opacity 0"
    );
    r.set_caption(Some(&spec)).unwrap();
    let shown = support::render_rgba8(&gpu, &mut r, size);
    let changed = shown.iter().zip(&plain).filter(|(a, b)| a != b).count();
    assert!(changed > 500, "opacity 1 draws: {changed} bytes changed");
    r.set_settings(DomeSettings {
        fade: 0.0,
        ..settings
    })
    .unwrap();
    let black = support::render_rgba8(&gpu, &mut r, size);
    assert!(
        black.chunks_exact(4).all(|p| p[..3] == [0, 0, 0]),
        "fade 0 with a caption is black"
    );
    let err = r
        .set_caption(Some(&CaptionSpec {
            size_deg: 90.0,
            ..spec
        }))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("caption_size_deg") && err.contains("0.2..=30"),
        "{err}"
    );
}

fn frame_rgb(opts: &ExportOptions, index: u64) -> Vec<u8> {
    let file = std::fs::File::open(opts.frame_path(index)).unwrap();
    let mut dec = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; dec.output_buffer_size().unwrap()];
    dec.next_frame(&mut buf).unwrap();
    buf
}

/// A show export (a frozen synthetic cloud, 4 frames per second) with a caption key at
/// t = 1 s: frames 0-3 are identical (no caption yet), frame 4 shows it: it differs from
/// frame 3 only inside the caption's sign (the pixels the CPU model says it covers,
/// grown by 2 px for the halo's blur), and the sign's pixels are brighter on average
/// there (white text over the cloud).
#[test]
fn a_show_export_shows_the_caption_from_its_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-show/caption");
    let _ = std::fs::remove_dir_all(&dir);
    let text = "[[key]]\nt = 0\ntime_scale = 0\n\
                [[key]]\nt = 1\ncaption = \"δ = 0.5\"\ncaption_alt_deg = 40\n\
                caption_az_deg = -20\ncaption_size_deg = 6\n";
    let show = Show::new(parse(text, "caption.toml").unwrap(), Base::default());
    let sets = vec!["simulation.grid=32".to_string()];
    let presets = show.load_presets(Some("two-arms"), &sets).unwrap();
    let (fps, frames) = (4.0, 6);
    let opts = ExportOptions {
        preset: "two-arms".into(),
        overrides: sets,
        out_dir: dir.clone(),
        fps,
        duration_s: frames as f64 / fps,
        size_px: 512,
        encoder_threads: 1,
        sim_threads: 1,
        plan: Some(Arc::new(show.plan(&presets, fps, frames))),
        ..ExportOptions::default()
    };
    run_export_with_source(&opts, false, &ExportControl::new(), || {
        Ok(SyntheticSource::new(20_000, 3))
    })
    .unwrap();
    let f0 = frame_rgb(&opts, 0);
    for k in 1..4 {
        assert!(
            frame_rgb(&opts, k) == f0,
            "frame {k}: no caption before t = 1"
        );
    }
    let f4 = frame_rgb(&opts, 4);
    // Where the caption should be: the same frame settings and caption on a renderer.
    let gpu = support::gpu();
    let mut r = renderer(&gpu, opts.frame_settings(4));
    let spec = opts.frame_caption(4).expect("a caption at t = 1");
    assert_eq!(spec.size_deg, 6.0);
    r.set_caption(Some(&spec)).unwrap();
    let geo = r.geometry([512, 512]);
    let plane = r.caption_plane().unwrap();
    let mut changed = 0;
    let (mut inside_gain, mut inside_n) = (0i64, 0i64);
    for y in 0..512u32 {
        for x in 0..512u32 {
            let i = ((y * 512 + x) * 3) as usize;
            let near_sign = [-2.0f32, 0.0, 2.0].iter().any(|&dy| {
                [-2.0f32, 0.0, 2.0].iter().any(|&dx| {
                    let p = Vec2::new(x as f32 + 0.5 + dx, y as f32 + 0.5 + dy);
                    geo.direction_from_pixel(p)
                        .and_then(|d| plane.texture_coordinates(d))
                        .is_some()
                })
            });
            if f4[i..i + 3] != f0[i..i + 3] {
                changed += 1;
                assert!(near_sign, "frame 4 changed at ({x}, {y}), off the caption");
            }
            if near_sign {
                inside_gain += i64::from(f4[i]) - i64::from(f0[i]);
                inside_n += 1;
            }
        }
    }
    eprintln!("show export: {changed} pixels changed, gain {inside_gain} over {inside_n}");
    assert!(
        changed > 300,
        "the caption is drawn: {changed} pixels changed"
    );
    assert!(
        inside_gain > 0,
        "white text brightens its sign: {inside_gain} / {inside_n}"
    );
}
