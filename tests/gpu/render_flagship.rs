//! The dome shows what `src/analysis` finds: the flagship (`two-arms`) at t = 6, rendered
//! with the default column-density look and the face-on camera.
//!
//! Fixture: `tests/fixtures/two_arms_t6.bin`, the real state of the `two-arms` preset
//! (1M particles, 128³, isolated gravity, relative δ = 0.5; 1396 steps, the run of
//! docs/reproduction.md section 7) at t = 6, every 10th particle by id (100,000), with
//! each particle's cell density from the full run. Written by
//! `cargo run --release --example flagship -- simulate` (about 50 min of CPU on 2 loaded
//! cores). Representative: the subsample is unbiased (ids are assigned before the run, in
//! the order the initial sphere is sampled), so its projected map has the full run's
//! m = 2 pattern with 10× the shot noise: A2 noise floor sqrt(π/4N) ≈ 0.013 for the
//! ≈ 5,000 particles of an annulus, against the arms' A2 ≈ 0.3-0.5 there.

use crate::flagship_fixture;
use crate::support;

use std::path::Path;

use flagship_fixture::State;
use glam::{Vec2, Vec3};
use vplanet::analysis::project_face_on;
use vplanet::render::camera::angular_momentum_axis;
use vplanet::render::{DomeRenderer, DomeSettings, ParticleSet, Scene, ViewAxis};
use vplanet::sim::Particles;

const SIZE: [u32; 2] = [1024, 1024];

fn fixture() -> State {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/two_arms_t6.bin");
    State::read(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The default look, face-on. The subsample has 1/10 of the particles, so the sprites
/// are sqrt(10) ≈ 3.2× wider (0.38° instead of 0.12°) to keep the same particles per
/// sprite footprint as the 1M show; nothing else differs from the defaults.
fn face_on() -> DomeSettings {
    DomeSettings {
        view_axis: ViewAxis::FaceOn,
        sprite_size_deg: 0.38,
        ..DomeSettings::default()
    }
}

fn renderer(gpu: &vplanet::render::GpuContext, s: &State, settings: DomeSettings) -> DomeRenderer {
    let mut r =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    r.set_scene(Scene::from_box_size([s.box_side; 3]));
    r.set_settings(settings).unwrap();
    upload(gpu, &mut r, s);
    r
}

fn upload(gpu: &vplanet::render::GpuContext, r: &mut DomeRenderer, s: &State) {
    r.upload_particles(
        &gpu.device,
        &gpu.queue,
        &ParticleSet {
            x: &s.x,
            y: &s.y,
            z: &s.z,
            quantity: Some(&s.density),
            density: Some(&s.density),
            particle_type: None,
        },
    )
    .unwrap();
}

/// |Σ w e^{2iφ}| / Σ w over samples (φ, w).
fn m2(samples: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut re, mut im, mut sum) = (0.0, 0.0, 0.0);
    for (phi, w) in samples {
        re += w * (2.0 * phi).cos();
        im += w * (2.0 * phi).sin();
        sum += w;
    }
    re.hypot(im) / sum.max(1e-300)
}

/// The disk axis found from the positions alone is the angular-momentum axis (within
/// 2°: the disk is flat, flattening 0.96, and L_z is conserved to 0.2 % in this run).
#[test]
fn disk_axis_is_the_angular_momentum_axis() {
    let s = fixture();
    let gpu = support::gpu();
    let r = renderer(&gpu, &s, face_on());
    let c = r.cloud_frame().expect("cloud frame");
    let l = angular_momentum_axis(c.centre, [&s.x, &s.y, &s.z], [&s.vx, &s.vy, &s.vz])
        .expect("angular momentum");
    let angle = c.axis.dot(l).clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!(
        "disk axis {} vs L {l}: {angle:.2}°, flattening {}",
        c.axis, c.flattening
    );
    assert!(angle < 2.0, "disk axis {} vs L {l}: {angle}°", c.axis);
    assert!(c.flattening > 0.8, "flattening {}", c.flattening);
}

/// The face-on dome image shows the two arms as strongly as the CPU projected map: the
/// m = 2 amplitude of the image's linear luminance in the annulus of the arms is at least
/// 0.8 of the m = 2 amplitude of the projected surface density (src/analysis,
/// `project_face_on`) in the same annulus. The arm radius is where the map's A2 peaks
/// (annuli 0.05 wide between R = 0.1 and 0.6). Image pixels are placed in the disk by
/// intersecting their viewing rays with the disk plane, so the comparison is in the same
/// coordinates. Also at most 5 % of the lit pixels of the cloud clip to the top colour.
#[test]
fn face_on_image_shows_the_arms_of_the_projected_map() {
    let s = fixture();
    let gpu = support::gpu();
    let mut r = renderer(&gpu, &s, face_on());
    let px = support::render_rgba8(&gpu, &mut r, SIZE);
    support::save_rgba8(
        &support::out_dir().join("flagship-face-on-t6.png"),
        SIZE,
        &px,
    );
    let cloud = r.cloud_frame().unwrap();
    let geo = r.geometry(SIZE);
    let axis = cloud.axis;
    let e1 = (Vec3::X - axis * axis.dot(Vec3::X)).normalize();
    let e2 = axis.cross(e1);

    // Image: (R, φ, luminance) of every pixel whose ray meets the disk plane.
    let mut img: Vec<(f64, f64, f64)> = Vec::new();
    for j in 0..SIZE[1] {
        for i in 0..SIZE[0] {
            let Some(d) = geo.direction_from_pixel(Vec2::new(i as f32 + 0.5, j as f32 + 0.5))
            else {
                continue;
            };
            let ray = geo.world_direction_from_dome(d);
            let denom = ray.dot(axis);
            if denom.abs() < 1e-6 {
                continue;
            }
            let t = (cloud.centre - geo.camera_world).dot(axis) / denom;
            if t <= 0.0 {
                continue;
            }
            let p = geo.camera_world + ray * t - cloud.centre;
            let (u, v) = (p.dot(e1) as f64, p.dot(e2) as f64);
            let k = ((j * SIZE[0] + i) * 4) as usize;
            img.push((
                u.hypot(v),
                v.atan2(u),
                f64::from(support::luminance(&px[k..k + 3])),
            ));
        }
    }

    // CPU projected map about the same centre, in the disk plane (the axis is within
    // 2° of z, see the test above; the map projects along z as src/analysis does).
    let particles = Particles::from_arrays(
        [s.x.clone(), s.y.clone(), s.z.clone()],
        [s.vx.clone(), s.vy.clone(), s.vz.clone()],
        s.particle_mass,
    );
    let c = [f64::from(cloud.centre.x), f64::from(cloud.centre.y)];
    let map = project_face_on(&particles, c, 0.8, 256, s.time);
    let ps = map.pixel_size();
    let mut best = (0.0, 0.0, 0.0); // (R_in, A2 map, A2 image)
    for b in 0..10 {
        let (r_in, r_out) = (0.1 + 0.05 * b as f64, 0.15 + 0.05 * b as f64);
        let a_map = m2((0..map.n * map.n).filter_map(|k| {
            let (ix, iy) = (k % map.n, k / map.n);
            let x = (ix as f64 + 0.5) * ps - map.half_width;
            let y = (iy as f64 + 0.5) * ps - map.half_width;
            let rr = x.hypot(y);
            (rr >= r_in && rr < r_out).then(|| (y.atan2(x), f64::from(map.data[k])))
        }));
        let a_img = m2(img
            .iter()
            .filter(|(rr, _, _)| *rr >= r_in && *rr < r_out)
            .map(|&(_, phi, l)| (phi, l)));
        eprintln!("R {r_in:.2}-{r_out:.2}: A2 map {a_map:.3}, image {a_img:.3}");
        if a_map > best.1 {
            best = (r_in, a_map, a_img);
        }
    }
    let (r_arm, a_map, a_img) = best;
    eprintln!("arm radius {r_arm:.2}: image/map = {:.2}", a_img / a_map);
    // The arms are really there (A2 of the map far above the 0.013 noise floor).
    assert!(a_map > 0.15, "no arms in the projected map: A2 = {a_map}");
    assert!(
        a_img >= 0.8 * a_map,
        "at R = {r_arm:.2} the image's A2 = {a_img:.3} < 0.8 × the map's {a_map:.3}"
    );

    // Clipping: lit pixels (any channel above the dither) at the colormap's top colour
    // (inferno's last entry, (252, 255, 164), within the ±1 dither and rounding).
    let top = vplanet::render::colormap::lut_rgba8(vplanet::render::Colormap::Inferno);
    let top = &top[top.len() - 4..top.len() - 1];
    let lit = px
        .chunks_exact(4)
        .filter(|p| p[..3].iter().any(|&c| c > 2))
        .count();
    let clipped = px
        .chunks_exact(4)
        .filter(|p| (0..3).all(|c| (i32::from(p[c]) - i32::from(top[c])).abs() <= 2))
        .count();
    let fraction = clipped as f64 / lit.max(1) as f64;
    eprintln!(
        "clipped {clipped} of {lit} lit pixels ({:.2} %)",
        100.0 * fraction
    );
    assert!(lit > 20_000, "almost nothing lit: {lit}");
    assert!(
        fraction <= 0.05,
        "{:.1} % of the lit pixels clip",
        100.0 * fraction
    );
}

/// The automatic exposure depends only on the frame: the same state rendered by a fresh
/// renderer and by one that drew a different state (t = 6 thinned to a tenth, another
/// range) just before gives byte-identical images and the same range, twice over.
#[test]
fn automatic_exposure_is_deterministic() {
    let s = fixture();
    let gpu = support::gpu();
    let mut fresh = renderer(&gpu, &s, DomeSettings::default());
    let a = support::render_rgba8(&gpu, &mut fresh, [512, 512]);
    let range_a = fresh.read_column_range(&gpu.device, &gpu.queue).unwrap();

    let other = s.subsample(10);
    let mut used = renderer(&gpu, &other, DomeSettings::default());
    let _ = support::render_rgba8(&gpu, &mut used, [512, 512]);
    let range_other = used.read_column_range(&gpu.device, &gpu.queue).unwrap();
    upload(&gpu, &mut used, &s);
    let b = support::render_rgba8(&gpu, &mut used, [512, 512]);
    let range_b = used.read_column_range(&gpu.device, &gpu.queue).unwrap();
    let c = support::render_rgba8(&gpu, &mut used, [512, 512]);

    eprintln!("range {range_a:?}; other state {range_other:?}");
    // The other state has a tenth of the mass per particle at the same Σ, but its own
    // histogram: the ranges differ, so the test would see a leak of the earlier frame.
    assert_ne!(range_other, range_a);
    assert_eq!(range_a, range_b);
    assert!(a == b, "the image depends on the frame drawn before");
    assert!(b == c, "rendering the same frame twice differs");
    assert!(range_a.log10_max - range_a.log10_min > 1.9);
}
