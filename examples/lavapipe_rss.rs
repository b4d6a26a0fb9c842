//! Issue 13's minimal program (not shipped): does the driver's resident memory grow with
//! frames drawn, and with which shader? One full-screen triangle per frame into a 64x64
//! offscreen texture, read back, with a 16-byte uniform block rewritten every frame.
//!
//!     cargo run --release --example lavapipe_rss -- MODE FRAMES
//!
//! MODE picks the fragment shader (the draw, target, readback and per-frame uniform write
//! are the same in all):
//! - `plain`: the colour is arithmetic on the uniform, no branch;
//! - `branch`: the same with `if (u.mode.x > 0.5)` choosing between two colours: a
//!   condition that reads only uniforms;
//! - `branch-storage`: the same branch, the block bound as a read-only storage buffer;
//! - `branch-const`: `branch` with the uniform never rewritten after the first frame.
//!
//! Prints `frames VmRSS_KiB` every FRAMES/10 frames on stdout. Mesa 22.3's lavapipe
//! compiles a new variant of a shader whose branch conditions read only uniform-buffer
//! values every time a pipeline with it is bound ("inlined uniforms"), and never frees
//! it: docs/reliability.md, "Live soak", has the measurements.

use vplanet::render::synthetic::SyntheticCloud;
use vplanet::render::{DomeRenderer, DomeSettings, GpuContext, Look, OffscreenTarget, Scene};

const SIZE: u32 = 64;

fn vm_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn shader(mode: &str) -> String {
    let binding = if mode == "branch-storage" {
        "var<storage, read>"
    } else {
        "var<uniform>"
    };
    let colour = if mode == "plain" {
        "return vec4<f32>(fract(u.mode.y), 0.5 * u.mode.x, 0.0, 1.0);"
    } else {
        "var c = vec4<f32>(fract(u.mode.y), 0.0, 0.0, 1.0);
         if (u.mode.x > 0.5) {
             // Dead while mode.x = 0: inlining the uniform removes most of the shader.
             for (var i = 0; i < 4; i++) {
                 c = vec4<f32>(sin(c.x * 3.1 + c.y), cos(c.y * 1.7 + c.z),
                               sqrt(abs(c.z - c.x)), 1.0) * 0.9 + 0.05 * u.mode;
                 c = c.yzxw * exp(-c.x) + vec4<f32>(pow(abs(c.w), 1.5));
             }
         }
         return c;"
    };
    format!(
        "struct U {{ mode: vec4<f32> }}
         @group(0) @binding(0) {binding} u: U;
         @vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {{
             let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
             return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
         }}
         @fragment fn fs() -> @location(0) vec4<f32> {{ {colour} }}"
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("branch", String::as_str).to_owned();
    if !mode.starts_with("dome")
        && !["plain", "branch", "branch-storage", "branch-const"].contains(&mode.as_str())
    {
        return Err(format!("MODE {mode:?}: plain|branch|branch-storage|branch-const").into());
    }
    let frames: u64 = args.get(2).map_or(Ok(1000), |s| s.parse())?;
    if mode.starts_with("dome") {
        return dome(&mode, frames);
    }
    let gpu = GpuContext::new_headless()?;
    eprintln!("{} mode {mode}, {frames} frames", gpu.adapter_summary());
    let device = &gpu.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("rss probe"),
        source: wgpu::ShaderSource::Wgsl(shader(&mode).into()),
    });
    let storage = mode == "branch-storage";
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: None,
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: if storage {
                    wgpu::BufferBindingType::Storage { read_only: true }
                } else {
                    wgpu::BufferBindingType::Uniform
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 16,
        usage: if storage {
            wgpu::BufferUsages::STORAGE
        } else {
            wgpu::BufferUsages::UNIFORM
        } | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: uniforms.as_entire_binding(),
        }],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("rss probe"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(format.into())],
        }),
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        multiview_mask: None,
        cache: None,
    });
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: SIZE,
            height: SIZE,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = target.create_view(&Default::default());
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: u64::from(SIZE * SIZE * 4),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let step = (frames / 10).max(1);
    let mut checksum = 0u64;
    for k in 0..=frames {
        if k % step == 0 {
            println!("{k} {}", vm_rss_kib());
        }
        if k == frames {
            break;
        }
        if mode != "branch-const" || k == 0 {
            let v = [0.0f32, k as f32 * 0.01, 0.0, 0.0];
            gpu.queue
                .write_buffer(&uniforms, 0, bytemuck::cast_slice(&v));
        }
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: None,
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(SIZE * 4),
                    rows_per_image: Some(SIZE),
                },
            },
            target.size(),
        );
        gpu.queue.submit([encoder.finish()]);
        let slice = readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |r| r.expect("map"));
        device.poll(wgpu::PollType::wait_indefinitely())?;
        checksum += u64::from(slice.get_mapped_range()?[0]);
        readback.unmap();
    }
    eprintln!("checksum {checksum}");
    Ok(())
}

/// The dome renderer itself, bisected: `dome` (a new cloud uploaded and rendered each
/// frame, column-density look, read back), `dome-emission` (emission look), `dome-static`
/// (one upload, the same render each frame), `dome-noread` (no readback: poll only).
fn dome(mode: &str, frames: u64) -> Result<(), Box<dyn std::error::Error>> {
    let gpu = GpuContext::new_headless()?;
    eprintln!("{} mode {mode}, {frames} frames", gpu.adapter_summary());
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let mut r = DomeRenderer::new(&gpu.device, &gpu.queue, format)?;
    r.set_scene(Scene::from_box_size([3.2; 3]));
    let look = if mode == "dome-emission" {
        Look::Emission
    } else {
        Look::ColumnDensity
    };
    r.set_settings(DomeSettings {
        look,
        ..DomeSettings::default()
    })?;
    let side: u32 = std::env::var("RSS_SIDE").map_or(Ok(128), |s| s.parse())?;
    let size = [side, side];
    let target = OffscreenTarget::new(&gpu.device, size, format)?;
    let step = (frames / 10).max(1);
    let mut checksum = 0u64;
    for k in 0..=frames {
        if k % step == 0 {
            println!("{k} {}", vm_rss_kib());
        }
        if k == frames {
            break;
        }
        if mode != "dome-static" || k == 0 {
            let cloud = SyntheticCloud::new(2000, 5, k as f32 * 0.01, 3.2);
            r.upload_particles(&gpu.device, &gpu.queue, &cloud.particle_set())?;
        }
        r.render(&gpu.device, &gpu.queue, target.view(), size)?;
        if mode == "dome-noread" {
            gpu.device.poll(wgpu::PollType::wait_indefinitely())?;
        } else {
            checksum += u64::from(target.read_rgba8(&gpu.device, &gpu.queue)?[0]);
        }
    }
    eprintln!("checksum {checksum}");
    Ok(())
}
