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

/// The most captions one frame draws (`CAPTION_SIGNS` of `shaders/caption.wgsl`).
pub const MAX_SIGNS: usize = 6;

/// Texels of empty rows between two signs stacked in the caption texture, so that the
/// mip levels a caption is drawn with do not bleed one sign into the next.
const ATLAS_GAP_PX: u32 = 32;

/// One sign of `shaders/caption.wgsl`: unit vectors of the sign (projection frame), in
/// w the alpha (centre) and the inverse half-extents (right, up); where its texels lie
/// in the caption texture.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct CaptionSign {
    centre: [f32; 4],
    right: [f32; 4],
    up: [f32; 4],
    atlas: [f32; 4],
}

impl Uniform for CaptionSign {
    const WGSL_STRUCT: &'static str = "CaptionSign";
    const SHADER: &'static str = "caption.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] = crate::uniform_members!(CaptionSign {
        centre,
        right,
        up,
        atlas
    });
}

/// Constants of `shaders/caption.wgsl`: up to [`MAX_SIGNS`] signs and their count.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct CaptionGlobals {
    signs: [CaptionSign; MAX_SIGNS],
    count: [u32; 4],
}

impl Uniform for CaptionGlobals {
    const WGSL_STRUCT: &'static str = "CaptionGlobals";
    const SHADER: &'static str = "caption.wgsl";
    const MEMBERS: &'static [(&'static str, usize)] =
        crate::uniform_members!(CaptionGlobals { signs, count });
    const CONSTANTS: &'static [(&'static str, u32)] = &[("CAPTION_SIGNS", MAX_SIGNS as u32)];
}

/// Where one sign lies in the caption texture, texels.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AtlasRect {
    /// First row.
    top_px: u32,
    /// Width and height.
    size_px: [u32; 2],
    /// Capital height.
    cap_px: f32,
}

struct CaptionTexture {
    /// The texts it holds, in order.
    texts: Vec<String>,
    /// Where each text lies.
    rects: Vec<AtlasRect>,
    /// The whole texture's size.
    size_px: [u32; 2],
    view: wgpu::TextureView,
}

/// The caption of the [`crate::render::DomeRenderer`]: the current captions (one, or
/// several signs, one per cloud), their texture (the signs stacked vertically, rebuilt
/// only when a text changes) and their constants, bound by the tone-map pass after its
/// own bindings ([`Self::binding_types`]), which composites them per pixel.
pub struct CaptionLayer {
    sampler: wgpu::Sampler,
    globals: UniformBuffer<CaptionGlobals>,
    specs: Vec<CaptionSpec>,
    texture: CaptionTexture,
    generation: u64,
}

/// The rasterised `texts` stacked into one bitmap (widest text's width), with where
/// each lies.
fn atlas(texts: &[String], max_side_px: u32) -> (CaptionBitmap, Vec<AtlasRect>) {
    let bitmaps: Vec<CaptionBitmap> = texts.iter().map(|t| rasterise(t, max_side_px)).collect();
    let width = bitmaps
        .iter()
        .map(|b| b.size_px[0])
        .max()
        .unwrap_or(1)
        .max(1);
    let mut rects = Vec::with_capacity(bitmaps.len());
    let mut top = 0u32;
    for b in &bitmaps {
        rects.push(AtlasRect {
            top_px: top,
            size_px: b.size_px,
            cap_px: b.cap_px,
        });
        top += b.size_px[1] + ATLAS_GAP_PX;
    }
    let height = top.saturating_sub(ATLAS_GAP_PX).max(1);
    let mut texels = vec![[0u8; 2]; (width * height) as usize];
    for (b, r) in bitmaps.iter().zip(&rects) {
        let [w, h] = b.size_px;
        for row in 0..h {
            let src = (row * w) as usize;
            let dst = ((r.top_px + row) * width) as usize;
            texels[dst..dst + w as usize].copy_from_slice(&b.texels[src..src + w as usize]);
        }
    }
    let cap_px = bitmaps.first().map_or(1.0, |b| b.cap_px);
    let bitmap = CaptionBitmap {
        size_px: [width, height],
        cap_px,
        texels,
    };
    (bitmap, rects)
}

fn text_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texts: &[String],
    bitmap: &CaptionBitmap,
    rects: Vec<AtlasRect>,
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
        texts: texts.to_vec(),
        rects,
        size_px: bitmap.size_px,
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
        let texture = text_texture(device, queue, &[], &empty, Vec::new());
        Self {
            sampler,
            globals,
            specs: Vec::new(),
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
        match spec {
            Some(s) => self.set_all(std::slice::from_ref(s)),
            None => self.set_all(&[]),
        }
    }

    /// The captions to draw from the next frame on (empty texts left out; at most
    /// [`MAX_SIGNS`]). Checked first; nothing changes on error.
    pub fn set_all(&mut self, specs: &[CaptionSpec]) -> Result<(), RenderError> {
        if specs.len() > MAX_SIGNS {
            return Err(RenderError::Settings(
                crate::render::settings::SettingError {
                    name: "captions",
                    value: specs.len().to_string(),
                    allowed: "at most 6 captions in one frame",
                },
            ));
        }
        for s in specs {
            s.validate()?;
        }
        self.specs = specs
            .iter()
            .filter(|s| !s.text.is_empty())
            .cloned()
            .collect();
        Ok(())
    }

    /// The (first) caption set.
    pub fn spec(&self) -> Option<&CaptionSpec> {
        self.specs.first()
    }

    /// The texts of the captions set.
    fn texts(&self) -> Vec<String> {
        self.specs.iter().map(|s| s.text.clone()).collect()
    }

    /// The sign of the (first) current caption for `settings`, for tests and previews.
    pub fn plane(&self, settings: &DomeSettings) -> Option<CaptionPlane> {
        self.planes(settings).into_iter().next()
    }

    /// The sign of every current caption for `settings` (rasterising on the CPU to
    /// learn their sizes when the GPU texture is not built yet), in order.
    pub fn planes(&self, settings: &DomeSettings) -> Vec<CaptionPlane> {
        let texts = self.texts();
        let rects = if self.texture.texts == texts {
            self.texture.rects.clone()
        } else {
            atlas(&texts, 8192).1
        };
        self.specs
            .iter()
            .zip(rects)
            .map(|(spec, r)| caption_plane(spec, r.size_px, r.cap_px, settings))
            .collect()
    }

    /// Before a frame: rasterises changed texts, writes the uniforms (alpha 0 draws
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
        let fade = settings.fade.clamp(0.0, 1.0);
        if self.specs.iter().all(|s| s.opacity * fade <= 0.0) {
            self.globals.write(queue, &CaptionGlobals::zeroed());
            return;
        }
        let texts = self.texts();
        if self.texture.texts != texts {
            let max = device.limits().max_texture_dimension_2d;
            let (bitmap, rects) = atlas(&texts, max);
            self.texture = text_texture(device, queue, &texts, &bitmap, rects);
            self.generation += 1;
        }
        let rot = view_rotation.unwrap_or(Mat4::IDENTITY);
        // Unit vectors with the inverse half-extent in w.
        let v = |p: Vec3, w: f32| {
            let q = rot.transform_vector3(p);
            [q.x, q.y, q.z, w]
        };
        let [aw, ah] = self.texture.size_px.map(|n| n.max(1) as f32);
        let mut globals = CaptionGlobals::zeroed();
        for (k, (spec, r)) in self.specs.iter().zip(&self.texture.rects).enumerate() {
            let plane = caption_plane(spec, r.size_px, r.cap_px, settings);
            globals.signs[k] = CaptionSign {
                centre: v(plane.centre, spec.opacity * fade),
                right: v(plane.right.normalize(), 1.0 / plane.right.length()),
                up: v(plane.up.normalize(), 1.0 / plane.up.length()),
                atlas: [
                    r.size_px[0] as f32 / aw,
                    r.top_px as f32 / ah,
                    r.size_px[1] as f32 / ah,
                    0.0,
                ],
            };
        }
        globals.count[0] = self.specs.len() as u32;
        self.globals.write(queue, &globals);
    }
}
