//! A window's swapchain (`dirocc view`): the surface, the swapchain and its
//! images, and the semaphores that order acquire → frame → present.
//!
//! Semaphores: one "acquired" semaphore per frame slot, reused once that
//! slot's fence was waited (the submission that waited on it has run), and
//! one "rendered" semaphore per swapchain image, reused only when that image
//! is acquired again (its previous present has then waited on it). A
//! per-slot "rendered" semaphore could still be pending in a present the
//! engine has not processed: validation reports that reuse.
//!
//! Sizes: a zero-sized surface (a minimized window) gets no swapchain;
//! `recreate` returns false and the caller pauses until the next resize.

use super::context::{Context, Gpu};
use super::resources::{Image, ImageDesc};
use crate::error::{Error, Result, VkContext};
use ash::vk;

/// Formats whose texels are stored as written: the display image already
/// holds sRGB-encoded bytes, which an `_SRGB` format would encode again.
const FORMATS: [vk::Format; 2] = [vk::Format::B8G8R8A8_UNORM, vk::Format::R8G8B8A8_UNORM];

/// What `Swapchain::acquire` found.
pub enum Acquired {
    /// Image `index` is ours once `Swapchain::acquired(slot)` signals; a
    /// suboptimal swapchain still presents, then is made anew.
    Image { index: u32, suboptimal: bool },
    /// The swapchain no longer matches the surface: make it anew, nothing
    /// was acquired (no semaphore will signal).
    OutOfDate,
}

pub struct Swapchain {
    ctx: Gpu,
    surface_fn: ash::khr::surface::Instance,
    swapchain_fn: ash::khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    raw: vk::SwapchainKHR,
    /// The swapchain's images as the frame graph imports them (the
    /// presentation engine owns their memory). They have no view: their
    /// usage is transfer only (blitted into, copied from), which no view
    /// may be made for.
    images: Vec<Image>,
    rendered: Vec<vk::Semaphore>,
    acquired: Vec<vk::Semaphore>,
    pub format: vk::Format,
    pub extent: [u32; 2],
    /// TRANSFER_SRC is supported: the presented image can be copied back.
    pub readable: bool,
}

impl Swapchain {
    /// Takes ownership of `surface` (made by `Context::for_window` on `ctx`),
    /// with `slots` frames in flight. No swapchain exists until `recreate`.
    pub fn new(ctx: &Gpu, surface: vk::SurfaceKHR, slots: usize) -> Result<Swapchain> {
        let surface_fn = ash::khr::surface::Instance::new(&ctx.entry, &ctx.instance);
        let swapchain_fn = ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        let mut s = Swapchain {
            ctx: ctx.clone(),
            surface_fn,
            swapchain_fn,
            surface,
            raw: vk::SwapchainKHR::null(),
            images: Vec::new(),
            rendered: Vec::new(),
            acquired: Vec::new(),
            format: vk::Format::UNDEFINED,
            extent: [0, 0],
            readable: false,
        };
        for i in 0..slots {
            let sem = semaphore(ctx, &format!("swapchain acquired (slot {i})"))?;
            s.acquired.push(sem);
        }
        Ok(s)
    }

    /// Whether a swapchain exists (false while the surface has zero size).
    pub fn ready(&self) -> bool {
        self.raw != vk::SwapchainKHR::null()
    }

    /// (Re)makes the swapchain for the surface's current size (`window` is
    /// the window's own size, used where the surface leaves it to us).
    /// Waits for the device first: the old images may still be in use.
    /// Returns false, with no swapchain, when that size is zero.
    pub fn recreate(&mut self, window: [u32; 2]) -> Result<bool> {
        self.ctx.wait_idle()?;
        let pd = self.ctx.physical;
        // SAFETY: the surface belongs to this instance; pd is the context's device.
        let caps = unsafe { self.surface_fn.get_physical_device_surface_capabilities(pd, self.surface) }
            .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        let extent = surface_extent(&caps, window);
        if extent[0] == 0 || extent[1] == 0 {
            self.destroy_swapchain();
            return Ok(false);
        }
        let format = self.choose_format(pd)?;
        let mode = self.choose_present_mode(pd)?;
        let (usage, readable) = self.image_usage(&caps)?;
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let old = self.raw;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(vk::Extent2D { width: extent[0], height: extent[1] })
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(composite_alpha(caps.supported_composite_alpha))
            .present_mode(mode)
            .clipped(true)
            .old_swapchain(old);
        // SAFETY: the surface supports presentation from the context's queue
        // family (checked when the context was made); values come from its caps.
        let raw = unsafe { self.swapchain_fn.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        self.destroy_swapchain();
        self.raw = raw;
        self.ctx.name(raw, "swapchain");
        let images = self.adopt_images(ImageDesc::d2(format.format, extent[0], extent[1], usage))?;
        self.format = format.format;
        self.extent = extent;
        self.readable = readable;
        log::info!("swapchain {}x{} {:?} {:?}, {} images", extent[0], extent[1], format.format, mode, images);
        Ok(true)
    }

    /// The first of `FORMATS` the surface offers as sRGB-nonlinear; the
    /// device must blit into it (the frame is blitted in).
    fn choose_format(&self, pd: vk::PhysicalDevice) -> Result<vk::SurfaceFormatKHR> {
        // SAFETY: the surface belongs to this instance; pd is the context's device.
        let formats = unsafe { self.surface_fn.get_physical_device_surface_formats(pd, self.surface) }
            .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        let chosen = FORMATS.iter().find_map(|want| {
            formats.iter().find(|f| f.format == *want && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
        });
        let Some(format) = chosen.copied() else {
            return Err(Error::MissingFeature {
                device: self.ctx.info.name.clone(),
                what: format!(
                    "a B8G8R8A8_UNORM or R8G8B8A8_UNORM sRGB-nonlinear surface format (it offers {formats:?})"
                ),
            });
        };
        // SAFETY: plain query on the context's physical device.
        let features = unsafe { self.ctx.instance.get_physical_device_format_properties(pd, format.format) };
        if !features.optimal_tiling_features.contains(vk::FormatFeatureFlags::BLIT_DST) {
            return Err(Error::MissingFeature {
                device: self.ctx.info.name.clone(),
                what: format!("blits into {:?} (the swapchain's format)", format.format),
            });
        }
        Ok(format)
    }

    /// Mailbox where the surface has it: never blocks the loop on the
    /// display's refresh (the timings are the GPU's own), never tears; FIFO
    /// is always there.
    fn choose_present_mode(&self, pd: vk::PhysicalDevice) -> Result<vk::PresentModeKHR> {
        // SAFETY: the surface belongs to this instance; pd is the context's device.
        let modes = unsafe { self.surface_fn.get_physical_device_surface_present_modes(pd, self.surface) }
            .vk("vkGetPhysicalDeviceSurfacePresentModesKHR")?;
        Ok(if modes.contains(&vk::PresentModeKHR::MAILBOX) {
            vk::PresentModeKHR::MAILBOX
        } else {
            vk::PresentModeKHR::FIFO
        })
    }

    /// The images' usage, and whether it includes TRANSFER_SRC (the
    /// presented image can be copied back); TRANSFER_DST is required.
    fn image_usage(&self, caps: &vk::SurfaceCapabilitiesKHR) -> Result<(vk::ImageUsageFlags, bool)> {
        let wanted = vk::ImageUsageFlags::TRANSFER_DST;
        if !caps.supported_usage_flags.contains(wanted) {
            return Err(Error::MissingFeature {
                device: self.ctx.info.name.clone(),
                what: "swapchain images with TRANSFER_DST usage (the frame is blitted into them)".into(),
            });
        }
        let readable = caps.supported_usage_flags.contains(vk::ImageUsageFlags::TRANSFER_SRC);
        let usage = if readable { wanted | vk::ImageUsageFlags::TRANSFER_SRC } else { wanted };
        Ok((usage, readable))
    }

    /// Wraps the new swapchain's images, each with its "rendered"
    /// semaphore; returns how many there are.
    fn adopt_images(&mut self, desc: ImageDesc) -> Result<usize> {
        // SAFETY: the swapchain was just made on this device.
        let raws = unsafe { self.swapchain_fn.get_swapchain_images(self.raw) }.vk("vkGetSwapchainImagesKHR")?;
        for (i, &image) in raws.iter().enumerate() {
            let name = format!("swapchain image {i}");
            self.ctx.name(image, &name);
            self.images.push(Image::external(&self.ctx, &name, desc, image, vk::ImageView::null()));
            self.rendered.push(semaphore(&self.ctx, &format!("swapchain rendered (image {i})"))?);
        }
        Ok(raws.len())
    }

    /// Acquires the next image; `acquired(slot)` signals when it is ours.
    /// The caller has waited for `slot`'s previous frame (its fence).
    pub fn acquire(&mut self, slot: usize) -> Result<Acquired> {
        let sem = self.acquired[slot];
        // SAFETY: the swapchain exists (`ready`); the semaphore is unsignalled
        // with no pending wait: the frame that waited on it has completed.
        match unsafe { self.swapchain_fn.acquire_next_image(self.raw, u64::MAX, sem, vk::Fence::null()) } {
            Ok((index, suboptimal)) => Ok(Acquired::Image { index, suboptimal }),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquired::OutOfDate),
            Err(e) => Err(Error::Vk { call: "vkAcquireNextImageKHR", result: e }),
        }
    }

    /// Presents image `index` once `rendered(index)` signals. Returns whether
    /// the swapchain should be made anew (out of date or suboptimal).
    pub fn present(&mut self, index: u32) -> Result<bool> {
        let waits = [self.rendered[index as usize]];
        let chains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default().wait_semaphores(&waits).swapchains(&chains).image_indices(&indices);
        // SAFETY: the image was acquired and a submission signalling `waits`
        // (and handing the image over in PRESENT_SRC_KHR) was made.
        match unsafe { self.swapchain_fn.queue_present(self.ctx.queue, &info) } {
            Ok(suboptimal) => Ok(suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(true),
            Err(e) => Err(Error::Vk { call: "vkQueuePresentKHR", result: e }),
        }
    }

    pub fn image(&self, index: u32) -> &Image {
        &self.images[index as usize]
    }

    /// Signalled when image `index` of this frame slot's acquire is ours.
    pub fn acquired(&self, slot: usize) -> vk::Semaphore {
        self.acquired[slot]
    }

    /// Signalled by the frame that fills image `index`; present waits on it.
    pub fn rendered(&self, index: u32) -> vk::Semaphore {
        self.rendered[index as usize]
    }

    fn destroy_swapchain(&mut self) {
        // SAFETY: callers waited for the device (`recreate`, `drop`), so no
        // submission or present still uses the images or semaphores.
        unsafe {
            for s in self.rendered.drain(..) {
                self.ctx.device.destroy_semaphore(s, None);
            }
            self.images.clear();
            if self.raw != vk::SwapchainKHR::null() {
                self.swapchain_fn.destroy_swapchain(self.raw, None);
            }
        }
        self.raw = vk::SwapchainKHR::null();
        self.extent = [0, 0];
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        let _ = self.ctx.wait_idle();
        self.destroy_swapchain();
        // SAFETY: the device is idle; the surface was made for this instance
        // and outlives every swapchain made on it (destroyed just above).
        unsafe {
            for s in self.acquired.drain(..) {
                self.ctx.device.destroy_semaphore(s, None);
            }
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}

/// The surface's size where it has one, else `window` within its limits.
fn surface_extent(caps: &vk::SurfaceCapabilitiesKHR, window: [u32; 2]) -> [u32; 2] {
    if caps.current_extent.width == u32::MAX {
        [
            window[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
            window[1].clamp(caps.min_image_extent.height, caps.max_image_extent.height),
        ]
    } else {
        [caps.current_extent.width, caps.current_extent.height]
    }
}

fn semaphore(ctx: &Context, name: &str) -> Result<vk::Semaphore> {
    // SAFETY: valid device and create info.
    let s =
        unsafe { ctx.device.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }.vk("vkCreateSemaphore")?;
    ctx.name(s, name);
    Ok(s)
}

/// Opaque where offered: the display image's alpha marks geometry, it is
/// not a coverage for the compositor.
fn composite_alpha(supported: vk::CompositeAlphaFlagsKHR) -> vk::CompositeAlphaFlagsKHR {
    use vk::CompositeAlphaFlagsKHR as A;
    [A::OPAQUE, A::INHERIT, A::PRE_MULTIPLIED, A::POST_MULTIPLIED]
        .into_iter()
        .find(|f| supported.contains(*f))
        .unwrap_or(A::OPAQUE)
}
