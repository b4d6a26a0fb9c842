//! Where particles land and how bright a uniform sky is, on the real GPU pipeline.

use crate::support;

use glam::{Vec2, Vec3};
use vplanet::render::{
    CameraMode, ColorQuantity, DomeRenderer, DomeSettings, Look, ParticleSet, Scene, ViewGeometry,
};

/// The emission look with the fixed box camera: these tests place particles at known
/// directions and check the emission brightness, so the camera must not move with them.
fn emission() -> DomeSettings {
    DomeSettings {
        look: Look::Emission,
        camera: CameraMode::Box,
        ..DomeSettings::default()
    }
}

const SIZE: [u32; 2] = [512, 512];

fn renderer(gpu: &vplanet::render::GpuContext, settings: DomeSettings) -> DomeRenderer {
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba16Float).unwrap();
    r.set_scene(Scene::from_box_size([2.0; 3]));
    r.set_settings(settings).unwrap();
    r
}

/// Places particles at dome-frame directions, at the reference distance (the camera
/// distance, where a particle has unit relative flux).
fn particles_at(geo: &ViewGeometry, dirs: &[Vec3]) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for d in dirs {
        let w = geo.camera_world + geo.world_direction_from_dome(*d) * geo.camera_distance;
        out.0.push(w.x);
        out.1.push(w.y);
        out.2.push(w.z);
    }
    out
}

fn dome_dir(theta_deg: f32, azimuth_deg: f32) -> Vec3 {
    // Azimuth from the front (image down, +y) towards the right (+x).
    let (t, a) = (theta_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(t.sin() * a.sin(), t.sin() * a.cos(), t.cos())
}

fn lum(p: &[f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// Particles at the zenith, 45°, 60° and 89° on the front meridian, and 45° at azimuth
/// 120°, land where the CPU projection predicts: the brightness centroid in a 15×15
/// window is within 0.1 px of the prediction (sprites are symmetric gaussians of
/// sigma 0.7 px sampled at pixel centres; the centroid of a sampled gaussian is exact to
/// ~1e-3 px, the rest is fp16 rounding of the HDR and output targets). Particles beyond
/// the 90° horizon draw nothing, and every pixel whose centre is more than half a pixel
/// outside the circle is exactly black.
#[test]
fn particles_land_on_predicted_pixels() {
    let gpu = support::gpu();
    let settings = DomeSettings {
        sprite_size_deg: 0.01,
        color_quantity: ColorQuantity::Fixed,
        fixed_color: [1.0, 1.0, 1.0],
        exposure: 1e-3,
        gamma: 1.0,
        ..emission()
    };
    let mut r = renderer(&gpu, settings);
    let geo = r.geometry(SIZE);
    let inside = [
        dome_dir(0.0, 0.0),
        dome_dir(45.0, 0.0),
        dome_dir(60.0, 0.0),
        dome_dir(89.0, 0.0),
        dome_dir(45.0, 120.0),
    ];
    let outside = [
        dome_dir(95.0, 30.0),
        dome_dir(120.0, -60.0),
        dome_dir(179.0, 10.0),
    ];
    let all: Vec<Vec3> = inside.iter().chain(&outside).copied().collect();
    let (x, y, z) = particles_at(&geo, &all);
    r.upload_particles(
        &gpu.device,
        &gpu.queue,
        &ParticleSet {
            x: &x,
            y: &y,
            z: &z,
            quantity: None,
            density: None,
            particle_type: None,
        },
    )
    .unwrap();
    let img = support::render_linear(&gpu, &mut r, SIZE);
    let at = |i: i32, j: i32| lum(&img[(j as u32 * SIZE[0] + i as u32) as usize]);

    // The front meridian is straight down the frame (fulldome convention).
    let front = geo.pixel_from_direction(dome_dir(60.0, 0.0)).unwrap();
    assert!(
        (front.x - 256.0).abs() < 1e-3 && front.y > 256.0,
        "front is down: {front}"
    );

    let mut claimed = vec![false; img.len()];
    for d in inside {
        let p = geo.pixel_from_direction(d).unwrap();
        let (ci, cj) = (p.x.floor() as i32, p.y.floor() as i32);
        let (mut sum, mut acc) = (0.0f32, Vec2::ZERO);
        for j in cj - 7..=cj + 7 {
            for i in ci - 7..=ci + 7 {
                if i < 0 || j < 0 || i >= SIZE[0] as i32 || j >= SIZE[1] as i32 {
                    continue;
                }
                let v = at(i, j);
                sum += v;
                acc += Vec2::new(i as f32 + 0.5, j as f32 + 0.5) * v;
                claimed[(j as u32 * SIZE[0] + i as u32) as usize] = true;
            }
        }
        assert!(sum > 0.0, "nothing drawn for {d:?} (predicted {p})");
        let centroid = acc / sum;
        eprintln!(
            "direction {d:?}: predicted {p}, centroid {centroid}, error {:.4} px",
            centroid.distance(p)
        );
        assert!(
            centroid.distance(p) < 0.1,
            "{d:?}: predicted {p}, drawn at {centroid}"
        );
    }
    let centre = geo.centre_px;
    for j in 0..SIZE[1] {
        for i in 0..SIZE[0] {
            let k = (j * SIZE[0] + i) as usize;
            let v = img[k];
            let p = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
            if p.distance(centre) > geo.radius_px + 0.5 {
                assert_eq!(v, [0.0; 3], "drawn outside the circle at ({i}, {j})");
            } else if !claimed[k] {
                assert!(
                    lum(&v) == 0.0,
                    "stray light at ({i}, {j}): {v:?} (from a particle beyond the horizon?)"
                );
            }
        }
    }
}

/// An isotropic shell around the camera (Fibonacci sphere, 400,000 particles) gives a
/// flat surface brightness from the zenith to 87°: annulus means stay within 2 % of the
/// zenith annulus. Without the sin θ / θ correction the 80-87° annulus would read about
/// 0.69 of the centre. The 2 % allows for the finite point set and fp16 accumulation;
/// the tone curve is inverted exactly (`x = -ln(1 - y)`) so the check is in linear HDR.
#[test]
fn uniform_sky_is_flat_to_the_rim() {
    let gpu = support::gpu();
    let exposure = 0.5;
    let settings = DomeSettings {
        sprite_size_deg: 0.6,
        color_quantity: ColorQuantity::Fixed,
        fixed_color: [1.0, 1.0, 1.0],
        exposure,
        gamma: 1.0,
        adaptive_sprites: false,
        ..emission()
    };
    let mut r = renderer(&gpu, settings);
    let geo = r.geometry(SIZE);
    let n = 400_000;
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let dirs: Vec<Vec3> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let rr = (1.0 - z * z).sqrt();
            let phi = golden * i as f32;
            Vec3::new(rr * phi.cos(), rr * phi.sin(), z)
        })
        .collect();
    let (x, y, z) = particles_at(&geo, &dirs);
    r.upload_particles(
        &gpu.device,
        &gpu.queue,
        &ParticleSet {
            x: &x,
            y: &y,
            z: &z,
            quantity: None,
            density: None,
            particle_type: None,
        },
    )
    .unwrap();
    let img = support::render_linear(&gpu, &mut r, SIZE);
    let bands = [
        (0.0, 10.0),
        (20.0, 30.0),
        (40.0, 50.0),
        (60.0, 70.0),
        (80.0, 87.0),
    ];
    let mut means = Vec::new();
    for (lo, hi) in bands {
        let (mut sum, mut count) = (0.0f64, 0usize);
        for j in 0..SIZE[1] {
            for i in 0..SIZE[0] {
                let p = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                let theta = p.distance(geo.centre_px) / geo.radius_px * 90.0;
                if theta >= lo && theta < hi {
                    let y = lum(&img[(j * SIZE[0] + i) as usize]).min(0.999_99);
                    sum += f64::from(-(1.0 - y).ln() / exposure);
                    count += 1;
                }
            }
        }
        means.push(sum / count as f64);
    }
    eprintln!("surface brightness by annulus {bands:?}: {means:?}");
    // BRIGHTNESS is the documented brightness of an isotropic sky.
    let expected = f64::from(vplanet::render::renderer::BRIGHTNESS);
    assert!(
        (means[0] / expected - 1.0).abs() < 0.03,
        "zenith {:.4} vs expected {expected}",
        means[0]
    );
    for (band, m) in bands.iter().zip(&means) {
        let rel = m / means[0];
        assert!(
            (rel - 1.0).abs() < 0.02,
            "annulus {band:?}: {rel:.4} of the zenith"
        );
    }
}
