//! Construction of the [`DomeRenderer`]: shaders, bind-group layouts, the sprite,
//! tone-map and exposure pipelines, and the buffers they share.

use super::*;
use crate::render::binding;

impl DomeRenderer {
    /// Builds the pipelines for views of `output_format`: `Bgra8UnormSrgb` /
    /// `Rgba8UnormSrgb` (windows, 8-bit export; hardware sRGB encoding, dithered),
    /// `Rgba8Unorm`/`Bgra8Unorm`, `Rgba16Unorm`, `Rgba16Float` (shader sRGB encoding).
    ///
    /// The HDR accumulation format is [`preferred_hdr_format`].
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        Self::with_hdr_format(device, queue, output_format, preferred_hdr_format(device))
    }

    /// As [`Self::new`] with an explicit HDR format (`Rgba16Float`, or `Rgba32Float` on
    /// devices with `FLOAT32_BLENDABLE`).
    pub fn with_hdr_format(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        output_format: wgpu::TextureFormat,
        hdr_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        output_params(output_format)?;
        if !matches!(
            hdr_format,
            wgpu::TextureFormat::Rgba16Float | wgpu::TextureFormat::Rgba32Float
        ) {
            return Err(RenderError::UnsupportedFormat(hdr_format));
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let sprite_module = shader(device, "sprites.wgsl")?;
        let tonemap_module = shader(device, "tonemap.wgsl")?;

        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("dome globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_entry =
            binding::constants_entry(0, wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT);
        let sprite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sprite layout"),
            entries: &[
                globals_entry,
                binding::texture_entry(
                    1,
                    wgpu::ShaderStages::VERTEX,
                    wgpu::TextureViewDimension::D2,
                    true,
                ),
                binding::sampler_entry(2, wgpu::ShaderStages::VERTEX),
            ],
        });
        let caption_entries = CaptionLayer::layout_entries();
        let tonemap_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tonemap layout"),
            entries: &[
                globals_entry,
                binding::texture_entry(
                    1,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2,
                    false,
                ),
                binding::texture_entry(
                    2,
                    wgpu::ShaderStages::FRAGMENT,
                    wgpu::TextureViewDimension::D2,
                    true,
                ),
                binding::sampler_entry(3, wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                caption_entries[0],
                caption_entries[1],
                caption_entries[2],
            ],
        });
        let storage_entry = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: false },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let exposure_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("exposure layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ..globals_entry
                },
                binding::texture_entry(
                    1,
                    wgpu::ShaderStages::COMPUTE,
                    wgpu::TextureViewDimension::D2,
                    false,
                ),
                storage_entry(2),
                storage_entry(3),
            ],
        });
        let histogram = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density histogram"),
            size: HIST_BINS * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let column_range = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density range"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let range_readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column-density range readback"),
            size: 16,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });

        let lut = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("colormap lut"),
            size: wgpu::Extent3d {
                width: LUT_SIZE,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let lut_view = lut.create_view(&wgpu::TextureViewDescriptor::default());
        let sampler = binding::linear_clamp_sampler(device, "colormap sampler");
        let sprite_bind_group = binding::bind_group(
            device,
            "sprite bind group",
            &sprite_layout,
            &[
                globals.as_entire_binding(),
                wgpu::BindingResource::TextureView(&lut_view),
                wgpu::BindingResource::Sampler(&sampler),
            ],
        );

        let additive = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let sprite_pipeline = binding::render_pipeline(
            device,
            &binding::PipelineSpec {
                label: "sprite pipeline",
                layout: &sprite_layout,
                module: &sprite_module,
                vertex: "vs_sprite",
                fragment: "fs_sprite",
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: INSTANCE_STRIDE,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32],
                })],
                format: hdr_format,
                blend: Some(wgpu::BlendState {
                    color: additive,
                    alpha: additive,
                }),
            },
        );
        let tonemap_pipeline = binding::render_pipeline(
            device,
            &binding::PipelineSpec {
                label: "tonemap pipeline",
                layout: &tonemap_layout,
                module: &tonemap_module,
                vertex: "vs_fullscreen",
                fragment: "fs_tonemap",
                buffers: &[],
                format: output_format,
                blend: None,
            },
        );
        let exposure_module = shader(device, "exposure.wgsl")?;
        let exposure_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("exposure pipeline layout"),
            bind_group_layouts: &[Some(&exposure_layout)],
            immediate_size: 0,
        });
        let compute = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&exposure_pl),
                module: &exposure_module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let exposure_pipeline = compute("cs_histogram");
        let range_pipeline = compute("cs_range");
        let caption = CaptionLayer::new(device, queue);
        check_gpu(scope)?;

        let mut renderer = Self {
            output_format,
            hdr_format,
            settings: DomeSettings::default(),
            scene: Scene::default(),
            globals,
            sprite_pipeline,
            tonemap_pipeline,
            tonemap_layout,
            sprite_bind_group,
            lut,
            lut_colormap: None,
            hdr: Vec::new(),
            instances: None,
            instance_count: 0,
            staging: Vec::new(),
            auto_range: (0.0, 1.0),
            typed_colours: false,
            exposure_pipeline,
            range_pipeline,
            exposure_layout,
            histogram,
            column_range,
            range_readback,
            lut_view,
            sampler,
            cloud: None,
            view_cloud: None,
            smoothing: None,
            last_render: None,
            view_rotation: None,
            caption,
        };
        renderer.write_lut(queue);
        Ok(renderer)
    }
}
