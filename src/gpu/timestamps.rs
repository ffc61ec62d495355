//! Timestamp queries. One pool per frame slot, read back only after the
//! slot's fence, so reading never stalls the GPU.

use super::context::Gpu;
use crate::error::{Result, VkContext};
use ash::vk;

pub struct TimestampPool {
    ctx: Gpu,
    pool: vk::QueryPool,
    capacity: u32,
}

impl TimestampPool {
    pub fn new(ctx: &Gpu, capacity: u32) -> Result<TimestampPool> {
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(capacity);
        // SAFETY: valid device and create info.
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
        ctx.name(pool, "timestamps");
        Ok(TimestampPool { ctx: ctx.clone(), pool, capacity })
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

    /// Raw tick values of queries `0..count`; call after the slot's fence.
    pub fn read(&self, count: u32) -> Result<Vec<u64>> {
        let mut data = vec![0u64; count as usize];
        if count == 0 {
            return Ok(data);
        }
        // SAFETY: the queries were written by a submission whose fence has signalled.
        unsafe {
            self.ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut data,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        Ok(data)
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
