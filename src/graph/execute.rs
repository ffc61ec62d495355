//! Replays a compiled graph into a frame slot's command buffer: transients,
//! barriers, labels, timestamps, then each step's recording.

use super::compile::{Barrier, Compiled, CompiledPass, Culled};
use super::desc::{ResourceKind, StepDecl, SubState};
use super::timing::{FrameClock, FrameTiming, PassTiming, ScopeTiming};
use super::{Bound, BufferId, FrameGraph, ImageId};
use crate::error::{Error, Result};
use crate::gpu::{monotonic_ns, PushBlock};
use crate::gpu::{
    vk, Bind, Buffer, DescriptorArena, DescriptorKind, FrameSlot, Gpu, Image, ImageDesc, Pipeline, Recorder,
    TimestampPool,
};
use std::collections::HashMap;

/// Transient images of one frame slot, kept while their description stays the same.
#[derive(Default)]
pub struct TransientPool {
    images: Vec<(String, ImageDesc, Image)>,
    /// Images made so far (a reallocation counts again).
    allocations: u64,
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
        self.allocations += 1;
        Ok(())
    }

    /// Images this pool has made, counting each reallocation.
    pub fn allocations(&self) -> u64 {
        self.allocations
    }

    fn get(&self, name: &str) -> Option<&Image> {
        self.images.iter().find(|(n, _, _)| n == name).map(|(_, _, i)| i)
    }
}

/// What the graph needs per frame in flight, besides the command buffer
/// (the host's, or a `FrameSlot`'s): descriptors, timestamps, transients.
pub struct FrameResources {
    pub arena: DescriptorArena,
    pub timestamps: TimestampPool,
    pub transients: TransientPool,
    /// What the last submission of this slot recorded, to read its timings.
    pub pending: Option<ExecutedFrame>,
}

impl FrameResources {
    pub fn new(gpu: &Gpu, max_passes: u32) -> Result<Self> {
        Ok(FrameResources {
            arena: DescriptorArena::new(gpu)?,
            timestamps: TimestampPool::new(gpu, 2 * max_passes)?,
            transients: TransientPool::default(),
            pending: None,
        })
    }

    /// The timings of the last frame recorded with these resources, and
    /// readies them for the next. The caller guarantees that frame's
    /// submission completed (its fence was waited for); if its timestamps
    /// are still not there, it was never submitted, and its timings are
    /// dropped rather than waited for.
    pub fn begin(&mut self) -> Result<Option<FrameTiming>> {
        let done = self.collect()?;
        if let Some(lost) = self.pending.take() {
            log::warn!(
                "frame {}: its timestamps were not written when its slot was recorded again (it was not \
                 submitted, or its fence was not waited for); its timings are dropped",
                lost.index
            );
        }
        self.arena.reset()?;
        Ok(done)
    }

    /// The timings of the last frame recorded with these resources, if its
    /// submission completed; None (and the frame kept) while it has not.
    /// Never waits.
    pub fn collect(&mut self) -> Result<Option<FrameTiming>> {
        let Some(frame) = self.pending.as_ref() else { return Ok(None) };
        let Some(raw) = self.timestamps.try_read(frame.index, frame.stamps)? else { return Ok(None) };
        let frame = self.pending.take().expect("pending: read above");
        let first = raw.first().copied().unwrap_or(0);
        let span = |(a, b): (u32, u32)| self.timestamps.delta_ms(raw[a as usize], raw[b as usize]);
        let since_first = |q: u32| self.timestamps.delta_ms(first, raw[q as usize]);
        let passes: Vec<PassTiming> = frame
            .passes
            .iter()
            .map(|p| PassTiming {
                name: p.name.clone(),
                gpu_ms: span(p.queries),
                start_ms: since_first(p.queries.0),
                cpu_record_ns: p.cpu_record_ns,
                scopes: p
                    .scopes
                    .iter()
                    .map(|(name, q)| ScopeTiming { name: name.clone(), gpu_ms: span(*q), start_ms: since_first(q.0) })
                    .collect(),
            })
            .collect();
        let total = match (raw.first(), raw.last()) {
            (Some(a), Some(b)) => self.timestamps.delta_ms(*a, *b),
            _ => 0.0,
        };
        // The frame is complete, so every stamp lies before this moment:
        // its CPU time is the calibration's minus the ticks in between.
        let mut clock = frame.clock;
        if let (Some(c), false) = (self.timestamps.calibrate(), raw.is_empty()) {
            let back_ms = self.timestamps.delta_ms(first, c.gpu_ticks);
            clock.gpu_begin_ns = Some(c.cpu_ns as f64 - back_ms * 1e6);
            clock.calibrated = true;
            clock.max_deviation_ns = c.max_deviation_ns;
        }
        Ok(Some(FrameTiming {
            index: frame.index,
            gpu_total_ms: total,
            cpu_record_ms: frame.cpu_record_ms,
            passes,
            culled: frame.culled,
            warmup: false,
            clock,
        }))
    }
}

/// A recorded pass and the queries bracketing it and its scopes.
#[derive(Clone, Debug)]
pub struct ExecutedPass {
    pub name: String,
    pub queries: (u32, u32),
    pub scopes: Vec<(String, (u32, u32))>,
    /// CLOCK_MONOTONIC (ns) around the pass's recording.
    pub cpu_record_ns: (u64, u64),
}

/// The part of a recorded frame its timings are read against.
#[derive(Clone, Debug)]
pub struct ExecutedFrame {
    pub index: u64,
    pub passes: Vec<ExecutedPass>,
    /// Timestamp queries written (the pool's first `stamps`).
    pub stamps: u32,
    pub culled: Vec<Culled>,
    pub cpu_record_ms: f64,
    /// Recording's CPU span; the host that submits adds submit and wait.
    pub clock: FrameClock,
}

/// States of imported resources carried from frame to frame, by name (a
/// [`ResourceKey`](super::ResourceKey)'s, or a resource's own for those
/// named after their buffer).
#[derive(Default, Clone, Debug)]
pub struct ResourceStates(pub HashMap<String, Vec<SubState>>);

impl ResourceStates {
    /// The state an earlier frame left `key` in, else undefined.
    pub fn import(&self, key: super::ResourceKey) -> super::ImportState {
        self.import_or(key.name(), super::ImportState::Undefined)
    }
    /// The state an earlier frame left the resource `name` in, else
    /// `untouched` (Ready for a resource uploaded at creation).
    pub fn import_or(&self, name: &str, untouched: super::ImportState) -> super::ImportState {
        match self.0.get(name) {
            Some(s) => super::ImportState::Tracked(s.clone()),
            None => untouched,
        }
    }
    /// Takes back a frame that was not submitted: every resource whose
    /// state the frame changed (`before` → `after`) and nothing changed
    /// since is as it was `before` (unknown, if the frame first used it).
    pub fn take_back(&mut self, before: &ResourceStates, after: &ResourceStates) {
        for (name, state) in &after.0 {
            let changed = before.0.get(name) != Some(state);
            if changed && self.0.get(name) == Some(state) {
                match before.0.get(name) {
                    Some(old) => self.0.insert(name.clone(), old.clone()),
                    None => self.0.remove(name),
                };
            }
        }
    }
    /// Drops what is known of a resource (its buffer or image was replaced).
    pub fn forget(&mut self, name: &str) {
        self.0.remove(name);
    }
    /// Records that `key` is in `state` outside any frame (uploaded).
    pub fn set(&mut self, key: super::ResourceKey, state: Vec<SubState>) {
        self.0.insert(key.name().into(), state);
    }
    /// Takes what `other` knows of `key` in place of what this knows.
    pub fn take_over(&mut self, other: &ResourceStates, key: super::ResourceKey) {
        self.forget(key.name());
        if let Some(s) = other.0.get(key.name()) {
            self.0.insert(key.name().into(), s.clone());
        }
    }
    /// Takes over the states a submitted frame left its imports in.
    pub fn commit(&mut self, other: ResourceStates) {
        self.0.extend(other.0);
    }
}

/// What a step's recording sees: the command recorder, the graph's
/// resources, and the step's pipeline with its declared bindings.
pub struct PassContext<'r> {
    pub rec: Recorder<'r>,
    images: &'r [Option<&'r Image>],
    buffers: &'r [Option<&'r Buffer>],
    pipeline: Option<&'r Pipeline>,
    push_type: Option<super::PushType>,
    binds: Vec<Bind<'r>>,
}

impl<'r> PassContext<'r> {
    /// The references outlive the context borrow, so a pass can hold them
    /// while recording through `rec`.
    pub fn image(&self, id: ImageId) -> &'r Image {
        self.images[id.0 .0].expect("an ImageId names an image")
    }
    pub fn buffer(&self, id: BufferId) -> &'r Buffer {
        self.buffers[id.0 .0].expect("a BufferId names a buffer")
    }

    fn pipeline(&self) -> Result<&'r Pipeline> {
        self.pipeline.ok_or_else(|| Error::Invalid("the step binds without declaring a pipeline".into()))
    }

    /// The step's pipeline, if `P` is the push-constant block the step
    /// declared (`PassBuilder::push_constants`, checked against the shader).
    fn pipeline_for<P: PushBlock>(&self) -> Result<&'r Pipeline> {
        let pipeline = self.pipeline()?;
        match self.push_type {
            Some(t) if t.id == std::any::TypeId::of::<P>() => Ok(pipeline),
            Some(t) => Err(Error::Shader(format!(
                "{}: the step pushes {} but declared {}",
                pipeline.shaders,
                P::type_name(),
                t.name
            ))),
            None => Err(Error::Shader(format!(
                "{}: the step pushes {} without declaring it (PassBuilder::push_constants)",
                pipeline.shaders,
                P::type_name()
            ))),
        }
    }

    /// Binds the step's pipeline with its declared descriptors and `push`.
    pub fn bind<P: PushBlock>(&mut self, push: &P) -> Result<()> {
        let pipeline = self.pipeline_for::<P>()?;
        self.rec.bind(pipeline, &self.binds, bytemuck::bytes_of(push))
    }

    /// Pushes constants to the bound pipeline (between draws).
    pub fn push<P: PushBlock>(&mut self, push: &P) -> Result<()> {
        let pipeline = self.pipeline_for::<P>()?;
        self.rec.push(pipeline, bytemuck::bytes_of(push))
    }

    /// Dispatches enough of the pipeline's workgroups to cover `size` threads.
    pub fn dispatch_cover(&mut self, size: [u32; 3]) -> Result<()> {
        let local = self.pipeline()?.local_size;
        self.rec.dispatch_cover(size, local);
        Ok(())
    }
}

/// The descriptors a step declared, as the resources of this frame.
fn step_binds<'r>(
    step: &StepDecl,
    resources: &[super::desc::ResourceDecl],
    images: &[Option<&'r Image>],
    buffers: &[Option<&'r Buffer>],
) -> Vec<Bind<'r>> {
    step.binds
        .iter()
        .filter_map(|b| {
            let u = &step.uses[b.use_index];
            let image = images[u.resource.0];
            let buffer = buffers[u.resource.0];
            match (u.access.descriptor(resources[u.resource.0].kind.is_image())?, image, buffer) {
                (DescriptorKind::CombinedImageSampler, Some(i), _) => Some(Bind::Sampled(i, b.sampler)),
                (DescriptorKind::StorageImage, Some(i), _) => Some(Bind::StorageImage(i, u.mips.start)),
                (DescriptorKind::StorageBuffer, _, Some(x)) => Some(Bind::StorageBuffer(x)),
                (DescriptorKind::UniformBuffer, _, Some(x)) => Some(Bind::Uniform(x)),
                _ => None,
            }
        })
        .collect()
}

impl FrameGraph<'_> {
    /// Records the frame into `cmd` (recording, outside any rendering) with
    /// `frame`'s resources (readied by `FrameResources::begin`). Returns what
    /// ran and the states the imports are left in; the caller commits both
    /// only once the submission succeeded.
    pub fn execute(
        mut self,
        gpu: &Gpu,
        frame: &mut FrameResources,
        cmd: vk::CommandBuffer,
        index: u64,
    ) -> Result<(ExecutedFrame, ResourceStates)> {
        let t0 = monotonic_ns();
        let compiled = self.compile()?;
        let needed = self.queries_needed(&compiled);
        if needed > frame.timestamps.capacity() {
            // The pool is free: `begin` read the last frame's stamps.
            frame.timestamps = TimestampPool::new(gpu, needed)?;
        }
        self.ensure_transients(gpu, &compiled, &mut frame.transients)?;
        let FrameResources { arena, timestamps, transients, .. } = frame;
        let images = frame_images(&self.bound, &self.desc.resources, transients);
        let buffers: Vec<Option<&Buffer>> =
            self.bound.iter().map(|b| if let Bound::Buffer(x) = b { Some(*x) } else { None }).collect();

        timestamps.reset(cmd);
        let mut stamps = Stamps { pool: timestamps, next: 0 };
        let mut executed_passes = Vec::with_capacity(compiled.passes.len());
        for cp in &compiled.passes {
            executed_passes.push(self.record_pass(gpu, cmd, cp, arena, &mut stamps, &images, &buffers)?);
        }
        record_barriers(gpu, cmd, compiled.final_barriers.iter().map(|b| barrier_to_vk(b, &images, &buffers)));
        timestamps.record_done(cmd, index);

        let states = self.import_states(&compiled);
        let mut culled = std::mem::take(&mut self.skipped);
        culled.extend(compiled.culled.iter().cloned());
        let t1 = monotonic_ns();
        let executed = ExecutedFrame {
            index,
            passes: executed_passes,
            stamps: stamps.next,
            culled,
            cpu_record_ms: (t1 - t0) as f64 / 1e6,
            clock: FrameClock { record_ns: (t0, t1), ..Default::default() },
        };
        Ok((executed, states))
    }

    /// Timestamp queries the frame writes: two around each pass and two
    /// around each scoped step.
    fn queries_needed(&self, compiled: &Compiled) -> u32 {
        let scoped =
            |cp: &CompiledPass| self.desc.passes[cp.index].steps.iter().filter(|s| s.scope.is_some()).count() as u32;
        compiled.passes.iter().map(|cp| 2 + 2 * scoped(cp)).sum()
    }

    /// Makes (or keeps) each transient image the surviving passes use, with
    /// the union of their usages.
    fn ensure_transients(&self, gpu: &Gpu, compiled: &Compiled, transients: &mut TransientPool) -> Result<()> {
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
                    transients.ensure(gpu, &r.name, desc)?;
                }
            }
        }
        Ok(())
    }

    /// Records pass `cp`: its label and bracketing stamps, then each step's
    /// barriers, scope stamps and recording.
    #[allow(clippy::too_many_arguments)]
    fn record_pass(
        &mut self,
        gpu: &Gpu,
        cmd: vk::CommandBuffer,
        cp: &CompiledPass,
        arena: &mut DescriptorArena,
        stamps: &mut Stamps,
        images: &[Option<&Image>],
        buffers: &[Option<&Buffer>],
    ) -> Result<ExecutedPass> {
        let name = &self.desc.passes[cp.index].name;
        let record_begin = monotonic_ns();
        gpu.begin_label(cmd, name);
        let begin = stamps.write(cmd);
        let mut scopes = Vec::new();
        for (s, barriers) in cp.step_barriers.iter().enumerate() {
            record_barriers(gpu, cmd, barriers.iter().map(|b| barrier_to_vk(b, images, buffers)));
            // After the step's barriers: a scope times the step's own work.
            let scope = self.desc.passes[cp.index].steps[s].scope.clone().map(|n| (n, stamps.write(cmd)));
            if let Some(f) = self.records[cp.index][s].take() {
                let step = &self.desc.passes[cp.index].steps[s];
                let mut cx = PassContext {
                    rec: Recorder::new(gpu, cmd, arena),
                    images,
                    buffers,
                    pipeline: self.pipelines[cp.index][s],
                    push_type: self.push_types[cp.index][s],
                    binds: step_binds(step, &self.desc.resources, images, buffers),
                };
                f(&mut cx).map_err(|e| Error::Invalid(format!("pass {name}: {e}")))?;
            }
            scopes.extend(scope.map(|(n, b)| (n, (b, stamps.write(cmd)))));
        }
        let end = stamps.write(cmd);
        gpu.end_label(cmd);
        let cpu_record_ns = (record_begin, monotonic_ns());
        Ok(ExecutedPass { name: name.clone(), queries: (begin, end), scopes, cpu_record_ns })
    }

    /// The states the frame leaves its imported resources in, by name.
    fn import_states(&self, compiled: &Compiled) -> ResourceStates {
        let mut states = ResourceStates::default();
        for (id, r) in self.desc.resources.iter().enumerate() {
            if r.imported {
                states.0.insert(r.name.clone(), compiled.final_states[id].clone());
            }
        }
        states
    }
}

/// Each resource's image this frame: a bound one, or its slot's transient.
fn frame_images<'r>(
    bound: &[Bound<'r>],
    resources: &[super::desc::ResourceDecl],
    transients: &'r TransientPool,
) -> Vec<Option<&'r Image>> {
    bound
        .iter()
        .zip(resources)
        .map(|(b, r)| match b {
            Bound::Image(i) => Some(*i),
            Bound::Transient => transients.get(&r.name),
            Bound::Buffer(_) => None,
        })
        .collect()
}

/// The frame's timestamp queries, written in order from the pool's first:
/// `next` is how many were written.
struct Stamps<'t> {
    pool: &'t TimestampPool,
    next: u32,
}

impl Stamps<'_> {
    /// Writes the next query and returns its index.
    fn write(&mut self, cmd: vk::CommandBuffer) -> u32 {
        self.pool.write(cmd, self.next);
        self.next += 1;
        self.next - 1
    }
}

impl FrameGraph<'_> {
    /// Runs this graph as a frame of its own (no frames in flight) and
    /// waits: the path of commands and tests that prefilter, voxelize or
    /// probe outside the renderer. Returns what ran and its pass times.
    pub fn run_once(self, gpu: &Gpu) -> Result<FrameTiming> {
        let mut frame = FrameResources::new(gpu, 16)?;
        let mut slot = FrameSlot::new(gpu, 0)?;
        slot.begin()?;
        let (executed, _) = self.execute(gpu, &mut frame, slot.cmd, 0)?;
        slot.submit()?;
        slot.wait()?;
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
