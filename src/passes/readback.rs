//! `readback` (transfer, final frame only): copies images into host-visible
//! buffers the CPU reads after the frame's fence.

use crate::error::Result;
use crate::gpu::{vk, Buffer, Gpu, MemoryLocation};
use crate::graph::{Access, BufferId, FrameGraph, ImageId, Queue, ResourceStates};

/// A host buffer sized for `bytes`, reused while large enough.
pub fn ensure(gpu: &Gpu, slot: &mut Option<Buffer>, name: &str, bytes: u64) -> Result<()> {
    if slot.as_ref().map(|b| b.size < bytes).unwrap_or(true) {
        *slot = Some(Buffer::new(gpu, name, bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?);
    }
    Ok(())
}

/// One copy: mip `mip` of an image into a host buffer named `name`.
pub struct Copy<'a> {
    pub image: ImageId,
    pub mip: u32,
    pub buffer: &'a Buffer,
    pub name: String,
}

/// Adds one pass making every copy. The buffers keep their state across
/// frames (`states`), so back-to-back readbacks are ordered.
pub fn add<'a>(g: &mut FrameGraph<'a>, states: &ResourceStates, copies: Vec<Copy<'a>>) {
    let targets: Vec<(ImageId, u32, BufferId)> = copies
        .iter()
        .map(|c| {
            let b = g.import_buffer(&c.name, c.buffer, states.import(&c.name));
            g.readback(b);
            (c.image, c.mip, b)
        })
        .collect();
    let mut pass = g.pass("readback", Queue::Transfer);
    for &(img, mip, buf) in &targets {
        pass = pass.read_mips(img, Access::TransferRead, mip..mip + 1).write(buf, Access::TransferWrite);
    }
    pass.record(move |cx| {
        for &(img, mip, buf) in &targets {
            cx.rec.copy_image_to_buffer(cx.image(img), mip, cx.buffer(buf));
        }
        Ok(())
    });
}

/// RGBA16F → f32 (the normal images).
pub fn halves_to_rgba(bytes: &[u8]) -> Vec<[f32; 4]> {
    let half = |b: [u8; 2]| exr::prelude::f16::from_bits(u16::from_le_bytes(b)).to_f32();
    bytes.chunks_exact(8).map(|c| std::array::from_fn(|i| half([c[2 * i], c[2 * i + 1]]))).collect()
}

/// RGBA16F → RGB f32 (the anisotropic pyramid's levels).
pub fn halves_to_rgb(bytes: &[u8]) -> Vec<[f32; 3]> {
    halves_to_rgba(bytes).into_iter().map(|p| [p[0], p[1], p[2]]).collect()
}
