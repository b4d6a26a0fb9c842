//! The GPU warp pass: a domemaster texture drawn through a [`WarpMesh`].

use crate::render::binding;
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::mesh::WarpMesh;
use crate::render::RenderError;

/// Uniforms of `shaders/warp.wgsl`.
///
/// NOTE: keep in sync with `WarpGlobals` in shaders/warp.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct WarpGlobals {
    params: [f32; 4],
}

/// One mesh node as the vertex shader sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct WarpVertex {
    xy: [f32; 2],
    uvi: [f32; 3],
}

/// Draws a domemaster texture through a warp mesh into a projector-sized view.
///
/// Source formats: `Rgba8UnormSrgb` (hardware sRGB decoding) or `Rgba16Float` holding
/// sRGB-encoded values (what [`crate::render::DomeRenderer`] writes into a
/// `Rgba16Float` view; the shader decodes). The intensity multiplies linear RGB. Output
/// formats: those of the dome renderer (sRGB formats are encoded by the hardware, the
/// others by the shader).
pub struct WarpPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    globals: wgpu::Buffer,
    vertices: wgpu::Buffer,
    indices: Option<wgpu::Buffer>,
    index_count: u32,
    decode_source: bool,
    encode_output: bool,
    output_format: wgpu::TextureFormat,
}

fn check_gpu(scope: wgpu::ErrorScopeGuard) -> Result<(), RenderError> {
    match pollster::block_on(scope.pop()) {
        None => Ok(()),
        Some(e) => Err(RenderError::Gpu(e.to_string())),
    }
}

impl WarpPass {
    /// Uploads `mesh` and builds the pipeline for `source_format` -> `output_format`.
    pub fn new(
        device: &wgpu::Device,
        mesh: &WarpMesh,
        source_format: wgpu::TextureFormat,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        use wgpu::TextureFormat as F;
        let decode_source = match source_format {
            F::Rgba8UnormSrgb | F::Bgra8UnormSrgb => false,
            F::Rgba16Float => true,
            other => return Err(RenderError::UnsupportedFormat(other)),
        };
        let encode_output = binding::shader_encodes_output(output_format)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = binding::shader_module(device, "warp.wgsl")?;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("warp layout"),
            entries: &[
                binding::constants_entry(
                    0,
                    wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ),
                binding::texture_entry(
                    1,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2,
                    true,
                ),
                binding::sampler_entry(2, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let pipeline = binding::render_pipeline(
            device,
            &binding::PipelineSpec {
                label: "warp pipeline",
                layout: &layout,
                module: &module,
                vertex: "vs_warp",
                fragment: "fs_warp",
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<WarpVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x3],
                })],
                format: output_format,
                blend: None,
            },
        );
        let sampler = binding::linear_clamp_sampler(device, "warp sampler");
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("warp globals"),
            size: std::mem::size_of::<WarpGlobals>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let verts: Vec<WarpVertex> = mesh
            .nodes
            .iter()
            .map(|n| WarpVertex {
                xy: [n.x, n.y],
                uvi: [n.u, n.v, n.intensity],
            })
            .collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("warp vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let tris = mesh.triangle_indices();
        let indices = (!tris.is_empty()).then(|| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("warp indices"),
                contents: bytemuck::cast_slice(&tris),
                usage: wgpu::BufferUsages::INDEX,
            })
        });
        check_gpu(scope)?;
        Ok(Self {
            pipeline,
            layout,
            sampler,
            globals,
            vertices,
            indices,
            index_count: tris.len() as u32,
            decode_source,
            encode_output,
            output_format,
        })
    }

    /// The format of the views [`Self::render`] draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// Clears `target` (a `target_size` view of the output format) to black and draws
    /// `source` (the domemaster) through the mesh; mesh x is divided by the target's
    /// aspect (width / height).
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        source: &wgpu::TextureView,
        target: &wgpu::TextureView,
        target_size: [u32; 2],
    ) -> Result<(), RenderError> {
        let aspect = target_size[0].max(1) as f32 / target_size[1].max(1) as f32;
        let g = WarpGlobals {
            params: [
                1.0 / aspect,
                if self.decode_source { 1.0 } else { 0.0 },
                if self.encode_output { 1.0 } else { 0.0 },
                0.0,
            ],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let bind_group = binding::bind_group(
            device,
            "warp bind group",
            &self.layout,
            &[
                self.globals.as_entire_binding(),
                wgpu::BindingResource::TextureView(source),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        );
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("warp"),
        });
        {
            let mut pass = binding::clear_pass(&mut encoder, "warp", target);
            if let Some(indices) = &self.indices {
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind_group, &[]);
                pass.set_vertex_buffer(0, self.vertices.slice(..));
                pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..self.index_count, 0, 0..1);
            }
        }
        queue.submit([encoder.finish()]);
        check_gpu(scope)
    }
}
