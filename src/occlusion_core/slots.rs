//! The frame contract: the frames a host keeps in flight, the timings read
//! from them without ever waiting, and `discard` for a frame that was
//! recorded but never submitted.
//!
//! A recorded frame counts as run the moment `record` returns (its cached
//! work is marked made, its resources' states carried on), because the
//! host submits what it recorded. A host that drops the command buffer
//! instead says so with `discard`, which takes back exactly what that
//! frame changed, so the next frame makes again what it would have made.

use super::instance_moves::Dirty;
use super::{Made, OcclusionCore};
use crate::error::{Error, Result};
use crate::graph::{ExecutedFrame, FrameResources, ResourceStates};
use crate::occlusion::TraceParams;
use crate::profile::FrameTiming;
use std::ops::Range;

/// The frames the host keeps in flight (their command resources and
/// timestamps) and the states the frame graph carries from one to the next.
pub(super) struct FrameSlots {
    pub states: ResourceStates,
    pub frames: Vec<FrameResources>,
    pub frame_index: u64,
    /// Timings of completed frames not yet taken.
    timings: Vec<FrameTiming>,
    /// What the last recorded frame changed, until another is recorded.
    last: Option<Recorded>,
}

impl FrameSlots {
    pub fn new(frames: Vec<FrameResources>) -> FrameSlots {
        FrameSlots { states: ResourceStates::default(), frames, frame_index: 0, timings: Vec::new(), last: None }
    }
}

/// What `discard` needs to take a recorded frame back: the core's state
/// before it and the resource states it left.
struct Recorded {
    slot: usize,
    index: u64,
    made_before: Made,
    states_before: ResourceStates,
    states_after: ResourceStates,
    instances_pending_before: Option<Range<usize>>,
    voxel_dirty_before: Dirty,
}

impl OcclusionCore {
    /// Takes the timings of every frame whose GPU work has completed and
    /// was not taken yet. Never waits: a frame still running (or never
    /// submitted) reports nothing now; a running one reports on a later call.
    pub fn take_timings(&mut self) -> Result<Vec<FrameTiming>> {
        for slot in 0..self.slots.frames.len() {
            self.frame_completed(slot)?;
        }
        Ok(self.take_collected_timings())
    }

    /// The timings read so far (by `begin_slot` and `frame_completed`),
    /// without polling: a host that pairs each with its own fence wait
    /// (the CLI renderer) gets only frames whose fence it waited for.
    pub(crate) fn take_collected_timings(&mut self) -> Vec<FrameTiming> {
        std::mem::take(&mut self.slots.timings)
    }

    /// Takes back the frame last recorded in `slot`, which the host will not
    /// submit (it reset or freed the command buffer): what that frame would
    /// have made (voxels, prefiltered maps, instance uploads) is made by the
    /// next frame instead, and the resources' states are as before it, so
    /// later frames give the images they would have given without it. Only
    /// the most recently recorded frame can be discarded, before the next
    /// `record`; moves and environment changes made since are kept.
    pub fn discard(&mut self, slot: usize) -> Result<()> {
        self.slot(slot)?;
        let last = match self.slots.last.take() {
            Some(r) if r.slot == slot => r,
            other => {
                let latest = other.as_ref().map(|r| r.slot);
                self.slots.last = other;
                return Err(Error::Invalid(match latest {
                    Some(s) => format!(
                        "discard({slot}): the last recorded frame is slot {s}'s; only the latest frame can be \
                         discarded (frames recorded after it assume its work)"
                    ),
                    None => format!(
                        "discard({slot}): no frame was recorded in it since the last one was discarded or followed"
                    ),
                }));
            }
        };
        self.made.take_back(last.index, &last.made_before);
        self.slots.states.take_back(&last.states_before, &last.states_after);
        if let Some(range) = last.instances_pending_before {
            self.geometry.scene.mark_pending(range);
        }
        self.geometry.voxel_dirty.merge(last.voxel_dirty_before);
        self.slots.frames[slot].pending = None;
        self.slots.frame_index = last.index;
        Ok(())
    }

    /// Tells the core that the frame last recorded in `slot` has completed
    /// (its fence passed), so its timings can be read now rather than when
    /// the slot is next recorded. Never waits.
    pub fn frame_completed(&mut self, slot: usize) -> Result<()> {
        let frame = self.slot(slot)?;
        if let Some(t) = frame.collect()? {
            self.slots.timings.push(t);
        }
        Ok(())
    }

    /// The per-slot images (a reconstructed position, the trace and
    /// visibility images) made for frames so far, counting
    /// every reallocation: under `CoreSettings::max_render_size` it stops
    /// growing after each slot's first frame, whatever the render size.
    pub fn frame_image_allocations(&self) -> u64 {
        self.slots.frames.iter().map(|f| f.transients.allocations()).sum()
    }

    fn slot(&mut self, slot: usize) -> Result<&mut FrameResources> {
        let n = self.slots.frames.len();
        self.slots
            .frames
            .get_mut(slot)
            .ok_or_else(|| Error::Invalid(format!("frame slot {slot}: the core was made for {n} frames in flight")))
    }

    /// Readies `slot` for recording a frame traced with `trace`: its
    /// previous frame completed (the caller waited for it), so its timings
    /// are read and its descriptors reset.
    pub(crate) fn begin_slot(&mut self, slot: usize, trace: &TraceParams) -> Result<()> {
        self.made.mips_key = self.voxel_depth(trace).map_or(0, f32::to_bits);
        let frame = self.slot(slot)?;
        if let Some(t) = frame.begin()? {
            self.slots.timings.push(t);
        }
        Ok(())
    }

    /// The index the next recorded frame gets.
    pub(crate) fn next_index(&self) -> u64 {
        self.slots.frame_index
    }

    /// Moves the per-slot resources out while a graph borrowing the core records.
    pub(crate) fn take_frames(&mut self) -> Vec<FrameResources> {
        std::mem::take(&mut self.slots.frames)
    }

    /// Takes back the per-slot resources; after a successful recording
    /// (`executed` is `Some`), the frame's states and cached products count
    /// (until `discard` takes them back, where the frame is `discardable`:
    /// a host's; the CLI renderer submits its own frames and keeps no copy).
    pub(crate) fn finish_frame(
        &mut self,
        mut frames: Vec<FrameResources>,
        slot: usize,
        executed: Option<(ExecutedFrame, ResourceStates)>,
        discardable: bool,
    ) {
        if let Some((executed, states)) = executed {
            let before = discardable.then(|| Recorded {
                slot,
                index: executed.index,
                made_before: self.made.clone(),
                states_before: self.slots.states.clone(),
                states_after: ResourceStates::default(),
                instances_pending_before: self.geometry.scene.pending.clone(),
                voxel_dirty_before: self.geometry.voxel_dirty.clone(),
            });
            self.made.ran(&executed.passes, executed.index);
            self.scene_submitted(&executed.passes, executed.index);
            self.slots.states.commit(states);
            self.slots.last = before.map(|b| Recorded { states_after: self.slots.states.clone(), ..b });
            frames[slot].pending = Some(executed);
            self.slots.frame_index += 1;
        }
        self.slots.frames = frames;
    }

    pub(crate) fn states(&self) -> &ResourceStates {
        &self.slots.states
    }
}
