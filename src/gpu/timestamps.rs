//! Timestamp queries. One pool per frame slot, read back only once the
//! frame that wrote them has completed, so reading never stalls the GPU
//! and never waits on the CPU.
//!
//! Whether it has completed is told by a marker, not by the queries: until
//! a frame's reset of the pool executes, the pool still holds the slot's
//! previous frame's stamps, available, and a poll would read those as this
//! frame's. The frame writes its index into a host-visible marker after
//! everything else it recorded, so a marker equal to the frame's index
//! means its reset and its stamps came before.

use super::context::Gpu;
use super::resources::Buffer;
use crate::error::{Result, VkContext};
use ash::vk;
use gpu_allocator::MemoryLocation;

pub struct TimestampPool {
    ctx: Gpu,
    pool: vk::QueryPool,
    capacity: u32,
    /// The index of the last frame of this pool that completed (u64, host-visible).
    done: Buffer,
}

/// The marker's value before any frame completed.
const NO_FRAME: u64 = u64::MAX;

impl TimestampPool {
    pub fn new(ctx: &Gpu, capacity: u32) -> Result<TimestampPool> {
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        // SAFETY: valid device and create info.
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        ctx.name(pool, "timestamps");
        let usage = vk::BufferUsageFlags::TRANSFER_DST;
        let done = Buffer::new(ctx, "frame done marker", 8, usage, MemoryLocation::GpuToCpu);
        let mut done = match done {
            Ok(b) => b,
            Err(e) => {
                // SAFETY: the pool was never used.
                unsafe { ctx.device.destroy_query_pool(pool, None) };
                return Err(e);
            }
        };
        done.write(&NO_FRAME.to_le_bytes())?;
        Ok(TimestampPool { ctx: ctx.clone(), pool, capacity, done })
    }

    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// Must be recorded before the first `write` of a frame, outside rendering.
    pub fn reset(&self, cmd: vk::CommandBuffer) {
        // SAFETY: `cmd` is recording, outside any rendering scope.
        unsafe { self.ctx.device.cmd_reset_query_pool(cmd, self.pool, 0, self.capacity) };
    }

    /// Writes query `index` once every earlier command has finished: with
    /// passes separated by barriers, consecutive stamps bracket a pass.
    pub fn write(&self, cmd: vk::CommandBuffer, index: u32) {
        debug_assert!(index < self.capacity);
        // SAFETY: index < capacity and the query was reset this frame.
        unsafe { self.ctx.device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::ALL_COMMANDS, self.pool, index) };
        // lavapipe reads a stamp's clock at the next flush, and a dispatch
        // does not flush: a stamp followed straight by a dispatch would read
        // the time after it (every step scope but a pass's first read ~0
        // ms). An empty barrier is that flush there; it orders nothing, so
        // other drivers have nothing to wait for.
        let dep = vk::DependencyInfo::default();
        // SAFETY: `cmd` is recording, outside any rendering scope.
        unsafe { self.ctx.device.cmd_pipeline_barrier2(cmd, &dep) };
    }

    /// Records, after every command recorded so far in `cmd`, that frame
    /// `index` completed: its index into the marker, made visible to the host.
    pub fn record_done(&self, cmd: vk::CommandBuffer, index: u64) {
        let before = [vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .src_access_mask(vk::AccessFlags2::MEMORY_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::TRANSFER)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_WRITE)];
        let after = [vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::TRANSFER)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ)];
        // SAFETY: `cmd` is recording, outside any rendering scope; the marker
        // has TRANSFER_DST usage and 8 bytes.
        unsafe {
            self.ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&before));
            self.ctx.device.cmd_update_buffer(cmd, self.done.raw, 0, &index.to_le_bytes());
            self.ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&after));
        }
    }

    /// Raw tick values of queries `0..count` of frame `index`, or None
    /// while that frame has not completed (or was never submitted). Never
    /// waits: a host that dropped a frame without telling the core loses its
    /// timings, it does not hang.
    pub fn try_read(&self, index: u64, count: u32) -> Result<Option<Vec<u64>>> {
        let marker = self.done.read()?;
        let done = u64::from_le_bytes(marker[..8].try_into().expect("8-byte marker"));
        if done != index {
            return Ok(None);
        }
        let mut data = vec![0u64; count as usize];
        if count == 0 {
            return Ok(Some(data));
        }
        // SAFETY: frame `index` completed, so its reset and stamps executed;
        // without the WAIT flag a query not yet available returns NOT_READY.
        let read =
            unsafe { self.ctx.device.get_query_pool_results(self.pool, 0, &mut data, vk::QueryResultFlags::TYPE_64) };
        match read {
            Ok(()) => Ok(Some(data)),
            Err(vk::Result::NOT_READY) => Ok(None),
            Err(e) => Err(e).vk("vkGetQueryPoolResults"),
        }
    }

    /// The device's counter and the CPU clock sampled together, to place
    /// this pool's stamps on the CPU clock (None without the extension).
    pub fn calibrate(&self) -> Option<super::clock::Calibration> {
        self.ctx.calibrate()
    }

    /// Milliseconds between two raw stamps, honouring `timestampValidBits`
    /// (the counter may wrap within its valid bits).
    pub fn delta_ms(&self, begin: u64, end: u64) -> f64 {
        let bits = self.ctx.info.timestamp_valid_bits;
        let mask = if bits >= 64 { u64::MAX } else { (1u64 << bits) - 1 };
        let ticks = end.wrapping_sub(begin) & mask;
        ticks as f64 * self.ctx.info.timestamp_period_ns / 1e6
    }
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        // SAFETY: dropped with its frame slot after the fence was waited.
        unsafe { self.ctx.device.destroy_query_pool(self.pool, None) };
    }
}
