//! The fisheye and perspective projections: CPU port (src/render/projection.rs) against
//! the WGSL (shaders/projection.wgsl) run in a compute shader on sample points, plus
//! CPU round trips and the domemaster orientation.

use crate::support;

use glam::{Vec2, Vec3};
use vplanet::render::projection::{
    fisheye_direction_from_pixel, fisheye_pixel_from_direction, fisheye_relative_pixel_solid_angle,
    perspective_pixel_from_direction,
};
use vplanet::render::{DomeSettings, Projection, Scene, ViewGeometry};
use wgpu::util::DeviceExt;

const CENTRE: Vec2 = Vec2::new(2048.0, 2048.0);
const RADIUS: f32 = 2048.0;
const FOCAL: f32 = 1500.0;

fn sample_directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for i in 0..24 {
        for j in 0..12 {
            let theta = (j as f32 + 0.05) / 12.0 * std::f32::consts::PI;
            let phi = i as f32 / 24.0 * std::f32::consts::TAU + 0.1;
            v.push(Vec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ));
        }
    }
    v.push(Vec3::Z);
    v.push(Vec3::new(0.0, 1e-4, 1.0).normalize());
    v
}

const KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read> dirs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&dirs)) { return; }
    let d = dirs[i].xyz;
    let theta_max = dirs[i].w;
    let f = fisheye_pixel_from_direction(d, vec2<f32>(2048.0, 2048.0), 2048.0, theta_max);
    let p = perspective_pixel_from_direction(d, vec2<f32>(2048.0, 2048.0), 1500.0);
    let back = fisheye_direction_from_pixel(f.xy, vec2<f32>(2048.0, 2048.0), 2048.0, theta_max);
    out[3u * i] = vec4<f32>(f, fisheye_relative_pixel_solid_angle(f.z));
    out[3u * i + 1u] = vec4<f32>(p, 0.0);
    out[3u * i + 2u] = back;
}
"#;

/// GPU vs CPU: pixels agree to 0.02 px on a 4096² frame (f32 transcendental functions
/// differ by a few ulp between Rust's libm and the shader; 0.02 px is ~1e-5 relative),
/// θ and the solid-angle factor to 1e-5, inverse directions to 1e-5.
#[test]
fn wgsl_projection_matches_cpu() {
    let gpu = support::gpu();
    let dirs = sample_directions();
    let theta_maxes = [std::f32::consts::FRAC_PI_2, std::f32::consts::PI, 1.2];
    let mut input = Vec::new();
    for &tm in &theta_maxes {
        for d in &dirs {
            input.push([d.x, d.y, d.z, tm]);
        }
    }
    let src = vplanet::render::shaders::compose("projection.wgsl").unwrap() + KERNEL;
    let device = &gpu.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("projection test"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: None,
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let in_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&input),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_size = (input.len() * 3 * 16) as u64;
    let out_buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let read_buf = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: out_size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: in_buf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: out_buf.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups((input.len() as u32).div_ceil(64), 1, 1);
    }
    enc.copy_buffer_to_buffer(&out_buf, 0, &read_buf, 0, out_size);
    gpu.queue.submit([enc.finish()]);
    read_buf.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let out: Vec<[f32; 4]> = bytemuck::cast_slice(&read_buf.get_mapped_range(..).unwrap()).to_vec();

    let mut worst_px = 0.0f32;
    for (i, inp) in input.iter().enumerate() {
        let d = Vec3::new(inp[0], inp[1], inp[2]);
        let tm = inp[3];
        let (cpu_px, cpu_theta) = fisheye_pixel_from_direction(d, CENTRE, RADIUS, tm);
        let g = out[3 * i];
        let err = (Vec2::new(g[0], g[1]) - cpu_px).length();
        worst_px = worst_px.max(err);
        assert!(
            err < 0.02,
            "fisheye {d:?} θmax {tm}: gpu {g:?} cpu {cpu_px:?}"
        );
        assert!((g[2] - cpu_theta).abs() < 1e-5, "theta {d:?}");
        assert!(
            (g[3] - fisheye_relative_pixel_solid_angle(cpu_theta)).abs() < 1e-5,
            "omega {d:?}"
        );
        let p = out[3 * i + 1];
        match perspective_pixel_from_direction(d, CENTRE, FOCAL) {
            Some(cp) if d.z > 0.05 => {
                assert!(p[2] > 0.5, "perspective visibility {d:?}");
                let rel = (Vec2::new(p[0], p[1]) - cp).length() / cp.distance(CENTRE).max(1.0);
                assert!(rel < 1e-5, "perspective {d:?}: gpu {p:?} cpu {cp:?}");
            }
            Some(_) => {}
            None => assert!(p[2] < 0.5, "behind the camera must be invisible {d:?}"),
        }
        let b = out[3 * i + 2];
        let (cpu_back, _) = fisheye_direction_from_pixel(cpu_px, CENTRE, RADIUS, tm);
        assert!(
            (Vec3::new(b[0], b[1], b[2]) - cpu_back).length() < 1e-5,
            "inverse {d:?}"
        );
    }
    eprintln!("worst fisheye pixel difference GPU vs CPU: {worst_px:.2e} px");
}

/// CPU: pixel -> direction -> pixel returns within 1e-3 px over the whole circle.
#[test]
fn cpu_round_trip() {
    for aperture_deg in [90.0f32, 180.0, 220.0, 360.0] {
        let s = DomeSettings {
            aperture_deg,
            ..DomeSettings::default()
        };
        let g = ViewGeometry::new(&s, &Scene::default(), [1000, 1000]);
        for j in 0..50 {
            for i in 0..50 {
                let p = Vec2::new(i as f32 * 20.0 + 10.0, j as f32 * 20.0 + 10.0);
                if p.distance(g.centre_px) > g.radius_px * 0.999 {
                    assert!(
                        g.direction_from_pixel(p + (p - g.centre_px) * 0.01)
                            .is_none()
                    );
                    continue;
                }
                let d = g.direction_from_pixel(p).unwrap();
                assert!((d.length() - 1.0).abs() < 1e-5);
                let back = g.pixel_from_direction(d).unwrap();
                assert!(
                    back.distance(p) < 1e-3,
                    "{aperture_deg}: {p} -> {d} -> {back}"
                );
            }
        }
    }
    let s = DomeSettings {
        projection: Projection::Perspective,
        ..DomeSettings::default()
    };
    let g = ViewGeometry::new(&s, &Scene::default(), [800, 600]);
    let p = Vec2::new(100.0, 500.0);
    let back = g
        .pixel_from_direction(g.direction_from_pixel(p).unwrap())
        .unwrap();
    assert!(back.distance(p) < 1e-3);
}

/// Domemaster orientation: the camera's forward direction is at the centre at tilt 0;
/// with tilt it moves towards the bottom (front of the dome); heading moves it right;
/// the world "up" at the target appears towards the top (back) of the frame; the radius
/// is proportional to the angle (equidistant).
#[test]
fn domemaster_orientation() {
    let scene = Scene::from_box_size([2.0; 3]);
    let size = [1024, 1024];
    let base = DomeSettings {
        orbit_pitch_deg: 0.0,
        orbit_yaw_deg: 0.0,
        tilt_deg: 0.0,
        ..DomeSettings::default()
    };
    let g = ViewGeometry::new(&base, &scene, size);
    let c = g.pixel_from_world(scene.centre).unwrap();
    assert!(
        c.distance(Vec2::splat(512.0)) < 1e-3,
        "target at centre: {c}"
    );
    // A point above the target (world +z) is "up" in the camera: top of the frame.
    let above = g.pixel_from_world(scene.centre + Vec3::Z * 0.1).unwrap();
    assert!(above.y < 512.0 && (above.x - 512.0).abs() < 1e-3, "{above}");
    // The camera sits on +x looking at -x with +z up, so world +y is to its right and
    // must appear on the right of the frame (the image is not mirrored).
    let right = g.pixel_from_world(scene.centre + Vec3::Y * 0.1).unwrap();
    assert!(right.x > 512.0 && (right.y - 512.0).abs() < 1e-3, "{right}");

    let tilted = ViewGeometry::new(
        &DomeSettings {
            tilt_deg: 60.0,
            ..base.clone()
        },
        &scene,
        size,
    );
    let t = tilted.pixel_from_world(scene.centre).unwrap();
    // 60° from the zenith on a 180° dome: 60/90 of the radius, straight down.
    assert!(
        (t.x - 512.0).abs() < 1e-2 && (t.y - (512.0 + 512.0 * 60.0 / 90.0)).abs() < 1e-2,
        "{t}"
    );

    let turned = ViewGeometry::new(
        &DomeSettings {
            tilt_deg: 60.0,
            heading_deg: 90.0,
            ..base.clone()
        },
        &scene,
        size,
    );
    let h = turned.pixel_from_world(scene.centre).unwrap();
    assert!(
        (h.x - (512.0 + 512.0 * 60.0 / 90.0)).abs() < 1e-2 && (h.y - 512.0).abs() < 1e-2,
        "{h}"
    );
}
