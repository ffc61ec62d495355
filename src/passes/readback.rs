//! `readback` (transfer, final frame only): copies images into host-visible
//! buffers the CPU reads after the frame's fence.

use crate::error::Result;
use crate::gpu::{vk, Buffer, Gpu, MemoryLocation};
use crate::graph::{Access, BufferId, FrameGraph, ImageId, ImportState, PassKey, Queue, ResourceStates};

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
            let b = g.import_buffer(&c.name, c.buffer, states.import_or(&c.name, ImportState::Undefined));
            g.readback(b);
            (c.image, c.mip, b)
        })
        .collect();
    let mut pass = g.pass(PassKey::Readback, Queue::Transfer);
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

/// IEEE 754 binary16 → f32, exactly (every half is an f32): written out
/// so that the lean library needs no half-float crate.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = ((h & 0x8000) as u32) << 16;
    let exponent = ((h >> 10) & 0x1f) as u32;
    let mantissa = (h & 0x3ff) as u32;
    let bits = match exponent {
        // Zero and subnormals: mantissa × 2⁻²⁴, exact in f32.
        0 => (mantissa as f32 * f32::from_bits(0x3380_0000)).to_bits() | sign,
        // Infinities and NaNs keep their payload.
        0x1f => sign | 0x7f80_0000 | (mantissa << 13),
        // Rebias 15 → 127.
        _ => sign | ((exponent + 112) << 23) | (mantissa << 13),
    };
    f32::from_bits(bits)
}

/// RGBA16F → f32 (the normal images).
pub fn halves_to_rgba(bytes: &[u8]) -> Vec<[f32; 4]> {
    let half = |b: [u8; 2]| half_to_f32(u16::from_le_bytes(b));
    bytes.chunks_exact(8).map(|c| std::array::from_fn(|i| half([c[2 * i], c[2 * i + 1]]))).collect()
}

/// RGBA16F → RGB f32 (the anisotropic pyramid's levels).
pub fn halves_to_rgb(bytes: &[u8]) -> Vec<[f32; 3]> {
    halves_to_rgba(bytes).into_iter().map(|p| [p[0], p[1], p[2]]).collect()
}

#[cfg(all(test, feature = "loaders"))]
mod tests {
    /// Every one of the 65 536 halves converts as the exr crate's f16 does
    /// (bit for bit; NaNs as NaNs).
    #[test]
    fn every_half_converts_exactly() {
        for h in 0..=u16::MAX {
            let ours = super::half_to_f32(h);
            let theirs = exr::prelude::f16::from_bits(h).to_f32();
            if theirs.is_nan() {
                assert!(ours.is_nan(), "{h:#06x}: {ours}");
            } else {
                assert_eq!(ours.to_bits(), theirs.to_bits(), "{h:#06x}: {ours} vs {theirs}");
            }
        }
    }
}
