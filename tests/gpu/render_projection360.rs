//! The 360° outputs: the WGSL projections (shaders/projection360.wgsl) against their
//! CPU twins (src/render/projection360.rs) on sample points, particles landing where the
//! CPU twin says, and the brightness of a uniform sky equal to the fisheye's.

use crate::support;

use glam::{Vec2, Vec3};
use vplanet::render::panorama::{FACE_FORMAT, PanoramaKind, PanoramaPass};
use vplanet::render::projection360::{
    cube_face_from_direction, cubemap_direction_from_pixel, cubemap_pixel_from_direction,
    equirect_direction_from_pixel, equirect_pixel_from_direction,
};
use vplanet::render::{
    CameraMode, ColorQuantity, DomeRenderer, DomeSettings, GpuContext, Look, OffscreenTarget,
    ParticleSet, Scene, ViewGeometry,
};
use wgpu::util::DeviceExt;

const KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read> pts: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> out: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&pts)) { return; }
    let pixel = pts[i].xy;
    out[3u * i] = vec4<f32>(equirect_direction_from_pixel(pixel, vec2<f32>(2048.0, 1024.0)), 0.0);
    let d = cubemap_direction_from_pixel(pixel * vec2<f32>(0.75, 1.0), vec2<f32>(1536.0, 1024.0));
    out[3u * i + 1u] = vec4<f32>(d, 0.0);
    out[3u * i + 2u] = vec4<f32>(cube_face_from_direction(normalize(pts[i].yzw - vec3<f32>(600.0))), 0.0);
}
"#;

/// GPU vs CPU: directions agree to 1e-5 (f32 sin/cos differ by a few ulp between the
/// shader and Rust's libm), cube face indices exactly and face coordinates to 1e-5.
#[test]
fn wgsl_projection360_matches_cpu() {
    let gpu = support::gpu();
    let pts: Vec<[f32; 4]> = (0..997)
        .map(|k| {
            let k = k as f32;
            [
                (k * 37.7) % 2048.0,
                (k * 61.3) % 1024.0,
                (k * 13.1) % 1200.0,
                (k * 7.9) % 1200.0,
            ]
        })
        .collect();
    let src = vplanet::render::shaders::compose("projection360.wgsl").unwrap() + KERNEL;
    let out = run_kernel(&gpu, &src, &pts, pts.len() * 3);
    for (k, p) in pts.iter().enumerate() {
        let pixel = Vec2::new(p[0], p[1]);
        let e = equirect_direction_from_pixel(pixel, Vec2::new(2048.0, 1024.0));
        let g = Vec3::from_slice(&out[3 * k][..3]);
        assert!((e - g).length() < 1e-5, "equirect {pixel}: cpu {e} gpu {g}");
        let c =
            cubemap_direction_from_pixel(pixel * Vec2::new(0.75, 1.0), Vec2::new(1536.0, 1024.0));
        let g = Vec3::from_slice(&out[3 * k + 1][..3]);
        assert!((c - g).length() < 1e-5, "cubemap {pixel}: cpu {c} gpu {g}");
        let dir = (Vec3::new(p[1], p[2], p[3]) - Vec3::splat(600.0)).normalize();
        let (face, uv) = cube_face_from_direction(dir);
        let g = out[3 * k + 2];
        assert_eq!(face as u32, g[2] as u32, "face of {dir}");
        assert!(
            (uv - Vec2::new(g[0], g[1])).length() < 1e-5,
            "face uv of {dir}"
        );
    }
}

fn run_kernel(gpu: &GpuContext, src: &str, input: &[[f32; 4]], out_len: usize) -> Vec<[f32; 4]> {
    let device = &gpu.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("projection360 test"),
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
    let inbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(input),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (out_len * 16) as u64;
    let outbuf = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let read = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: inbuf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: outbuf.as_entire_binding(),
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
    enc.copy_buffer_to_buffer(&outbuf, 0, &read, 0, size);
    gpu.queue.submit([enc.finish()]);
    read.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = read.get_mapped_range(..).unwrap();
    bytemuck::cast_slice::<u8, [f32; 4]>(&data).to_vec()
}

fn settings() -> DomeSettings {
    DomeSettings {
        sprite_size_deg: 0.6,
        color_quantity: ColorQuantity::Fixed,
        fixed_color: [1.0, 1.0, 1.0],
        exposure: 0.5,
        gamma: 1.0,
        adaptive_sprites: false,
        // The geometry under test is the projection's: a fixed camera at the box centre
        // (not the cloud-following default) and the emission look the 360° outputs use.
        camera: CameraMode::Box,
        look: Look::Emission,
        tilt_deg: 0.0,
        ..DomeSettings::default()
    }
}

/// A renderer with particles at camera-frame directions `dirs`, at the reference
/// distance. With zero tilt and heading the fisheye's dome frame is the camera frame.
fn renderer(gpu: &GpuContext, dirs: &[Vec3]) -> (DomeRenderer, ViewGeometry) {
    let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT).unwrap();
    r.set_scene(Scene::from_box_size([2.0; 3]));
    r.set_settings(settings()).unwrap();
    let geo = r.geometry([512, 512]);
    let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
    for d in dirs {
        let w = geo.camera_world + geo.world_direction_from_dome(*d) * geo.camera_distance;
        x.push(w.x);
        y.push(w.y);
        z.push(w.z);
    }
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
    (r, geo)
}

/// Renders a 360° frame and returns linear luminance per pixel.
fn render360(
    gpu: &GpuContext,
    r: &mut DomeRenderer,
    kind: PanoramaKind,
    height: u32,
) -> ([u32; 2], Vec<f32>) {
    let size = kind.frame_size(height);
    let mut pass =
        PanoramaPass::new(&gpu.gpu(), kind, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    let target =
        OffscreenTarget::new(&gpu.device, size, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    pass.render(&gpu.device, &gpu.queue, r, target.view(), size)
        .unwrap();
    let px = target.read_rgba8(&gpu.device, &gpu.queue).unwrap();
    let name = match kind {
        PanoramaKind::Equirect => "equirect",
        PanoramaKind::Cubemap => "cubemap",
    };
    support::save_rgba8(
        &support::out_dir().join(format!("360-{name}-{height}.png")),
        size,
        &px,
    );
    (size, px.chunks_exact(4).map(support::luminance).collect())
}

/// A few particles land where the CPU twin puts them: the brightness centroid in a
/// 10 × 10 window is within 0.35 px of the prediction (sprites of ≥ 0.7 px sigma drawn on
/// the faces and resampled bilinearly; bilinear resampling of a symmetric blob keeps its
/// centroid to a few 0.01 px, the rest is the 8-bit output).
#[test]
fn particles_land_where_the_cpu_twin_says() {
    let gpu = support::gpu();
    let dirs: Vec<Vec3> = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.7, -0.3, 0.5),
        Vec3::new(-0.4, 0.8, -0.3),
        Vec3::new(0.2, 0.1, -1.0),
        Vec3::new(-0.9, -0.2, 0.1),
        Vec3::new(0.05, -1.0, 0.3),
    ]
    .iter()
    .map(|d| d.normalize())
    .collect();
    let (mut r, _) = renderer(&gpu, &dirs);
    let mut s = settings();
    s.exposure = 20.0;
    r.set_settings(s).unwrap();
    for kind in [PanoramaKind::Equirect, PanoramaKind::Cubemap] {
        let (size, lum) = render360(&gpu, &mut r, kind, 512);
        let sz = Vec2::new(size[0] as f32, size[1] as f32);
        for d in &dirs {
            let want = match kind {
                PanoramaKind::Equirect => equirect_pixel_from_direction(*d, sz),
                PanoramaKind::Cubemap => cubemap_pixel_from_direction(*d, sz),
            };
            // A window of 9 pixel centres symmetric about the prediction's nearest
            // pixel corner, so the window itself does not bias the centroid.
            let (cx, cy) = (want.x.round() as i64, want.y.round() as i64);
            let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
            for j in cy - 5..cy + 5 {
                for i in cx - 5..cx + 5 {
                    if i < 0 || j < 0 || i >= size[0] as i64 || j >= size[1] as i64 {
                        continue;
                    }
                    let w = f64::from(lum[(j as u32 * size[0] + i as u32) as usize]);
                    sx += w * (i as f64 + 0.5);
                    sy += w * (j as f64 + 0.5);
                    sw += w;
                }
            }
            assert!(sw > 0.1, "{kind:?}: nothing drawn near {want} for {d}");
            let got = Vec2::new((sx / sw) as f32, (sy / sw) as f32);
            assert!(
                got.distance(want) < 0.35,
                "{kind:?} {d}: centroid {got}, predicted {want}"
            );
        }
    }
}

/// A uniform sky has the same brightness in every part of the equirect and cube-map
/// frames as at the fisheye's zenith: means over latitude bands (equirect) and over
/// each face (cube map) within 3 % of the fisheye's central 10°. The tone curve is the
/// same for all (same renderer), so equal output means equal radiance; 3 % covers the
/// particle noise of 400k particles in the averaged areas and 8-bit rounding.
#[test]
fn uniform_sky_is_as_bright_as_the_fisheye() {
    let gpu = support::gpu();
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
    let (mut r, geo) = renderer(&gpu, &dirs);
    // The fisheye reference, 8-bit like the 360 outputs.
    let mut fr =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    fr.set_scene(Scene::from_box_size([2.0; 3]));
    fr.set_settings(settings()).unwrap();
    let (x, y, z) = {
        let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
        for d in &dirs {
            let w = geo.camera_world + geo.world_direction_from_dome(*d) * geo.camera_distance;
            x.push(w.x);
            y.push(w.y);
            z.push(w.z);
        }
        (x, y, z)
    };
    fr.upload_particles(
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
    let fish = support::render_rgba8(&gpu, &mut fr, [512, 512]);
    let (mut sum, mut count) = (0.0f64, 0usize);
    for j in 0..512u32 {
        for i in 0..512u32 {
            let p = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
            if p.distance(geo.centre_px) / geo.radius_px * 90.0 < 10.0 {
                sum += f64::from(support::luminance(
                    &fish[((j * 512 + i) * 4) as usize..][..4],
                ));
                count += 1;
            }
        }
    }
    let zenith = sum / count as f64;
    assert!(zenith > 0.02, "the sky is lit: {zenith}");

    let (size, lum) = render360(&gpu, &mut r, PanoramaKind::Equirect, 256);
    for band in 0..8u32 {
        let rows = (band * size[1] / 8)..((band + 1) * size[1] / 8);
        let mut s = 0.0f64;
        let mut c = 0usize;
        for j in rows {
            for i in 0..size[0] {
                s += f64::from(lum[(j * size[0] + i) as usize]);
                c += 1;
            }
        }
        let rel = s / c as f64 / zenith;
        assert!(
            (rel - 1.0).abs() < 0.03,
            "equirect latitude band {band}: {rel:.4} of the fisheye"
        );
    }
    let (size, lum) = render360(&gpu, &mut r, PanoramaKind::Cubemap, 256);
    let f = size[1] / 2;
    for row in 0..2 {
        for col in 0..3 {
            let mut s = 0.0f64;
            for j in row * f..(row + 1) * f {
                for i in col * f..(col + 1) * f {
                    s += f64::from(lum[(j * size[0] + i) as usize]);
                }
            }
            let rel = s / f64::from(f * f) / zenith;
            assert!(
                (rel - 1.0).abs() < 0.03,
                "cube face ({col}, {row}): {rel:.4} of the fisheye"
            );
        }
    }
}

/// The column-density look on the 360° outputs: one range for the six faces, from one
/// histogram over all of them. A cloud in front of the camera (the default follow
/// camera) gives the equirect and cube-map frames the range of the fisheye domemaster
/// of the same moment to within 0.15 decades (the faces sample the sky with other pixel
/// sizes than the fisheye: a percentile of their pixels moves by a few hundredths of a
/// decade), the faces that miss the cloud draw nothing, and the cloud's pixels are lit
/// with the domemaster's colours: the frame's brightest pixel within 10 % of the
/// fisheye's in linear luminance.
#[test]
fn column_density_range_is_shared_across_the_faces() {
    use vplanet::render::synthetic::SyntheticCloud;
    let gpu = support::gpu();
    let cloud = SyntheticCloud::new(20_000, 3, 0.5, 3.2);
    let settings = DomeSettings {
        look: Look::ColumnDensity,
        ..DomeSettings::default()
    };
    let peak = |px: &[u8]| {
        px.chunks_exact(4)
            .map(support::luminance)
            .fold(0.0f32, f32::max)
    };

    let mut fisheye =
        DomeRenderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
    fisheye.set_scene(Scene::from_box_size([3.2; 3]));
    fisheye.set_settings(settings.clone()).unwrap();
    fisheye
        .upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
        .unwrap();
    let dome = support::render_rgba8(&gpu, &mut fisheye, [512, 512]);
    let dome_range = fisheye.read_column_range(&gpu.device, &gpu.queue).unwrap();
    let dome_peak = peak(&dome);

    for kind in [PanoramaKind::Equirect, PanoramaKind::Cubemap] {
        let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, FACE_FORMAT).unwrap();
        r.set_scene(Scene::from_box_size([3.2; 3]));
        r.set_settings(settings.clone()).unwrap();
        r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
            .unwrap();
        let size = kind.frame_size(512);
        let mut pass =
            PanoramaPass::new(&gpu.gpu(), kind, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
        let target =
            OffscreenTarget::new(&gpu.device, size, wgpu::TextureFormat::Rgba8UnormSrgb).unwrap();
        pass.render(&gpu.device, &gpu.queue, &mut r, target.view(), size)
            .unwrap();
        let px = target.read_rgba8(&gpu.device, &gpu.queue).unwrap();
        support::save_rgba8(
            &support::out_dir().join(format!("360-column-{kind:?}.png")),
            size,
            &px,
        );
        let range = r.read_column_range(&gpu.device, &gpu.queue).unwrap();
        eprintln!("{kind:?}: range {range:?}, fisheye {dome_range:?}");
        assert!(range.lit_samples > 0, "{kind:?}: no lit samples");
        assert!(
            (range.log10_max - dome_range.log10_max).abs() < 0.15,
            "{kind:?}: top {} vs the fisheye's {}",
            range.log10_max,
            dome_range.log10_max
        );
        assert_eq!(r.settings().look, Look::ColumnDensity, "settings restored");
        let frame_peak = peak(&px);
        eprintln!("{kind:?}: peak {frame_peak} vs fisheye {dome_peak}");
        assert!(
            (frame_peak / dome_peak - 1.0).abs() < 0.10,
            "{kind:?}: peak {frame_peak} vs the fisheye's {dome_peak}"
        );
        // Faces that miss the cloud stay black: the cube map's back face (the left of
        // the bottom row) has no lit pixel.
        if kind == PanoramaKind::Cubemap {
            let f = size[1] / 2;
            let lit = (f..2 * f)
                .flat_map(|y| (0..f).map(move |x| (x, y)))
                .filter(|&(x, y)| px[((y * size[0] + x) * 4) as usize] > 8)
                .count();
            assert_eq!(lit, 0, "the back face is lit");
        }
    }
}
