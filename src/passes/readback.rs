//! `readback` (transfer, final frame only): copies images into host-visible
//! buffers the CPU reads after the frame's fence.

use crate::error::Result;
use crate::gpu::{vk, Buffer, Gpu, MemoryLocation};
use crate::graph::{Access, FrameGraph, ImportState, Queue, ResourceId};

/// A host buffer sized for `bytes`, reused while large enough.
pub fn ensure(gpu: &Gpu, slot: &mut Option<Buffer>, name: &str, bytes: u64) -> Result<()> {
    if slot.as_ref().map(|b| b.size < bytes).unwrap_or(true) {
        *slot = Some(Buffer::new(gpu, name, bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?);
    }
    Ok(())
}

/// Adds one pass copying each `(image, buffer)` pair.
pub fn add<'a>(g: &mut FrameGraph<'a>, copies: &[(ResourceId, &'a Buffer, &str)]) {
    let targets: Vec<(ResourceId, ResourceId)> = copies
        .iter()
        .map(|(img, buf, name)| {
            let b = g.import_buffer(name, buf, ImportState::Undefined);
            g.readback(b);
            (*img, b)
        })
        .collect();
    let mut pass = g.pass("readback", Queue::Transfer);
    for (img, buf) in &targets {
        pass = pass.read(*img, Access::TransferRead).write(*buf, Access::TransferWrite);
    }
    pass.record(move |cx| {
        for (img, buf) in &targets {
            cx.rec.copy_image_to_buffer(cx.image(*img), 0, cx.buffer(*buf));
        }
        Ok(())
    });
}
