//! The spherical-mirror warp pass on real renders (lavapipe offscreen): an identity mesh
//! reproduces the domemaster, intensity 0.5 dims it, u flipped mirrors it; malformed
//! mesh files are refused; the shipped 16:9 mirror mesh is drawn where it says.

use crate::support;

use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::warp::{self, WarpMesh, WarpPass};
use vplanet::render::{DomeRenderer, DomeSettings, GpuContext, OffscreenTarget, Scene};

const SIDE: u32 = 256;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// A renderer loaded with a synthetic cloud (20k particles, seed 7).
fn renderer(gpu: &GpuContext) -> DomeRenderer {
    let cloud = SyntheticCloud::new(20_000, 7, 0.0, 3.2);
    let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, FORMAT).unwrap();
    r.set_settings(DomeSettings {
        orbit_pitch_deg: 25.0,
        ..DomeSettings::default()
    })
    .unwrap();
    r.set_scene(Scene::from_box_size([3.2; 3]));
    r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())
        .unwrap();
    r
}

/// The domemaster rendered twice: read back as the reference, and into a texture the
/// warp pass samples. The dither pattern depends only on the pixel, so both are the same.
fn domemaster(gpu: &GpuContext) -> (Vec<u8>, wgpu::Texture) {
    let mut r = renderer(gpu);
    let reference = support::render_rgba8(gpu, &mut r, [SIDE, SIDE]);
    let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("domemaster"),
        size: wgpu::Extent3d {
            width: SIDE,
            height: SIDE,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = tex.create_view(&Default::default());
    r.render(&gpu.device, &gpu.queue, &view, [SIDE, SIDE])
        .unwrap();
    (reference, tex)
}

fn warp(gpu: &GpuContext, mesh: &WarpMesh, source: &wgpu::Texture, size: [u32; 2]) -> Vec<u8> {
    let pass = WarpPass::new(&gpu.gpu(), mesh, FORMAT, FORMAT).unwrap();
    let target = OffscreenTarget::new(&gpu.device, size, FORMAT).unwrap();
    let view = source.create_view(&Default::default());
    pass.render(&gpu.device, &gpu.queue, &view, target.view(), size)
        .unwrap();
    target.read_rgba8(&gpu.device, &gpu.queue).unwrap()
}

fn lin(c: u8) -> f32 {
    let c = f32::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn srgb8(l: f32) -> u8 {
    let e = if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (e.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Largest channel difference and mean over RGB between two RGBA8 images, with the
/// expected value of each pixel given by `expect(x, y, channel)`.
fn compare(actual: &[u8], expect: impl Fn(u32, u32, usize) -> u8) -> (u8, f64, usize) {
    let mut worst = 0u8;
    let mut sum = 0u64;
    let mut lit = 0usize;
    for y in 0..SIDE {
        for x in 0..SIDE {
            let i = ((y * SIDE + x) * 4) as usize;
            for c in 0..3 {
                let e = expect(x, y, c);
                if e > 8 {
                    lit += 1;
                }
                let d = actual[i + c].abs_diff(e);
                worst = worst.max(d);
                sum += u64::from(d);
            }
        }
    }
    (worst, sum as f64 / f64::from(SIDE * SIDE * 3), lit)
}

/// Tolerance of the identity warp: the mesh puts every pixel centre exactly on a texel
/// centre, so bilinear filtering returns that texel; the sRGB decode in the sampler and
/// the encode on write round-trip 8-bit values to within one code value.
#[test]
fn identity_mesh_reproduces_the_domemaster() {
    let gpu = support::gpu();
    let (reference, source) = domemaster(&gpu);
    let out = warp(
        &gpu,
        &WarpMesh::identity(17, 17, 1.0),
        &source,
        [SIDE, SIDE],
    );
    support::save_rgba8(
        &support::out_dir().join("warp-identity.png"),
        [SIDE, SIDE],
        &out,
    );
    let (worst, mean, lit) = compare(&out, |x, y, c| reference[((y * SIDE + x) * 4) as usize + c]);
    assert!(
        lit > 2000,
        "the render shows the cloud ({lit} lit channels)"
    );
    assert!(worst <= 1 && mean < 0.05, "worst {worst}, mean {mean}");
}

/// Intensity multiplies linear light: each pixel is sRGB(0.5 · linear(reference)),
/// within one code value (rounding of the 8-bit reference and the output).
#[test]
fn intensity_half_dims_the_domemaster() {
    let gpu = support::gpu();
    let (reference, source) = domemaster(&gpu);
    let out = warp(&gpu, &WarpMesh::identity(9, 9, 0.5), &source, [SIDE, SIDE]);
    let (worst, mean, _) = compare(&out, |x, y, c| {
        srgb8(0.5 * lin(reference[((y * SIDE + x) * 4) as usize + c]))
    });
    assert!(worst <= 1 && mean < 0.3, "worst {worst}, mean {mean}");
    // And it really is darker where the cloud is.
    let sum = |v: &[u8]| {
        v.chunks_exact(4)
            .flat_map(|p| &p[..3])
            .map(|&c| u64::from(c))
            .sum::<u64>()
    };
    assert!(sum(&out) * 10 < sum(&reference) * 8);
}

/// u flipped (u -> 1 - u): the image mirrored left to right, to one code value.
#[test]
fn flipped_u_mirrors_the_domemaster() {
    let gpu = support::gpu();
    let (reference, source) = domemaster(&gpu);
    let mut mesh = WarpMesh::identity(17, 17, 1.0);
    for n in &mut mesh.nodes {
        n.u = 1.0 - n.u;
    }
    let out = warp(&gpu, &mesh, &source, [SIDE, SIDE]);
    let (worst, mean, _) = compare(&out, |x, y, c| {
        reference[((y * SIDE + (SIDE - 1 - x)) * 4) as usize + c]
    });
    assert!(worst <= 1 && mean < 0.05, "worst {worst}, mean {mean}");
    // The cloud is not left-right symmetric, so the mirror is not the original.
    let (_, mean_unflipped, _) =
        compare(&out, |x, y, c| reference[((y * SIDE + x) * 4) as usize + c]);
    assert!(
        mean_unflipped > 1.0,
        "mirrored image differs from the original: {mean_unflipped}"
    );
}

/// Undrawn nodes (i < 0, u or v outside [0, 1]) leave their triangles black.
#[test]
fn undrawn_nodes_stay_black() {
    let gpu = support::gpu();
    let (reference, source) = domemaster(&gpu);
    let mut mesh = WarpMesh::identity(3, 3, 1.0);
    // Left column undrawn: the left half of the image (cells of column 0) is black.
    for iy in 0..3 {
        mesh.nodes[iy * 3].intensity = -1.0;
    }
    let out = warp(&gpu, &mesh, &source, [SIDE, SIDE]);
    let (_, mean, _) = compare(&out, |x, y, c| {
        if x < SIDE / 2 {
            0
        } else {
            reference[((y * SIDE + x) * 4) as usize + c]
        }
    });
    assert!(mean < 0.05, "mean {mean}");
}

#[test]
fn malformed_mesh_files_are_refused() {
    let dir = support::out_dir().join("warp-malformed");
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("type.data", "1\n2 2\n", ":1:", "polar"),
        ("nx.data", "2\n1 4\n", ":2:", "nx = 1"),
        (
            "count.data",
            "2\n2 2\n0 0 0 0 1\n",
            ":4:",
            "wrong node count",
        ),
        ("text.data", "2\n2 2\n0 0 a 0 1\n", ":3:", "not a number"),
        ("range.data", "2\n2 2\n0 3 0 0 1\n", ":3:", "y = 3"),
    ];
    for (name, text, line, what) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = warp::WarpSource::File(path.clone())
            .load()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("{name}{line}")) && e.contains(what),
            "{name}: {e}"
        );
    }
    let e = warp::WarpSource::from_arg("/nonexistent/m.data")
        .load()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/m.data") && e.contains("cannot read"),
        "{e}"
    );
}

/// The shipped mirror mesh: parses, and drawn at 16:9 its corners (outside the mirror)
/// are black while the domemaster's zenith lands where the mesh's node with (u, v)
/// nearest (0.5, 0.5) says, within one mesh cell.
#[test]
fn shipped_mirror_mesh_draws_the_zenith_where_it_says() {
    let gpu = support::gpu();
    let mesh = warp::WarpSource::from_arg(warp::STANDARD_16X9_NAME)
        .load()
        .unwrap();
    // A domemaster with one lit disc at the zenith (radius 6 texels).
    let side = 256u32;
    let mut px = vec![0u8; (side * side * 4) as usize];
    for y in 0..side {
        for x in 0..side {
            let (dx, dy) = (x as f32 + 0.5 - 128.0, y as f32 + 0.5 - 128.0);
            let i = ((y * side + x) * 4) as usize;
            px[i + 3] = 255;
            if dx.hypot(dy) < 6.0 {
                px[i..i + 3].copy_from_slice(&[255, 255, 255]);
            }
        }
    }
    let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("zenith marker"),
        size: wgpu::Extent3d {
            width: side,
            height: side,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    gpu.queue.write_texture(
        tex.as_image_copy(),
        &px,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(side * 4),
            rows_per_image: Some(side),
        },
        tex.size(),
    );
    let size = [480u32, 270];
    // For looking at: the cloud's domemaster through the mirror mesh.
    let (_, cloud) = domemaster(&gpu);
    let look = warp(&gpu, &mesh, &cloud, size);
    support::save_rgba8(
        &support::out_dir().join("warp-mirror-cloud.png"),
        size,
        &look,
    );
    let out = warp(&gpu, &mesh, &tex, size);
    support::save_rgba8(
        &support::out_dir().join("warp-mirror-zenith.png"),
        size,
        &out,
    );
    let at = |x: u32, y: u32| out[((y * size[0] + x) * 4) as usize];
    for (x, y) in [(0, 0), (479, 0), (0, 269), (479, 269)] {
        assert_eq!(at(x, y), 0, "corner ({x}, {y}) is outside the mirror");
    }
    // Centroid of the lit pixels.
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for y in 0..size[1] {
        for x in 0..size[0] {
            if at(x, y) > 64 {
                sx += f64::from(x) + 0.5;
                sy += f64::from(y) + 0.5;
                n += 1.0;
            }
        }
    }
    assert!(n > 0.0, "the zenith is drawn");
    let node = mesh
        .nodes
        .iter()
        .filter(|p| p.is_drawn())
        .min_by(|a, b| {
            let d = |p: &&vplanet::render::warp::WarpNode| (p.u - 0.5).hypot(p.v - 0.5);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let aspect = size[0] as f32 / size[1] as f32;
    let expect_x = (node.x / aspect + 1.0) * 0.5 * size[0] as f32;
    let expect_y = (1.0 - node.y) * 0.5 * size[1] as f32;
    let cell = size[0] as f32 / (mesh.nx - 1) as f32;
    let (cx, cy) = ((sx / n) as f32, (sy / n) as f32);
    assert!(
        (cx - expect_x).hypot(cy - expect_y) < 1.5 * cell,
        "zenith at ({cx}, {cy}), mesh says ({expect_x}, {expect_y}), cell {cell} px"
    );
}
