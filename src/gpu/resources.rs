//! Buffers, images and samplers, all memory through `gpu-allocator`. Each
//! owns an `Arc<Context>` so it can free itself, and the device outlives it.

use super::context::{Context, Gpu};
use crate::error::{Error, Result, VkContext};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Sampler kinds the passes use; indices into `Context::samplers`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SamplerKind {
    /// Exact texel fetches (G-buffer reads).
    Nearest = 0,
    /// Bilinear, clamped on every axis.
    LinearClamp = 1,
    /// Bilinear, wrapping in u (longitude) and clamped in v: lat-long maps.
    LatLong = 2,
    /// Trilinear (linear within and between mip levels), clamped: the voxel
    /// pyramid read by the cone tracer.
    Trilinear = 3,
}

pub(super) fn create_samplers(device: &ash::Device) -> Result<[vk::Sampler; 4]> {
    let make = |filter: vk::Filter, u: vk::SamplerAddressMode, mip: vk::SamplerMipmapMode| {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(mip)
            .address_mode_u(u)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(vk::LOD_CLAMP_NONE);
        // SAFETY: valid device and create info.
        unsafe { device.create_sampler(&info, None) }.vk("vkCreateSampler")
    };
    Ok([
        make(vk::Filter::NEAREST, vk::SamplerAddressMode::CLAMP_TO_EDGE, vk::SamplerMipmapMode::NEAREST)?,
        make(vk::Filter::LINEAR, vk::SamplerAddressMode::CLAMP_TO_EDGE, vk::SamplerMipmapMode::NEAREST)?,
        make(vk::Filter::LINEAR, vk::SamplerAddressMode::REPEAT, vk::SamplerMipmapMode::NEAREST)?,
        make(vk::Filter::LINEAR, vk::SamplerAddressMode::CLAMP_TO_EDGE, vk::SamplerMipmapMode::LINEAR)?,
    ])
}

impl Context {
    pub fn sampler(&self, kind: SamplerKind) -> vk::Sampler {
        self.samplers[kind as usize]
    }

    fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> Result<Allocation> {
        let mut a = self.allocator.lock().map_err(|_| Error::Invalid("allocator lock poisoned".into()))?;
        a.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })
        .map_err(|source| Error::Alloc { name: name.into(), source })
    }

    fn free(&self, allocation: Allocation) {
        if let Ok(mut a) = self.allocator.lock() {
            let _ = a.free(allocation);
        }
    }
}

/// Every aspect of `format`: what a barrier's range names (a depth/stencil
/// image's layout changes for both aspects at once; the view a pass samples
/// names DEPTH only).
pub fn format_aspects(format: vk::Format) -> vk::ImageAspectFlags {
    use vk::Format as F;
    match format {
        F::D32_SFLOAT | F::D16_UNORM | F::X8_D24_UNORM_PACK32 => vk::ImageAspectFlags::DEPTH,
        F::D16_UNORM_S8_UINT | F::D24_UNORM_S8_UINT | F::D32_SFLOAT_S8_UINT => {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        }
        F::S8_UINT => vk::ImageAspectFlags::STENCIL,
        _ => vk::ImageAspectFlags::COLOR,
    }
}

pub struct Buffer {
    ctx: Gpu,
    pub raw: vk::Buffer,
    pub size: u64,
    pub name: String,
    /// `None` for a host's buffer (`Buffer::external`): never destroyed here.
    allocation: Option<Allocation>,
}

impl Buffer {
    /// A host's buffer of `size` bytes, for the frame graph to bind and
    /// order; never destroyed here.
    pub fn external(ctx: &Gpu, name: &str, raw: vk::Buffer, size: u64) -> Buffer {
        Buffer { ctx: Arc::clone(ctx), raw, size, name: name.into(), allocation: None }
    }

    pub fn new(
        ctx: &Gpu,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let size = size.max(4);
        let info = vk::BufferCreateInfo::default().size(size).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid device and create info.
        let raw = unsafe { ctx.device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        let req = unsafe { ctx.device.get_buffer_memory_requirements(raw) };
        let allocation = match ctx.allocate(name, req, location, true) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: the buffer was never bound or used.
                unsafe { ctx.device.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: memory comes from the allocator with the buffer's own requirements.
        unsafe { ctx.device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }
            .vk("vkBindBufferMemory")?;
        ctx.name(raw, name);
        Ok(Buffer { ctx: Arc::clone(ctx), raw, size, name: name.into(), allocation: Some(allocation) })
    }

    /// A host-visible buffer filled with `data` (meshes, tables, staging).
    pub fn with_data(ctx: &Gpu, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
        let mut b = Buffer::new(ctx, name, data.len() as u64, usage, MemoryLocation::CpuToGpu)?;
        b.write(data)?;
        Ok(b)
    }

    pub fn write(&mut self, data: &[u8]) -> Result<()> {
        let slice = self.mapped_mut()?;
        if data.len() > slice.len() {
            return Err(Error::Invalid(format!("{} bytes do not fit buffer {:?}", data.len(), self.name)));
        }
        slice[..data.len()].copy_from_slice(data);
        Ok(())
    }

    fn mapped_mut(&mut self) -> Result<&mut [u8]> {
        let name = self.name.clone();
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| Error::Invalid(format!("buffer {name:?} is not host-visible")))
    }

    /// Bytes of a host-visible buffer; the caller has waited for the GPU.
    pub fn read(&self) -> Result<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..self.size as usize])
            .ok_or_else(|| Error::Invalid(format!("buffer {:?} is not host-visible", self.name)))
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        let Some(allocation) = self.allocation.take() else {
            return; // the host's
        };
        // SAFETY: owners drop buffers only after the frames using them completed
        // (frame fences are waited for before resources are released).
        unsafe { self.ctx.device.destroy_buffer(self.raw, None) };
        self.ctx.free(allocation);
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ImageDesc {
    pub format: vk::Format,
    pub extent: [u32; 3],
    pub mip_levels: u32,
    /// 3D when `extent[2] > 1`.
    pub usage: vk::ImageUsageFlags,
}

impl ImageDesc {
    pub fn d2(format: vk::Format, width: u32, height: u32, usage: vk::ImageUsageFlags) -> Self {
        ImageDesc { format, extent: [width, height, 1], mip_levels: 1, usage }
    }
    pub fn is_3d(&self) -> bool {
        self.extent[2] > 1
    }
    /// Every aspect of the format (`format_aspects`).
    pub fn aspect(&self) -> vk::ImageAspectFlags {
        format_aspects(self.format)
    }
    pub fn mip_extent(&self, level: u32) -> [u32; 3] {
        self.extent.map(|e| (e >> level).max(1))
    }
}

pub struct Image {
    ctx: Gpu,
    pub raw: vk::Image,
    /// A view of every mip level (for sampling).
    pub view: vk::ImageView,
    /// One view per mip level (for storage writes to a single level).
    pub mip_views: Vec<vk::ImageView>,
    pub desc: ImageDesc,
    pub name: String,
    /// `None` for a host's image (`Image::external`): image and view are the host's.
    allocation: Option<Allocation>,
}

impl Image {
    pub fn new(ctx: &Gpu, name: &str, desc: ImageDesc) -> Result<Image> {
        let image_type = if desc.is_3d() { vk::ImageType::TYPE_3D } else { vk::ImageType::TYPE_2D };
        let info = vk::ImageCreateInfo::default()
            .image_type(image_type)
            .format(desc.format)
            .extent(vk::Extent3D { width: desc.extent[0], height: desc.extent[1], depth: desc.extent[2] })
            .mip_levels(desc.mip_levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info (format support is the caller's choice
        // of widely supported formats).
        let raw = unsafe { ctx.device.create_image(&info, None) }.vk("vkCreateImage")?;
        let req = unsafe { ctx.device.get_image_memory_requirements(raw) };
        let allocation = match ctx.allocate(name, req, MemoryLocation::GpuOnly, false) {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_image(raw, None) };
                return Err(e);
            }
        };
        unsafe { ctx.device.bind_image_memory(raw, allocation.memory(), allocation.offset()) }
            .vk("vkBindImageMemory")?;
        ctx.name(raw, name);
        let view_type = if desc.is_3d() { vk::ImageViewType::TYPE_3D } else { vk::ImageViewType::TYPE_2D };
        let make_view = |base: u32, count: u32| {
            let info = vk::ImageViewCreateInfo::default()
                .image(raw)
                .view_type(view_type)
                .format(desc.format)
                .subresource_range(vk::ImageSubresourceRange {
                    aspect_mask: desc.aspect(),
                    base_mip_level: base,
                    level_count: count,
                    base_array_layer: 0,
                    layer_count: 1,
                });
            // SAFETY: the range lies inside the image just created.
            unsafe { ctx.device.create_image_view(&info, None) }.vk("vkCreateImageView")
        };
        let view = make_view(0, desc.mip_levels)?;
        ctx.name(view, name);
        let mut mip_views = Vec::new();
        for level in 0..desc.mip_levels {
            let v = make_view(level, 1)?;
            ctx.name(v, &format!("{name}[mip {level}]"));
            mip_views.push(v);
        }
        Ok(Image { ctx: Arc::clone(ctx), raw, view, mip_views, desc, name: name.into(), allocation: Some(allocation) })
    }

    /// A host's single-level 2D image and its view, for the frame graph to
    /// transition and bind; never destroyed here.
    pub fn external(ctx: &Gpu, name: &str, desc: ImageDesc, raw: vk::Image, view: vk::ImageView) -> Image {
        Image { ctx: Arc::clone(ctx), raw, view, mip_views: vec![view], desc, name: name.into(), allocation: None }
    }

    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.desc.aspect(),
            base_mip_level: 0,
            level_count: self.desc.mip_levels,
            base_array_layer: 0,
            layer_count: 1,
        }
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        let Some(allocation) = self.allocation.take() else {
            return; // the host's
        };
        // SAFETY: as for `Buffer`: no pending GPU work uses the image any more.
        unsafe {
            for v in &self.mip_views {
                self.ctx.device.destroy_image_view(*v, None);
            }
            self.ctx.device.destroy_image_view(self.view, None);
            self.ctx.device.destroy_image(self.raw, None);
        }
        self.ctx.free(allocation);
    }
}
