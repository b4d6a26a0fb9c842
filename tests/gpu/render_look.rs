//! Renders the synthetic cloud at a larger size for looking at (not a golden test):
//! `target/test-images/look-*.png`. Asserts only that the picture is neither empty nor
//! blown out.

use crate::support;

use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::{DomeRenderer, DomeSettings, Projection, Scene};

#[test]
fn look_at_the_cloud() {
    let gpu = support::gpu();
    let n: usize = std::env::var("LOOK_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000);
    let size: u32 = std::env::var("LOOK_SIZE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1024);
    let cloud = SyntheticCloud::new(n, 7, 0.0, 3.2);
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.set_scene(Scene::from_box_size([3.2; 3]));
    for (name, projection) in [
        ("fisheye", Projection::Fisheye),
        ("perspective", Projection::Perspective),
    ] {
        let mut s = DomeSettings {
            projection,
            ..DomeSettings::default()
        };
        if let Ok(e) = std::env::var("LOOK_EXPOSURE") {
            s.exposure = e.parse().unwrap();
        }
        if let Ok(e) = std::env::var("LOOK_SPRITE") {
            s.sprite_size_deg = e.parse().unwrap();
        }
        if let Ok(e) = std::env::var("LOOK_GAMMA") {
            s.gamma = e.parse().unwrap();
        }
        if std::env::var("LOOK_LOG").is_ok() {
            s.log_scaling = true;
        }
        if let Ok(e) = std::env::var("LOOK_DIST") {
            s.distance_box_sides = e.parse().unwrap();
        }
        if let Ok(e) = std::env::var("LOOK_PITCH") {
            s.orbit_pitch_deg = e.parse().unwrap();
        }
        if let Ok(e) = std::env::var("LOOK_TILT") {
            s.tilt_deg = e.parse().unwrap();
        }
        if std::env::var("LOOK_NOADAPT").is_ok() {
            s.adaptive_sprites = false;
        }
        r.set_settings(s).unwrap();
        r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
            .unwrap();
        let t0 = std::time::Instant::now();
        let px = support::render_rgba8(&gpu, &mut r, [size, size]);
        eprintln!(
            "{name}: {:.1} ms, range {:?}",
            t0.elapsed().as_secs_f64() * 1e3,
            r.color_range_in_use()
        );
        support::save_rgba8(
            &support::out_dir().join(format!("look-{name}.png")),
            [size, size],
            &px,
        );
        let lit = px
            .chunks_exact(4)
            .filter(|p| p[0] > 8 || p[1] > 8 || p[2] > 8)
            .count();
        let white = px
            .chunks_exact(4)
            .filter(|p| p[0] > 250 && p[1] > 250 && p[2] > 250)
            .count();
        let total = (size * size) as usize;
        assert!(lit > total / 50, "{name}: almost nothing lit ({lit})");
        assert!(
            white < total / 20,
            "{name}: blown out ({white} white pixels)"
        );
    }
}
