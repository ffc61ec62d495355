//! Command submission: one-shot uploads and the per-frame command buffers
//! with their fences.

use super::context::{Context, Gpu};
use super::resources::{Buffer, Image};
use crate::error::{Result, VkContext};
use ash::vk;

impl Context {
    /// Records `f` into a fresh command buffer, submits it and waits. For
    /// uploads at load time, never inside a frame.
    pub fn one_shot(&self, f: impl FnOnce(vk::CommandBuffer)) -> Result<()> {
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool belongs to this device and is only used from this thread.
        let cmd = unsafe { self.device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        let fence = unsafe { self.device.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
        let result = (|| {
            unsafe { self.device.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
            f(cmd);
            unsafe { self.device.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
            let cmds = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            // SAFETY: `cmd` is fully recorded; the fence is unsignalled.
            unsafe { self.device.queue_submit(self.queue, &[submit], fence) }.vk("vkQueueSubmit")?;
            unsafe { self.device.wait_for_fences(&[fence], true, u64::MAX) }.vk("vkWaitForFences")
        })();
        // SAFETY: the submission finished (or never started) before we free.
        unsafe {
            self.device.destroy_fence(fence, None);
            self.device.free_command_buffers(self.command_pool, &[cmd]);
        }
        result
    }

    pub fn pipeline_barrier(
        &self,
        cmd: vk::CommandBuffer,
        images: &[vk::ImageMemoryBarrier2],
        buffers: &[vk::BufferMemoryBarrier2],
        memory: &[vk::MemoryBarrier2],
    ) {
        if images.is_empty() && buffers.is_empty() && memory.is_empty() {
            return;
        }
        let dep = vk::DependencyInfo::default()
            .image_memory_barriers(images)
            .buffer_memory_barriers(buffers)
            .memory_barriers(memory);
        // SAFETY: `cmd` is recording; the barriers name live resources.
        unsafe { self.device.cmd_pipeline_barrier2(cmd, &dep) };
    }
}

/// Uploads tightly packed texels into mip 0 of `image` and leaves it in
/// `READ_ONLY_OPTIMAL`, visible to every later shader read. The frame graph
/// imports such images as "ready to sample".
pub fn upload_image(ctx: &Gpu, image: &Image, data: &[u8]) -> Result<()> {
    let staging = Buffer::with_data(ctx, &format!("{} staging", image.name), data, vk::BufferUsageFlags::TRANSFER_SRC)?;
    let range = image.full_range();
    let e = image.desc.extent;
    ctx.one_shot(|cmd| {
        let to_dst = vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::NONE)
            .dst_stage_mask(vk::PipelineStageFlags2::COPY)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .image(image.raw)
            .subresource_range(range);
        ctx.pipeline_barrier(cmd, &[to_dst], &[], &[]);
        let region = vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: range.aspect_mask,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D { width: e[0], height: e[1], depth: e[2] });
        // SAFETY: staging holds exactly the texels of mip 0 (checked by callers' sizes).
        unsafe {
            ctx.device.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        let to_read = vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COPY)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .dst_access_mask(vk::AccessFlags2::SHADER_SAMPLED_READ | vk::AccessFlags2::SHADER_STORAGE_READ)
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(vk::ImageLayout::READ_ONLY_OPTIMAL)
            .image(image.raw)
            .subresource_range(range);
        ctx.pipeline_barrier(cmd, &[to_read], &[], &[]);
    })
}

/// A device-local buffer filled through a staging copy and made visible to
/// every later read (vertex, index, uniform, storage).
pub fn upload_buffer(ctx: &Gpu, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
    let buffer = Buffer::new(
        ctx,
        name,
        data.len() as u64,
        usage | vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuOnly,
    )?;
    let staging = Buffer::with_data(ctx, &format!("{name} staging"), data, vk::BufferUsageFlags::TRANSFER_SRC)?;
    ctx.one_shot(|cmd| {
        let region = vk::BufferCopy { src_offset: 0, dst_offset: 0, size: data.len().max(4) as u64 };
        // SAFETY: both buffers are at least `size` bytes.
        unsafe { ctx.device.cmd_copy_buffer(cmd, staging.raw, buffer.raw, &[region]) };
        let visible = vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COPY)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .dst_access_mask(vk::AccessFlags2::MEMORY_READ);
        ctx.pipeline_barrier(cmd, &[], &[], &[visible]);
    })?;
    Ok(buffer)
}

/// The bytes of a device-local buffer (made with TRANSFER_SRC), copied back
/// after every earlier submission's writes to it (tests, exports).
pub fn download_buffer(ctx: &Gpu, buffer: &Buffer) -> Result<Vec<u8>> {
    let staging = Buffer::new(
        ctx,
        &format!("{} download", buffer.name),
        buffer.size,
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuToCpu,
    )?;
    ctx.one_shot(|cmd| {
        let before = vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .src_access_mask(vk::AccessFlags2::MEMORY_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::COPY)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_READ);
        ctx.pipeline_barrier(cmd, &[], &[], &[before]);
        let region = vk::BufferCopy { src_offset: 0, dst_offset: 0, size: buffer.size };
        // SAFETY: the staging buffer has the source's size.
        unsafe { ctx.device.cmd_copy_buffer(cmd, buffer.raw, staging.raw, &[region]) };
        let to_host = vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COPY)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ);
        ctx.pipeline_barrier(cmd, &[], &[], &[to_host]);
    })?;
    Ok(staging.read()?.to_vec())
}

/// One frame-in-flight slot: a command buffer, the fence that says it is
/// done, and whether it was ever submitted.
pub struct FrameSlot {
    ctx: Gpu,
    pool: vk::CommandPool,
    pub cmd: vk::CommandBuffer,
    pub fence: vk::Fence,
    pub submitted: bool,
    /// CLOCK_MONOTONIC (ns) around the last wait on a submission: when the
    /// CPU began waiting and when it saw the fence signalled (the trace's
    /// "fence wait" span; the GPU's work lies before its end).
    pub last_wait_ns: Option<(u64, u64)>,
}

impl FrameSlot {
    pub fn new(ctx: &Gpu, index: usize) -> Result<FrameSlot> {
        let info = vk::CommandPoolCreateInfo::default().queue_family_index(ctx.queue_family);
        // SAFETY: valid device; each slot has its own pool so resetting one never touches another.
        let pool = unsafe { ctx.device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        let alloc = vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1);
        let cmd = unsafe { ctx.device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        let fence = unsafe { ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
        ctx.name(cmd, &format!("frame slot {index}"));
        ctx.name(pool, &format!("frame slot {index} commands"));
        ctx.name(fence, &format!("frame slot {index} done"));
        Ok(FrameSlot { ctx: ctx.clone(), pool, cmd, fence, submitted: false, last_wait_ns: None })
    }

    /// Waits for this slot's previous submission; after this its command
    /// buffer, queries and per-slot resources may be reused.
    pub fn wait(&mut self) -> Result<()> {
        if self.submitted {
            let begin = super::clock::monotonic_ns();
            // SAFETY: the fence was submitted with this slot's last batch.
            unsafe {
                self.ctx.device.wait_for_fences(&[self.fence], true, u64::MAX).vk("vkWaitForFences")?;
                self.ctx.device.reset_fences(&[self.fence]).vk("vkResetFences")?;
            }
            self.submitted = false;
            self.last_wait_ns = Some((begin, super::clock::monotonic_ns()));
        }
        Ok(())
    }

    pub fn begin(&mut self) -> Result<()> {
        self.wait()?;
        // SAFETY: the slot's previous work completed (waited above).
        unsafe {
            self.ctx
                .device
                .reset_command_pool(self.pool, vk::CommandPoolResetFlags::empty())
                .vk("vkResetCommandPool")?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            self.ctx.device.begin_command_buffer(self.cmd, &begin).vk("vkBeginCommandBuffer")
        }
    }

    pub fn submit(&mut self) -> Result<()> {
        // SAFETY: recording began in `begin`; the fence is unsignalled (reset in `wait`).
        unsafe {
            self.ctx.device.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            let cmds = [self.cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&cmds);
            self.ctx.device.queue_submit(self.ctx.queue, &[submit], self.fence).vk("vkQueueSubmit")?;
        }
        self.submitted = true;
        Ok(())
    }

    /// `submit` for a frame that presents: its commands wait for each
    /// `(semaphore, stages)` (the swapchain image's acquire, at the stages
    /// that first touch the image) and signal `signal` when all are done
    /// (what the present waits for).
    pub fn submit_with(
        &mut self,
        waits: &[(vk::Semaphore, vk::PipelineStageFlags2)],
        signal: &[vk::Semaphore],
    ) -> Result<()> {
        let waits: Vec<_> = waits
            .iter()
            .map(|&(s, stages)| vk::SemaphoreSubmitInfo::default().semaphore(s).stage_mask(stages))
            .collect();
        let signals: Vec<_> = signal
            .iter()
            .map(|&s| vk::SemaphoreSubmitInfo::default().semaphore(s).stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS))
            .collect();
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmd)];
        let submit = vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals);
        // SAFETY: as in `submit`; the semaphores are the caller's, a wait one
        // with a signal pending (an acquire) and a signal one with no wait
        // pending (synchronization2 is enabled on every dirocc device).
        unsafe {
            self.ctx.device.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            self.ctx.device.queue_submit2(self.ctx.queue, &[submit], self.fence).vk("vkQueueSubmit2")?;
        }
        self.submitted = true;
        Ok(())
    }
}

impl Drop for FrameSlot {
    fn drop(&mut self) {
        let _ = self.wait();
        // SAFETY: the slot's work has completed.
        unsafe {
            self.ctx.device.destroy_fence(self.fence, None);
            self.ctx.device.destroy_command_pool(self.pool, None);
        }
    }
}
