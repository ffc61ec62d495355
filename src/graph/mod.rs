//! The frame graph. Passes declare every resource they touch and how; the
//! graph validates, culls what reaches no sink, derives barriers and layout
//! transitions, allocates transients and brackets each pass with timestamps.
//!
//! A pass reads in the order data flows:
//! ```ignore
//! g.pass("resolve", Queue::Compute)
//!     .read(depth, Access::Sampled(Stage::Compute))
//!     .read(irradiance, Access::Sampled(Stage::Compute))
//!     .write(hdr, Access::StorageWrite(Stage::Compute))
//!     .record(move |cx| { /* bind, push, dispatch */ Ok(()) });
//! ```

mod access;
mod compile;
mod desc;
mod dot;
mod execute;

pub use access::{Access, Stage};
pub use compile::{compile, Barrier, Compiled, CompiledPass, Culled, GraphError};
pub use desc::{GraphDesc, PassDecl, Queue, ResourceDecl, ResourceId, ResourceKind, StepDecl, SubState, Use};
pub use dot::to_dot;
pub use execute::{ExecutedFrame, FrameResources, PassContext, ResourceStates, TransientPool};

use crate::error::Result;
use crate::gpu::{Buffer, Image};
use ash::vk;
use std::ops::Range;

pub type RecordFn<'a> = Box<dyn FnOnce(&mut PassContext) -> Result<()> + 'a>;

/// How an imported resource enters this frame.
#[derive(Clone, Debug)]
pub enum ImportState {
    /// No contents yet (the frame must write before reading).
    Undefined,
    /// Uploaded and visible to shader reads (`gpu::upload_image`).
    Ready,
    /// The state a previous frame left it in.
    Tracked(Vec<SubState>),
}

pub(crate) enum Bound<'a> {
    Image(&'a Image),
    Buffer(&'a Buffer),
    Transient,
}

#[derive(Default)]
pub struct FrameGraph<'a> {
    pub desc: GraphDesc,
    pub(crate) bound: Vec<Bound<'a>>,
    pub(crate) records: Vec<Vec<Option<RecordFn<'a>>>>,
    /// Passes the scene analysis left out before the graph was built.
    pub skipped: Vec<Culled>,
    errors: Vec<GraphError>,
}

impl<'a> FrameGraph<'a> {
    pub fn new() -> Self {
        Self::default()
    }

    fn add(
        &mut self,
        name: &str,
        kind: ResourceKind,
        imported: bool,
        initial: Vec<SubState>,
        bound: Bound<'a>,
    ) -> ResourceId {
        self.desc.resources.push(ResourceDecl {
            name: name.into(),
            kind,
            imported,
            initial,
            export: false,
            host_readback: false,
        });
        self.bound.push(bound);
        ResourceId(self.desc.resources.len() - 1)
    }

    fn initial(state: ImportState, count: u32) -> Vec<SubState> {
        match state {
            ImportState::Undefined => vec![SubState::UNDEFINED; count as usize],
            ImportState::Ready => vec![SubState::READY; count as usize],
            ImportState::Tracked(v) if v.len() == count as usize => v,
            ImportState::Tracked(_) => vec![SubState::UNDEFINED; count as usize],
        }
    }

    pub fn import_image(&mut self, name: &str, image: &'a Image, state: ImportState) -> ResourceId {
        let d = image.desc;
        let kind = ResourceKind::Image { format: d.format, extent: d.extent, mip_levels: d.mip_levels };
        self.add(name, kind, true, Self::initial(state, d.mip_levels), Bound::Image(image))
    }

    /// Imports a buffer. Importing the same buffer again under the same name
    /// returns the first id (two passes sharing a read-only table, e.g. the
    /// environment's prefilter tables, need not coordinate).
    pub fn import_buffer(&mut self, name: &str, buffer: &'a Buffer, state: ImportState) -> ResourceId {
        let same = |(i, b): (usize, &Bound)| match b {
            Bound::Buffer(other) if std::ptr::eq(*other, buffer) && self.desc.resources[i].name == name => Some(i),
            _ => None,
        };
        if let Some(i) = self.bound.iter().enumerate().find_map(same) {
            return ResourceId(i);
        }
        let mut initial = Self::initial(state, 1);
        for s in &mut initial {
            s.layout = vk::ImageLayout::UNDEFINED;
        }
        self.add(name, ResourceKind::Buffer { size: buffer.size }, true, initial, Bound::Buffer(buffer))
    }

    /// An image that lives for this frame only; allocated (and reused across
    /// frames of the same slot) by the graph, with usage derived from its uses.
    pub fn transient_image(&mut self, name: &str, format: vk::Format, extent: [u32; 3], mip_levels: u32) -> ResourceId {
        let kind = ResourceKind::Image { format, extent, mip_levels };
        self.add(name, kind, false, vec![SubState::UNDEFINED; mip_levels as usize], Bound::Transient)
    }

    /// Marks a resource as a sink: whatever produces it is kept.
    pub fn export(&mut self, id: ResourceId) {
        self.desc.resources[id.0].export = true;
    }

    /// A sink the CPU reads after the frame's fence.
    pub fn readback(&mut self, id: ResourceId) {
        self.desc.resources[id.0].host_readback = true;
    }

    /// Leaves `id` in the state `access` needs, for work recorded outside
    /// the graph after the frame (a probe sampling a prefiltered map): a
    /// pass with no commands, kept as a side effect, whose declared read
    /// makes the graph emit the transition.
    pub fn release(&mut self, id: ResourceId, access: Access) {
        let name = format!("release {}", self.desc.resources[id.0].name);
        self.pass(&name, Queue::Compute).read(id, access).side_effect();
    }

    /// Records that the scene analysis left a pass out, and why.
    pub fn skip(&mut self, name: &str, reason: impl Into<String>) {
        self.skipped.push(Culled { name: name.into(), reason: reason.into() });
    }

    pub fn pass(&mut self, name: &str, queue: Queue) -> PassBuilder<'_, 'a> {
        self.desc.passes.push(PassDecl {
            name: name.into(),
            queue,
            steps: vec![StepDecl::default()],
            side_effect: false,
        });
        self.records.push(vec![None]);
        let pass = self.desc.passes.len() - 1;
        PassBuilder { graph: self, pass }
    }

    pub fn compile(&self) -> Result<Compiled> {
        if let Some(e) = self.errors.first() {
            return Err(e.clone().into());
        }
        Ok(compile(&self.desc)?)
    }
}

pub struct PassBuilder<'g, 'a> {
    graph: &'g mut FrameGraph<'a>,
    pass: usize,
}

impl<'a> PassBuilder<'_, 'a> {
    fn uses(self, id: ResourceId, access: Access, mips: Option<Range<u32>>, write: bool) -> Self {
        let levels = self.graph.desc.resources.get(id.0).map(|r| r.kind.subresources()).unwrap_or(1);
        let pass = &mut self.graph.desc.passes[self.pass];
        if access.writes() != write {
            let verb = if write { "write" } else { "read" };
            self.graph
                .errors
                .push(GraphError::Declaration { pass: pass.name.clone(), what: format!("{verb}() given {access:?}") });
        }
        let step = pass.steps.last_mut().expect("a pass starts with one step");
        step.uses.push(Use { resource: id, access, mips: mips.unwrap_or(0..levels) });
        self
    }

    pub fn read(self, id: ResourceId, access: Access) -> Self {
        self.uses(id, access, None, false)
    }
    pub fn write(self, id: ResourceId, access: Access) -> Self {
        self.uses(id, access, None, true)
    }
    pub fn read_mips(self, id: ResourceId, access: Access, mips: Range<u32>) -> Self {
        self.uses(id, access, Some(mips), false)
    }
    pub fn write_mips(self, id: ResourceId, access: Access, mips: Range<u32>) -> Self {
        self.uses(id, access, Some(mips), true)
    }

    /// Kept even when nothing reads its outputs.
    pub fn side_effect(self) -> Self {
        self.graph.desc.passes[self.pass].side_effect = true;
        self
    }

    /// Attaches the recording of the current step.
    pub fn record(self, f: impl FnOnce(&mut PassContext) -> Result<()> + 'a) -> Self {
        let steps = &mut self.graph.records[self.pass];
        *steps.last_mut().expect("a pass starts with one step") = Some(Box::new(f));
        self
    }

    /// Starts the next step of the same pass; the graph orders the steps with
    /// barriers where they conflict (a mip chain), timing stays per pass.
    pub fn next_step(self) -> Self {
        self.graph.desc.passes[self.pass].steps.push(StepDecl::default());
        self.graph.records[self.pass].push(None);
        self
    }
}
