//! An offscreen render target with CPU readback (export, tests, benchmarks).

use super::RenderError;
use super::gpu::scoped;

/// A texture [`crate::render::DomeRenderer::render`] can draw into, plus the buffer to
/// read it back.
pub struct OffscreenTarget {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    size_px: [u32; 2],
    format: wgpu::TextureFormat,
    readback: wgpu::Buffer,
    padded_bytes_per_row: u32,
}

/// Output format for a PNG bit depth: 8 -> `Rgba8UnormSrgb`; 16 -> the first of
/// `Rgba16Unorm` (exact 16 bit), `Rgba32Float` (24-bit mantissa) and `Rgba16Float`
/// (11 significant bits, still above 8) that the device can render to and copy out of,
/// as the adapter reports it ([`super::caps::sixteen_bit_format`]; on GL `Rgba32Float`
/// is not a render target). Refuses, naming the adapter, when none can.
pub fn format_for_bit_depth(
    adapter: &wgpu::Adapter,
    device: &wgpu::Device,
    bits: u8,
) -> Result<wgpu::TextureFormat, RenderError> {
    use super::caps::{Output, is_render_target, sixteen_bit_format};
    let (output, found) = if bits <= 8 {
        let f = wgpu::TextureFormat::Rgba8UnormSrgb;
        (
            Output::Export8,
            is_render_target(adapter, device.features(), f).then_some(f),
        )
    } else {
        (
            Output::Export16,
            sixteen_bit_format(adapter, device.features()),
        )
    };
    found.ok_or_else(|| RenderError::Unsupported {
        output: output.name(),
        adapter: super::gpu::describe_adapter(adapter),
        missing: if bits <= 8 {
            "Rgba8UnormSrgb as a render target that can be copied out".into()
        } else {
            "a 16-bit render target (Rgba16Unorm, Rgba32Float or Rgba16Float)".into()
        },
    })
}

fn bytes_per_pixel(format: wgpu::TextureFormat) -> Result<u32, RenderError> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba8UnormSrgb | F::Rgba8Unorm | F::Bgra8UnormSrgb | F::Bgra8Unorm => Ok(4),
        F::Rgba16Unorm | F::Rgba16Float => Ok(8),
        F::Rgba32Float => Ok(16),
        other => Err(RenderError::UnsupportedFormat(other)),
    }
}

impl OffscreenTarget {
    /// A `size_px` target of `format` (see [`format_for_bit_depth`]).
    pub fn new(
        device: &wgpu::Device,
        size_px: [u32; 2],
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let bpp = bytes_per_pixel(format)?;
        let [width, height] = size_px;
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::TargetTooLarge { width, height, max });
        }
        let padded_bytes_per_row =
            (width * bpp).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let make = || {
            let texture = texture_2d(
                device,
                "offscreen target",
                size_px,
                format,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("offscreen readback"),
                size: u64::from(padded_bytes_per_row) * u64::from(height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            Ok((texture, readback))
        };
        let (texture, readback) = scoped(device, wgpu::ErrorFilter::OutOfMemory, || {
            scoped(device, wgpu::ErrorFilter::Validation, make)
        })?;
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Ok(Self {
            texture,
            view,
            size_px,
            format,
            readback,
            padded_bytes_per_row,
        })
    }

    /// The view to render into.
    pub fn view(&self) -> &wgpu::TextureView {
        &self.view
    }

    /// Size in pixels.
    pub fn size_px(&self) -> [u32; 2] {
        self.size_px
    }

    /// Texture format.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// The texture (for copies).
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// Copies the texture to the CPU: rows unpadded, top row first, raw texel bytes.
    fn read_raw(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<u8>, RenderError> {
        copy_to_cpu(
            device,
            queue,
            &self.texture,
            &self.readback,
            self.padded_bytes_per_row,
        )
    }

    /// Reads an 8-bit target back as RGBA8 (sRGB-encoded), `width * height * 4` bytes.
    pub fn read_rgba8(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<Vec<u8>, RenderError> {
        to_rgba8(self.format, self.read_raw(device, queue)?)
    }

    /// Reads a 16-bit target back as RGBA16 (sRGB-encoded), `width * height * 4` values.
    pub fn read_rgba16(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<Vec<u16>, RenderError> {
        use wgpu::TextureFormat as F;
        let raw = self.read_raw(device, queue)?;
        let quantise = |v: f32| (v.clamp(0.0, 1.0) * 65535.0).round() as u16;
        let halves = raw
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]));
        match self.format {
            F::Rgba16Unorm => Ok(halves.collect()),
            F::Rgba16Float => Ok(halves.map(|h| quantise(f32_from_f16(h))).collect()),
            F::Rgba32Float => Ok(raw
                .chunks_exact(4)
                .map(|b| quantise(f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                .collect()),
            other => Err(RenderError::UnsupportedFormat(other)),
        }
    }

    /// Reads a float target (`Rgba16Float` or `Rgba32Float`) back as RGBA f32 values as
    /// drawn, `width * height * 4` of them, unclamped.
    pub fn read_rgba_f32(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<Vec<f32>, RenderError> {
        use wgpu::TextureFormat as F;
        let raw = self.read_raw(device, queue)?;
        match self.format {
            F::Rgba16Float => Ok(raw
                .chunks_exact(2)
                .map(|b| f32_from_f16(u16::from_le_bytes([b[0], b[1]])))
                .collect()),
            F::Rgba32Float => Ok(raw
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()),
            other => Err(RenderError::UnsupportedFormat(other)),
        }
    }
}

/// Reads any 8-bit colour texture (`Rgba8*` or `Bgra8*`, with `COPY_SRC` usage) back
/// as RGBA8 rows, top first: for textures that are not an [`OffscreenTarget`] (the live
/// show's dome image, which egui also samples).
pub fn read_texture_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<u8>, RenderError> {
    let bpp = bytes_per_pixel(texture.format())?;
    let padded = (texture.width() * bpp).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("texture readback"),
        size: u64::from(padded) * u64::from(texture.height()),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let raw = copy_to_cpu(device, queue, texture, &buffer, padded)?;
    to_rgba8(texture.format(), raw)
}

/// 8-bit texels as RGBA8 (BGRA swizzled).
fn to_rgba8(format: wgpu::TextureFormat, mut raw: Vec<u8>) -> Result<Vec<u8>, RenderError> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba8UnormSrgb | F::Rgba8Unorm => Ok(raw),
        F::Bgra8UnormSrgb | F::Bgra8Unorm => {
            for px in raw.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
            Ok(raw)
        }
        other => Err(RenderError::UnsupportedFormat(other)),
    }
}

/// Copies `texture` into `buffer` (rows of `padded_bytes_per_row`), waits for the GPU
/// and returns the texels: rows unpadded, top row first, raw bytes.
fn copy_to_cpu(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    buffer: &wgpu::Buffer,
    padded_bytes_per_row: u32,
) -> Result<Vec<u8>, RenderError> {
    let (width, height) = (texture.width(), texture.height());
    let bpp = bytes_per_pixel(texture.format())?;
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback"),
    });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_bytes_per_row),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    let (tx, rx) = crossbeam_channel::bounded(1);
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        // The receiver waits below; a send error means it is gone, nothing to do.
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let row = (width * bpp) as usize;
    let mut out = Vec::with_capacity(row * height as usize);
    {
        let mapped = buffer
            .get_mapped_range(..)
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for chunk in mapped.chunks_exact(padded_bytes_per_row as usize) {
            out.extend_from_slice(&chunk[..row]);
        }
    }
    buffer.unmap();
    Ok(out)
}

/// IEEE half -> f32 (no crate needed for this one conversion).
fn f32_from_f16(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f32::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        _ => sign * (1.0 + frac / 1024.0) * 2f32.powi(exp - 15),
    }
}

/// A single-sample 2D texture of `size_px` (one layer, one mip level).
pub fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    size_px: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

#[cfg(test)]
mod tests {
    use super::f32_from_f16;

    #[test]
    fn half_conversion() {
        assert_eq!(f32_from_f16(0x3c00), 1.0);
        assert_eq!(f32_from_f16(0x3800), 0.5);
        assert_eq!(f32_from_f16(0x0000), 0.0);
        assert_eq!(f32_from_f16(0xc000), -2.0);
        assert_eq!(f32_from_f16(0x0001), 2f32.powi(-24));
    }
}
