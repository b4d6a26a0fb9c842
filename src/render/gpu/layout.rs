//! Bind-group layouts as a sequence of binding types, and the bind groups over them.
//!
//! Every pass binds one group whose bindings are numbered 0, 1, 2, … in the order of its
//! WGSL declarations, so a layout is written as that list
//! (`sequential(device, label, stages, &[constants(), texture_2d(true), sampler()])`)
//! and a bind group as the list of resources in the same order ([`bind_group`]).

/// A pass's per-frame constants: a read-only storage buffer, `var<storage, read>` in
/// WGSL, not a uniform buffer. Mesa 22.3's lavapipe recompiles a shader whose branches
/// test uniform-buffer values ("inlined uniforms") every time its pipeline is bound and
/// never frees the code: 0.3 MiB per frame drawn (docs/reliability.md, "Live soak"). It
/// inlines only uniform-buffer loads. The structs' layout in a storage buffer follows
/// WGSL's rules, which `tests/cpu/render_uniforms.rs` holds the Rust twins to.
pub fn constants() -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only: true },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// A storage buffer the shader writes (`var<storage, read_write>`).
pub fn storage_read_write() -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only: false },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// A float `texture_2d` (`filterable` when it is sampled linearly).
pub fn texture_2d(filterable: bool) -> wgpu::BindingType {
    texture(wgpu::TextureViewDimension::D2, filterable)
}

/// A float texture of `dimension` (`filterable` when it is sampled linearly).
pub fn texture(dimension: wgpu::TextureViewDimension, filterable: bool) -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable },
        view_dimension: dimension,
        multisampled: false,
    }
}

/// A filtering sampler.
pub fn sampler() -> wgpu::BindingType {
    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)
}

/// The layout whose binding `i` is `types[i]`, each seen by `visibility`.
pub fn sequential(
    device: &wgpu::Device,
    label: &str,
    visibility: wgpu::ShaderStages,
    types: &[wgpu::BindingType],
) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = types
        .iter()
        .enumerate()
        .map(|(i, ty)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility,
            ty: *ty,
            count: None,
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// A bind group of `layout` whose entries are `resources` at bindings 0, 1, 2, … in
/// order.
pub fn bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource<'_>],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
        .iter()
        .enumerate()
        .map(|(i, r)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: r.clone(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A bilinear sampler that clamps at the edges (colormap lookups, resampling one
/// rendered image into another, the blit).
pub fn linear_clamp_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}
