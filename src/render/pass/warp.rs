//! The warp pass: a domemaster texture drawn through a Bourke spherical-mirror mesh
//! ([`WarpMesh`]) onto a projector-sized view (`shaders/warp.wgsl`).

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use crate::render::RenderError;
use crate::render::gpu::format::{SrgbBy, output_encoding, source_decoding};
use crate::render::gpu::layout::{self, bind_group, linear_clamp_sampler, sequential};
use crate::render::gpu::pipeline::{RenderPipelineDesc, clear_pass, render_pipeline};
use crate::render::gpu::uniforms::{Uniform, UniformBuffer};
use crate::render::gpu::{Gpu, scoped};
use crate::render::warp::WarpMesh;

/// Constants of `shaders/warp.wgsl` (members described there).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct WarpGlobals {
    inv_aspect: f32,
    decode_srgb: u32,
    encode_srgb: u32,
}

impl Uniform for WarpGlobals {
    const WGSL_STRUCT: &'static str = "WarpGlobals";
    const SHADER: &'static str = "warp.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] = crate::uniform_members!(WarpGlobals {
        inv_aspect,
        decode_srgb,
        encode_srgb
    });
}

/// One mesh node as the vertex shader sees it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct WarpVertex {
    xy: [f32; 2],
    uvi: [f32; 3],
}

const VERTEX_LAYOUT: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<WarpVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x3],
    })];

/// The mesh on the GPU.
struct MeshBuffers {
    vertices: wgpu::Buffer,
    /// `None` for a mesh without a drawn triangle.
    indices: Option<wgpu::Buffer>,
    index_count: u32,
}

fn upload(device: &wgpu::Device, mesh: &WarpMesh) -> MeshBuffers {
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
    MeshBuffers {
        vertices,
        indices,
        index_count: tris.len() as u32,
    }
}

/// Draws a domemaster texture through a warp mesh into a projector-sized view.
///
/// Source formats: `Rgba8UnormSrgb` (hardware sRGB decoding) or `Rgba16Float` holding
/// sRGB-encoded values (what [`crate::render::DomeRenderer`] writes into a
/// `Rgba16Float` view; the shader decodes). The intensity multiplies linear RGB. Output
/// formats: those of the dome renderer ([`crate::render::gpu::format`]).
pub struct WarpPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    globals: UniformBuffer<WarpGlobals>,
    mesh: MeshBuffers,
    decoding: SrgbBy,
    /// Who encodes the output (the warp does not dither).
    encoding: SrgbBy,
    output_format: wgpu::TextureFormat,
}

impl WarpPass {
    /// Uploads `mesh` and builds the pipeline for `source_format` -> `output_format`.
    pub fn new(
        gpu: &Gpu<'_>,
        mesh: &WarpMesh,
        source_format: wgpu::TextureFormat,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let device = gpu.device;
        let decoding = source_decoding(source_format)?;
        let encoding = output_encoding(output_format)?.srgb;
        scoped(device, wgpu::ErrorFilter::Validation, || {
            // Constants, the domemaster, its sampler.
            let layout = sequential(
                device,
                "warp layout",
                wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                &[
                    layout::constants(),
                    layout::texture_2d(true),
                    layout::sampler(),
                ],
            );
            let desc = RenderPipelineDesc {
                label: "warp pipeline",
                shader: "warp.wgsl",
                vertex: "vs_warp",
                fragment: "fs_warp",
                buffers: &VERTEX_LAYOUT,
                format: output_format,
                blend: None,
            };
            Ok(Self {
                pipeline: render_pipeline(device, &desc, &layout)?,
                layout,
                sampler: linear_clamp_sampler(device, "warp sampler"),
                globals: UniformBuffer::new(device, "warp globals"),
                mesh: upload(device, mesh),
                decoding,
                encoding,
                output_format,
            })
        })
    }

    /// The format of the views [`Self::render`] draws into.
    pub fn output_format(&self) -> wgpu::TextureFormat {
        self.output_format
    }

    /// The bind group that samples `source` (the domemaster).
    pub fn bind_source(
        &self,
        device: &wgpu::Device,
        source: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "warp bind group",
            &self.layout,
            &[
                self.globals.binding(),
                wgpu::BindingResource::TextureView(source),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        )
    }

    /// Writes the constants for a target of `target_size` (mesh x is divided by its
    /// aspect, width / height).
    pub fn prepare(&self, queue: &wgpu::Queue, target_size: [u32; 2]) {
        let aspect = target_size[0].max(1) as f32 / target_size[1].max(1) as f32;
        let globals = WarpGlobals {
            inv_aspect: 1.0 / aspect,
            decode_srgb: self.decoding.shader_flag(),
            encode_srgb: self.encoding.shader_flag(),
        };
        self.globals.write(queue, &globals);
    }

    /// Records the pass: clears `target` to black and draws the source of `source` (from
    /// [`Self::bind_source`]) through the mesh.
    pub fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        source: &wgpu::BindGroup,
        target: &wgpu::TextureView,
    ) {
        let mut pass = clear_pass(encoder, "warp", target);
        if let Some(indices) = &self.mesh.indices {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, source, &[]);
            pass.set_vertex_buffer(0, self.mesh.vertices.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.mesh.index_count, 0, 0..1);
        }
    }

    /// Clears `target` (a `target_size` view of the output format) to black, draws
    /// `source` (the domemaster) through the mesh, and submits.
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        source: &wgpu::TextureView,
        target: &wgpu::TextureView,
        target_size: [u32; 2],
    ) -> Result<(), RenderError> {
        self.prepare(queue, target_size);
        scoped(device, wgpu::ErrorFilter::Validation, || {
            let bind_group = self.bind_source(device, source);
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("warp"),
            });
            self.record(&mut encoder, &bind_group, target);
            queue.submit([encoder.finish()]);
            Ok(())
        })
    }
}
