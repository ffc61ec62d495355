//! Replays a compiled graph into a frame slot's command buffer: transients,
//! barriers, labels, timestamps, then each step's recording.

use super::compile::{Barrier, Culled};
use super::desc::{ResourceId, ResourceKind, SubState};
use super::{Bound, FrameGraph};
use crate::error::{Error, Result};
use crate::gpu::{vk, Buffer, DescriptorArena, FrameSlot, Gpu, Image, ImageDesc, Recorder, TimestampPool};
use std::collections::HashMap;
use std::time::Instant;

/// Transient images of one frame slot, kept while their description stays the same.
#[derive(Default)]
pub struct TransientPool {
    images: Vec<(String, ImageDesc, Image)>,
}

impl TransientPool {
    fn ensure(&mut self, gpu: &Gpu, name: &str, desc: ImageDesc) -> Result<()> {
        if let Some(i) = self.images.iter().position(|(n, _, _)| n == name) {
            if self.images[i].1 == desc {
                return Ok(());
            }
            self.images.swap_remove(i);
        }
        let image = Image::new(gpu, name, desc)?;
        self.images.push((name.into(), desc, image));
        Ok(())
    }

    fn get(&self, name: &str) -> Option<&Image> {
        self.images.iter().find(|(n, _, _)| n == name).map(|(_, _, i)| i)
    }
}

/// Everything one frame in flight owns.
pub struct FrameResources {
    pub slot: FrameSlot,
    pub arena: DescriptorArena,
    pub timestamps: TimestampPool,
    pub transients: TransientPool,
    /// What the last submission of this slot recorded, to read its timings.
    pub pending: Option<ExecutedFrame>,
}

impl FrameResources {
    pub fn new(gpu: &Gpu, index: usize, max_passes: u32) -> Result<Self> {
        Ok(FrameResources {
            slot: FrameSlot::new(gpu, index)?,
            arena: DescriptorArena::new(gpu)?,
            timestamps: TimestampPool::new(gpu, 2 * max_passes)?,
            transients: TransientPool::default(),
            pending: None,
        })
    }

    /// Waits for the slot, returns the timings of what it ran last, and
    /// readies it for recording.
    pub fn begin(&mut self) -> Result<Option<(ExecutedFrame, Vec<f64>)>> {
        let done = self.collect()?;
        self.arena.reset()?;
        self.slot.begin()?;
        Ok(done)
    }

    /// Waits for the slot and returns the timings of its last submission.
    pub fn collect(&mut self) -> Result<Option<(ExecutedFrame, Vec<f64>)>> {
        self.slot.wait()?;
        Ok(match self.pending.take() {
            Some(frame) => {
                let raw = self.timestamps.read(2 * frame.passes.len() as u32)?;
                let ms = raw.chunks(2).map(|c| self.timestamps.delta_ms(c[0], c[1])).collect();
                let total = match (raw.first(), raw.last()) {
                    (Some(a), Some(b)) => self.timestamps.delta_ms(*a, *b),
                    _ => 0.0,
                };
                Some((ExecutedFrame { gpu_total_ms: total, ..frame }, ms))
            }
            None => None,
        })
    }
}

/// The part of a recorded frame its timings are read against.
#[derive(Clone, Debug)]
pub struct ExecutedFrame {
    pub index: u64,
    pub passes: Vec<String>,
    pub culled: Vec<Culled>,
    pub cpu_record_ms: f64,
    pub gpu_total_ms: f64,
}

/// States of imported resources carried from frame to frame, by name.
#[derive(Default, Clone, Debug)]
pub struct ResourceStates(pub HashMap<String, Vec<SubState>>);

impl ResourceStates {
    pub fn import(&self, name: &str) -> super::ImportState {
        match self.0.get(name) {
            Some(s) => super::ImportState::Tracked(s.clone()),
            None => super::ImportState::Undefined,
        }
    }
    /// Drops what is known of a resource (its buffer or image was replaced).
    pub fn forget(&mut self, name: &str) {
        self.0.remove(name);
    }
    /// Takes over the states a submitted frame left its imports in.
    pub fn commit(&mut self, other: ResourceStates) {
        self.0.extend(other.0);
    }
}

/// What a step's recording sees: the command recorder and the graph's resources.
pub struct PassContext<'r> {
    pub rec: Recorder<'r>,
    images: &'r [Option<&'r Image>],
    buffers: &'r [Option<&'r Buffer>],
}

impl<'r> PassContext<'r> {
    /// The references outlive the context borrow, so a pass can hold them
    /// while recording through `rec`.
    pub fn image(&self, id: ResourceId) -> &'r Image {
        self.images[id.0].expect("resource declared as an image")
    }
    pub fn buffer(&self, id: ResourceId) -> &'r Buffer {
        self.buffers[id.0].expect("resource declared as a buffer")
    }
}

impl FrameGraph<'_> {
    /// Records the frame into `frame.slot.cmd` (which `FrameResources::begin`
    /// readied). Returns what ran and the states the imports are left in;
    /// the caller commits both only once the submission succeeded.
    pub fn execute(
        mut self,
        gpu: &Gpu,
        frame: &mut FrameResources,
        index: u64,
    ) -> Result<(ExecutedFrame, ResourceStates)> {
        let t0 = Instant::now();
        let compiled = self.compile()?;
        let needed = 2 * compiled.passes.len() as u32;
        if needed > frame.timestamps.capacity() {
            return Err(Error::Invalid(format!("{} passes exceed the timestamp pool", compiled.passes.len())));
        }
        let mut usage = vec![vk::ImageUsageFlags::empty(); self.desc.resources.len()];
        for cp in &compiled.passes {
            for u in self.desc.passes[cp.index].steps.iter().flat_map(|s| &s.uses) {
                usage[u.resource.0] |= u.access.image_usage();
            }
        }
        for (id, r) in self.desc.resources.iter().enumerate() {
            if let (Bound::Transient, ResourceKind::Image { format, extent, mip_levels }) = (&self.bound[id], &r.kind) {
                if !usage[id].is_empty() {
                    // Always copyable: a readback on some frames must not
                    // change the image's description and force a new one.
                    usage[id] |= vk::ImageUsageFlags::TRANSFER_SRC;
                    let desc =
                        ImageDesc { format: *format, extent: *extent, mip_levels: *mip_levels, usage: usage[id] };
                    frame.transients.ensure(gpu, &r.name, desc)?;
                }
            }
        }
        let FrameResources { slot, arena, timestamps, transients, .. } = frame;
        let images: Vec<Option<&Image>> = self
            .bound
            .iter()
            .zip(&self.desc.resources)
            .map(|(b, r)| match b {
                Bound::Image(i) => Some(*i),
                Bound::Transient => transients.get(&r.name),
                Bound::Buffer(_) => None,
            })
            .collect();
        let buffers: Vec<Option<&Buffer>> =
            self.bound.iter().map(|b| if let Bound::Buffer(x) = b { Some(*x) } else { None }).collect();
        let cmd = slot.cmd;
        let to_vk = |b: &Barrier| barrier_to_vk(b, &images, &buffers);

        timestamps.reset(cmd);
        for (k, cp) in compiled.passes.iter().enumerate() {
            let name = &self.desc.passes[cp.index].name;
            gpu.begin_label(cmd, name);
            timestamps.write(cmd, 2 * k as u32);
            for (s, barriers) in cp.step_barriers.iter().enumerate() {
                record_barriers(gpu, cmd, barriers.iter().map(to_vk));
                if let Some(f) = self.records[cp.index][s].take() {
                    let mut cx =
                        PassContext { rec: Recorder::new(gpu, cmd, arena), images: &images, buffers: &buffers };
                    f(&mut cx).map_err(|e| Error::Invalid(format!("pass {name}: {e}")))?;
                }
            }
            timestamps.write(cmd, 2 * k as u32 + 1);
            gpu.end_label(cmd);
        }
        record_barriers(gpu, cmd, compiled.final_barriers.iter().map(to_vk));

        let mut states = ResourceStates::default();
        for (id, r) in self.desc.resources.iter().enumerate() {
            if r.imported {
                states.0.insert(r.name.clone(), compiled.final_states[id].clone());
            }
        }
        let mut culled = std::mem::take(&mut self.skipped);
        culled.extend(compiled.culled.iter().cloned());
        let executed = ExecutedFrame {
            index,
            passes: compiled.passes.iter().map(|p| self.desc.passes[p.index].name.clone()).collect(),
            culled,
            cpu_record_ms: t0.elapsed().as_secs_f64() * 1e3,
            gpu_total_ms: 0.0,
        };
        Ok((executed, states))
    }
}

impl FrameGraph<'_> {
    /// Runs this graph as a frame of its own (no frames in flight) and
    /// waits: the path of commands and tests that prefilter, voxelize or
    /// probe outside the renderer. Returns what ran and its pass times.
    pub fn run_once(self, gpu: &Gpu) -> Result<(ExecutedFrame, Vec<f64>)> {
        let mut frame = FrameResources::new(gpu, 0, 16)?;
        frame.begin()?;
        let (executed, _) = self.execute(gpu, &mut frame, 0)?;
        frame.slot.submit()?;
        frame.pending = Some(executed);
        frame.collect()?.ok_or_else(|| Error::Invalid("the frame just submitted left no timings".into()))
    }
}

enum VkBarrier<'a> {
    Image(vk::ImageMemoryBarrier2<'a>),
    Buffer(vk::BufferMemoryBarrier2<'a>),
}

fn barrier_to_vk<'a>(b: &Barrier, images: &[Option<&Image>], buffers: &[Option<&Buffer>]) -> VkBarrier<'a> {
    if let Some(img) = images[b.resource.0] {
        VkBarrier::Image(
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(b.src_stages)
                .src_access_mask(b.src_access)
                .dst_stage_mask(b.dst_stages)
                .dst_access_mask(b.dst_access)
                .old_layout(b.old_layout)
                .new_layout(b.new_layout)
                .image(img.raw)
                .subresource_range(vk::ImageSubresourceRange {
                    aspect_mask: img.desc.aspect(),
                    base_mip_level: b.mips.start,
                    level_count: b.mips.end - b.mips.start,
                    base_array_layer: 0,
                    layer_count: 1,
                }),
        )
    } else {
        let buf = buffers[b.resource.0].expect("barrier on a declared resource");
        VkBarrier::Buffer(
            vk::BufferMemoryBarrier2::default()
                .src_stage_mask(b.src_stages)
                .src_access_mask(b.src_access)
                .dst_stage_mask(b.dst_stages)
                .dst_access_mask(b.dst_access)
                .buffer(buf.raw)
                .offset(0)
                .size(vk::WHOLE_SIZE),
        )
    }
}

fn record_barriers<'a>(gpu: &Gpu, cmd: vk::CommandBuffer, barriers: impl Iterator<Item = VkBarrier<'a>>) {
    let (mut imgs, mut bufs) = (Vec::new(), Vec::new());
    for b in barriers {
        match b {
            VkBarrier::Image(i) => imgs.push(i),
            VkBarrier::Buffer(b) => bufs.push(b),
        }
    }
    gpu.pipeline_barrier(cmd, &imgs, &bufs, &[]);
}
