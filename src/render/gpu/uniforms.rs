//! Pass constants: `#[repr(C)]` `bytemuck` structs written into read-only storage
//! buffers ([`super::layout::constants`] says why storage, not uniform, buffers).
//!
//! Each struct has a twin in WGSL. [`Uniform`] names the twin and lists the struct's
//! members with their byte offsets (`std::mem::offset_of!`, through
//! [`uniform_members!`](crate::uniform_members)) and the values of the WGSL constants
//! its enum members take; `tests/cpu/render_uniforms.rs` parses each shader of [`layouts`]
//! with naga (`wgpu::naga`, the version wgpu uses) and checks the size, the member
//! names, every offset and every constant against it, so a field added or moved on one
//! side only fails the tests.

use std::marker::PhantomData;

/// A struct of pass constants with a WGSL twin.
pub trait Uniform: bytemuck::Pod {
    /// The WGSL struct's name.
    const WGSL_STRUCT: &'static str;
    /// The shader file in `shaders/` that declares it (directly or by `//!include`).
    const SHADER: &'static str;
    /// Each member's name and byte offset, in declaration order.
    const MEMBERS: &'static [(&'static str, usize)];
    /// WGSL `u32` constants (by name) the values of its enum members and sizes are
    /// written as, with their Rust values.
    const CONSTANTS: &'static [(&'static str, u32)] = &[];
}

/// The `(name, offset)` list of [`Uniform::MEMBERS`] for the fields of `$ty`.
#[macro_export]
macro_rules! uniform_members {
    ($ty:ty { $($field:ident),+ $(,)? }) => {
        &[$((stringify!($field), std::mem::offset_of!($ty, $field))),+]
    };
}

/// A storage buffer holding one `T`.
pub struct UniformBuffer<T> {
    buffer: wgpu::Buffer,
    value: PhantomData<T>,
}

impl<T: Uniform> UniformBuffer<T> {
    /// A buffer of `size_of::<T>()` bytes (contents undefined until [`Self::write`]).
    pub fn new(device: &wgpu::Device, label: &str) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: std::mem::size_of::<T>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            buffer,
            value: PhantomData,
        }
    }

    /// Writes `value` (before the next submit).
    pub fn write(&self, queue: &wgpu::Queue, value: &T) {
        queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(value));
    }

    /// The whole buffer as a binding.
    pub fn binding(&self) -> wgpu::BindingResource<'_> {
        self.buffer.as_entire_binding()
    }
}

/// What `tests/cpu/render_uniforms.rs` compares of one [`Uniform`] with its WGSL twin.
#[derive(Clone, Debug)]
pub struct UniformLayout {
    /// [`Uniform::WGSL_STRUCT`].
    pub wgsl_struct: &'static str,
    /// [`Uniform::SHADER`].
    pub shader: &'static str,
    /// `size_of` the Rust struct, bytes.
    pub size: usize,
    /// [`Uniform::MEMBERS`].
    pub members: &'static [(&'static str, usize)],
    /// [`Uniform::CONSTANTS`].
    pub constants: &'static [(&'static str, u32)],
}

impl UniformLayout {
    /// The layout of `T`.
    pub fn of<T: Uniform>() -> Self {
        Self {
            wgsl_struct: T::WGSL_STRUCT,
            shader: T::SHADER,
            size: std::mem::size_of::<T>(),
            members: T::MEMBERS,
            constants: T::CONSTANTS,
        }
    }
}

/// Every pass's constants (a pass with a new [`Uniform`] adds it here).
pub fn layouts() -> Vec<UniformLayout> {
    use crate::render::{pass, renderer};
    vec![
        UniformLayout::of::<renderer::constants::Globals>(),
        UniformLayout::of::<pass::caption::CaptionGlobals>(),
        UniformLayout::of::<pass::caption::CaptionSign>(),
        UniformLayout::of::<pass::panorama::PanoramaGlobals>(),
        UniformLayout::of::<pass::warp::WarpGlobals>(),
    ]
}
