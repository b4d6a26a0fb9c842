//! The caption layer on the GPU: the current caption, its text texture (rasterised on
//! the CPU by [`crate::render::caption_text`] and uploaded only when the text changes)
//! and its constants. It draws nothing itself: the tone map binds its three resources
//! after its own and composites the sign per pixel (`shaders/caption.wgsl`, included by
//! `tonemap.wgsl`). The geometry is [`crate::render::caption`].

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

use crate::render::RenderError;
use crate::render::caption::{CaptionPlane, CaptionSpec, caption_plane};
use crate::render::caption_text::{CaptionBitmap, mip_chain, rasterise};
use crate::render::gpu::layout;
use crate::render::gpu::uniforms::{Uniform, UniformBuffer};
use crate::render::settings::DomeSettings;

/// Constants of `shaders/caption.wgsl`: unit vectors of the sign (projection frame), in
/// w the alpha (centre) and the inverse half-extents (right, up).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct CaptionGlobals {
    centre: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
}

impl Uniform for CaptionGlobals {
    const WGSL_STRUCT: &'static str = "CaptionGlobals";
    const SHADER: &'static str = "caption.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] =
        crate::uniform_members!(CaptionGlobals { centre, right, up });
}

struct CaptionTexture {
    text: String,
    size_px: [u32; 2],
    cap_px: f32,
    view: wgpu::TextureView,
}

/// The caption of the [`crate::render::DomeRenderer`]: the current caption, its texture
/// (rebuilt only when the text changes) and its constants, bound by the tone-map pass
/// after its own bindings ([`Self::binding_types`]), which composites it per pixel.
pub struct CaptionLayer {
    sampler: wgpu::Sampler,
    globals: UniformBuffer<CaptionGlobals>,
    spec: Option<CaptionSpec>,
    texture: CaptionTexture,
    generation: u64,
}

fn text_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    text: &str,
    bitmap: &CaptionBitmap,
) -> CaptionTexture {
    let levels = mip_chain(bitmap);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("caption text"),
        size: wgpu::Extent3d {
            width: bitmap.size_px[0],
            height: bitmap.size_px[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rg8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, ([w, h], texels)) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(texels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 2),
                rows_per_image: Some(*h),
            },
            wgpu::Extent3d {
                width: *w,
                height: *h,
                depth_or_array_layers: 1,
            },
        );
    }
    CaptionTexture {
        text: text.to_owned(),
        size_px: bitmap.size_px,
        cap_px: bitmap.cap_px,
        view: texture.create_view(&wgpu::TextureViewDescriptor::default()),
    }
}

impl CaptionLayer {
    /// No caption yet (a 1 × 1 empty texture bound).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("caption sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let globals = UniformBuffer::new(device, "caption globals");
        globals.write(queue, &CaptionGlobals::zeroed());
        let empty = CaptionBitmap {
            size_px: [1, 1],
            cap_px: 1.0,
            texels: vec![[0, 0]],
        };
        let texture = text_texture(device, queue, "", &empty);
        Self {
            sampler,
            globals,
            spec: None,
            texture,
            generation: 0,
        }
    }

    /// The binding types of the caption (constants, texture, sampler), which the tone
    /// map's layout appends to its own (bindings 5, 6, 7 of `shaders/caption.wgsl`).
    pub fn binding_types() -> [wgpu::BindingType; 3] {
        [
            layout::constants(),
            layout::texture_2d(true),
            layout::sampler(),
        ]
    }

    /// The resources of [`Self::binding_types`], in order.
    pub fn resources(&self) -> [wgpu::BindingResource<'_>; 3] {
        [
            self.globals.binding(),
            wgpu::BindingResource::TextureView(&self.texture.view),
            wgpu::BindingResource::Sampler(&self.sampler),
        ]
    }

    /// Changes whenever the texture is replaced (the bind group must be rebuilt).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The caption to draw from the next frame on (`None`: none). Checked first;
    /// nothing changes on error.
    pub fn set(&mut self, spec: Option<&CaptionSpec>) -> Result<(), RenderError> {
        if let Some(s) = spec {
            s.validate()?;
        }
        self.spec = spec.filter(|s| !s.text.is_empty()).cloned();
        Ok(())
    }

    /// The caption set.
    pub fn spec(&self) -> Option<&CaptionSpec> {
        self.spec.as_ref()
    }

    /// The sign of the current caption for `settings` (rasterising on the CPU to learn
    /// its size when the GPU texture is not built yet), for tests and previews.
    pub fn plane(&self, settings: &DomeSettings) -> Option<CaptionPlane> {
        let spec = self.spec.as_ref()?;
        let (size, cap) = if self.texture.text == spec.text {
            (self.texture.size_px, self.texture.cap_px)
        } else {
            let b = rasterise(&spec.text, 8192);
            (b.size_px, b.cap_px)
        };
        Some(caption_plane(spec, size, cap, settings))
    }

    /// Before a frame: rasterises a changed text, writes the uniforms (alpha 0 draws
    /// nothing: no caption, opacity or fade 0).
    /// `settings` are the frame's (projection, tilt, heading, fade), `view_rotation` the
    /// 360° face's, if any.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        settings: &DomeSettings,
        view_rotation: Option<Mat4>,
    ) {
        let alpha = self
            .spec
            .as_ref()
            .map_or(0.0, |s| s.opacity * settings.fade.clamp(0.0, 1.0));
        let Some(spec) = self.spec.as_ref().filter(|_| alpha > 0.0) else {
            self.globals.write(queue, &CaptionGlobals::zeroed());
            return;
        };
        if self.texture.text != spec.text {
            let max = device.limits().max_texture_dimension_2d;
            let bitmap = rasterise(&spec.text, max);
            self.texture = text_texture(device, queue, &spec.text, &bitmap);
            self.generation += 1;
        }
        let plane = caption_plane(spec, self.texture.size_px, self.texture.cap_px, settings);
        let rot = view_rotation.unwrap_or(Mat4::IDENTITY);
        // Unit vectors with the inverse half-extent in w.
        let v = |p: Vec3, w: f32| {
            let q = rot.transform_vector3(p);
            [q.x, q.y, q.z, w]
        };
        let globals = CaptionGlobals {
            centre: v(plane.centre, alpha),
            right: v(plane.right.normalize(), 1.0 / plane.right.length()),
            up: v(plane.up.normalize(), 1.0 / plane.up.length()),
        };
        self.globals.write(queue, &globals);
    }
}
