//! Frames for a window (`dirocc view`): the display image the tonemap
//! writes is blitted into a swapchain image the caller acquired, in the same
//! graph as the rest of the frame (so the blit is timed like every pass),
//! and the submission waits for the acquire and signals what the present
//! waits for.

use super::Renderer;
use crate::error::Result;
use crate::gpu::{vk, Buffer, Image};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, ResourceKey};

/// An externally owned image the frame ends in, and the semaphores around it.
pub struct PresentTarget<'a> {
    /// The swapchain image: imported as UNDEFINED (its old contents are not
    /// needed), handed back in PRESENT_SRC_KHR. Its size must be the frame's.
    pub image: &'a Image,
    /// Signalled by the acquire; the frame's first touch of `image` waits on it.
    pub acquired: vk::Semaphore,
    /// Signalled when the frame is done; the present waits on it.
    pub rendered: vk::Semaphore,
    /// Copies the image as presented into this host buffer (tightly packed,
    /// the image's own format): the viewer's screenshot.
    pub readback: Option<&'a Buffer>,
}

/// Where the frame first touches the target: the blit (a transfer). The
/// acquire's wait covers only these stages, so the G-buffer and occlusion
/// passes run before the image is acquired.
pub(super) const FIRST_USE: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::ALL_TRANSFER;

/// Adds the blit of `display` into the target, its optional readback and the
/// hand-back to the presentation engine.
pub(super) fn add<'a>(
    g: &mut FrameGraph<'a>,
    states: &crate::graph::ResourceStates,
    display: ImageId,
    target: &PresentTarget<'a>,
) {
    let swap = g.import_image("swapchain image", target.image, ImportState::External(vk::ImageLayout::UNDEFINED));
    g.pass(PassKey::PresentBlit, Queue::Transfer)
        .read(display, Access::TransferRead)
        .write(swap, Access::TransferWrite)
        .record(move |cx| {
            let (src, dst) = (cx.image(display), cx.image(swap));
            cx.rec.blit_image(src, dst);
            Ok(())
        });
    if let Some(buffer) = target.readback {
        let key = ResourceKey::PresentReadback;
        let b = g.import_buffer(key.name(), buffer, states.import(key));
        g.readback(b);
        g.pass(PassKey::PresentReadback, Queue::Transfer)
            .read(swap, Access::TransferRead)
            .write(b, Access::TransferWrite)
            .record(move |cx| {
                cx.rec.copy_image_to_buffer(cx.image(swap), 0, cx.buffer(b));
                Ok(())
            });
    }
    g.hand_back(&[(swap, vk::ImageLayout::PRESENT_SRC_KHR)]);
}

impl Renderer {
    /// Waits until the frame slot the next frame records into is free and
    /// returns it: a presenting host acquires with that slot's semaphore,
    /// whose previous wait has then completed.
    pub fn wait_next_slot(&mut self) -> Result<usize> {
        let slot = super::slot_of(self.core.next_index());
        self.slots[slot].wait()?;
        Ok(slot)
    }
}
