//! The frame graph. Passes declare every resource they touch and how; the
//! graph validates, culls what reaches no sink, derives barriers and layout
//! transitions, allocates transients and brackets each pass with timestamps.
//!
//! A pass names its pipeline, then declares its uses in the order data
//! flows; each use that goes through a descriptor takes the pipeline's next
//! binding (the shader numbers its bindings in that order), so the
//! declaration is the binding list and the graph binds it:
//! ```ignore
//! g.pass(PassKey::Resolve, Queue::Compute)
//!     .pipeline(&self.pipeline)
//!     .sample(depth, SamplerKind::Nearest)             // binding 0
//!     .sample(irradiance, SamplerKind::LatLong)        // binding 1
//!     .write(hdr, Access::StorageWrite(Stage::Compute)) // binding 2
//!     .dispatch(&push, [width, height, 1]);
//! ```
//! A shader whose bindings do not match is refused when the graph compiles,
//! before anything is recorded.

mod access;
mod compile;
mod desc;
mod dot;
mod execute;
mod keys;
pub mod timing;

pub use access::{Access, Stage};
pub use compile::{compile, Barrier, Compiled, CompiledPass, Culled, GraphError};
pub use desc::{BindDecl, GraphDesc, PassDecl, Queue, ResourceDecl, ResourceId, ResourceKind, StepDecl, SubState, Use};
pub use dot::to_dot;
pub use execute::{ExecutedFrame, ExecutedPass, FrameResources, PassContext, ResourceStates, TransientPool};
pub use keys::{PassKey, ResourceKey};

use crate::error::{Error, Result};
use crate::gpu::{Buffer, Image, Pipeline, PushBlock, SamplerKind};
use ash::vk;
use std::ops::Range;

/// An image of the graph: what `import_image` and `transient_image` return,
/// the only way a pass reaches the image (`PassContext::image`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ImageId(pub ResourceId);

/// A buffer of the graph: what `import_buffer` returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BufferId(pub ResourceId);

impl From<ImageId> for ResourceId {
    fn from(id: ImageId) -> ResourceId {
        id.0
    }
}

impl From<BufferId> for ResourceId {
    fn from(id: BufferId) -> ResourceId {
        id.0
    }
}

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
    /// A host engine's image in this layout, written by anything before.
    External(vk::ImageLayout),
}

/// A declared push-constant block type.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PushType {
    pub id: std::any::TypeId,
    pub name: &'static str,
}

impl PushType {
    pub fn of<P: PushBlock>() -> PushType {
        PushType { id: std::any::TypeId::of::<P>(), name: P::type_name() }
    }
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
    /// The pipeline each step binds its declared descriptors to.
    pub(crate) pipelines: Vec<Vec<Option<&'a Pipeline>>>,
    /// The push-constant block each step declared (checked against its
    /// pipeline's shader then; what it pushes is checked against this).
    pub(crate) push_types: Vec<Vec<Option<PushType>>>,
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
            ImportState::External(layout) => vec![
                SubState {
                    layout,
                    write_stages: vk::PipelineStageFlags2::ALL_COMMANDS,
                    write_access: vk::AccessFlags2::MEMORY_WRITE,
                    initialized: true,
                    ..SubState::UNDEFINED
                };
                count as usize
            ],
        }
    }

    pub fn import_image(&mut self, name: &str, image: &'a Image, state: ImportState) -> ImageId {
        let d = image.desc;
        let kind = ResourceKind::Image { format: d.format, extent: d.extent, mip_levels: d.mip_levels };
        ImageId(self.add(name, kind, true, Self::initial(state, d.mip_levels), Bound::Image(image)))
    }

    /// Imports a buffer. Importing the same buffer again under the same name
    /// returns the first id (two passes sharing a read-only table, e.g. the
    /// environment's prefilter tables, need not coordinate).
    pub fn import_buffer(&mut self, name: &str, buffer: &'a Buffer, state: ImportState) -> BufferId {
        let same = |(i, b): (usize, &Bound)| match b {
            Bound::Buffer(other) if std::ptr::eq(*other, buffer) && self.desc.resources[i].name == name => Some(i),
            _ => None,
        };
        if let Some(i) = self.bound.iter().enumerate().find_map(same) {
            return BufferId(ResourceId(i));
        }
        let mut initial = Self::initial(state, 1);
        for s in &mut initial {
            s.layout = vk::ImageLayout::UNDEFINED;
        }
        BufferId(self.add(name, ResourceKind::Buffer { size: buffer.size }, true, initial, Bound::Buffer(buffer)))
    }

    /// Imports `image` as the carried resource `key`, in the state an
    /// earlier frame left it in (`states`), else undefined.
    pub fn carry_image(&mut self, key: ResourceKey, image: &'a Image, states: &ResourceStates) -> ImageId {
        self.import_image(key.name(), image, states.import(key))
    }

    /// An image that lives for this frame only; allocated (and reused across
    /// frames of the same slot) by the graph, with usage derived from its uses.
    pub fn transient_image(&mut self, name: &str, format: vk::Format, extent: [u32; 3], mip_levels: u32) -> ImageId {
        let kind = ResourceKind::Image { format, extent, mip_levels };
        ImageId(self.add(name, kind, false, vec![SubState::UNDEFINED; mip_levels as usize], Bound::Transient))
    }

    /// Marks a resource as a sink: whatever produces it is kept.
    pub fn export(&mut self, id: impl Into<ResourceId>) {
        let id = id.into();
        self.desc.resources[id.0].export = true;
    }

    /// A sink the CPU reads after the frame's fence.
    pub fn readback(&mut self, id: BufferId) {
        let id = id.0;
        self.desc.resources[id.0].host_readback = true;
    }

    /// Leaves `id` in the state `access` needs, for work recorded outside
    /// the graph after the frame (a probe sampling a prefiltered map): a
    /// pass with no commands, kept as a side effect, whose declared read
    /// makes the graph emit the transition.
    pub fn release(&mut self, id: impl Into<ResourceId>, access: Access) {
        let id = id.into();
        let name = format!("release {}", self.desc.resources[id.0].name);
        self.pass_named(name, Queue::Compute).read(id, access).side_effect();
    }

    /// Hands images back to a host engine, each in its layout, after
    /// everything the frame did with them (barriers to all later commands):
    /// one pass with no commands, so a host's per-pass report has one line.
    pub fn hand_back(&mut self, images: &[(ImageId, vk::ImageLayout)]) {
        let mut pass = self.pass(PassKey::HandBack, Queue::Compute).side_effect();
        for &(id, layout) in images {
            pass = pass.write(id, Access::Handover(layout));
        }
    }

    /// Records that the scene analysis left a pass out, and why.
    pub fn skip(&mut self, pass: PassKey, reason: impl Into<String>) {
        self.skipped.push(Culled { name: pass.name().into(), reason: reason.into() });
    }

    pub fn pass(&mut self, pass: PassKey, queue: Queue) -> PassBuilder<'_, 'a> {
        self.pass_named(pass.name().into(), queue)
    }

    /// A pass whose name is made from a resource's (`release`).
    fn pass_named(&mut self, name: String, queue: Queue) -> PassBuilder<'_, 'a> {
        self.desc.passes.push(PassDecl { name, queue, steps: vec![StepDecl::default()], side_effect: false });
        self.records.push(vec![None]);
        self.pipelines.push(vec![None]);
        self.push_types.push(vec![None]);
        let pass = self.desc.passes.len() - 1;
        PassBuilder { graph: self, pass }
    }

    pub fn compile(&self) -> Result<Compiled> {
        if let Some(e) = self.errors.first() {
            return Err(e.clone().into());
        }
        self.check_bindings()?;
        Ok(compile(&self.desc)?)
    }

    /// Each step's declared descriptors against its pipeline's reflected
    /// bindings: same count, same kind at every position, the same name
    /// where both sides have one.
    fn check_bindings(&self) -> Result<()> {
        for (p, pass) in self.desc.passes.iter().enumerate() {
            for (s, step) in pass.steps.iter().enumerate() {
                let Some(pipeline) = self.pipelines[p][s] else { continue };
                let declared: Vec<crate::gpu::Declared> = step
                    .binds
                    .iter()
                    .filter_map(|b| {
                        let u = &step.uses[b.use_index];
                        let r = &self.desc.resources[u.resource.0];
                        let kind = u.access.descriptor(r.kind.is_image())?;
                        Some(crate::gpu::Declared { resource: r.name.as_str(), kind, name: b.name })
                    })
                    .collect();
                pipeline
                    .check_interface(&declared)
                    .map_err(|what| Error::Shader(format!("pass {}: {}: {what}", pass.name, pipeline.shaders)))?;
            }
        }
        Ok(())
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
        if access.is_descriptor() {
            step.binds.push(BindDecl { use_index: step.uses.len() - 1, sampler: SamplerKind::Nearest, name: None });
        }
        self
    }

    /// The pipeline this step binds its descriptor uses to (declare it first).
    pub fn pipeline(self, pipeline: &'a Pipeline) -> Self {
        *self.graph.pipelines[self.pass].last_mut().expect("a pass starts with one step") = Some(pipeline);
        self
    }

    /// The stage the step's pipeline reads descriptors in: compute, or the
    /// fragment stage of a raster pipeline.
    fn shader_stage(&self) -> Stage {
        match self.graph.pipelines[self.pass].last().copied().flatten() {
            Some(p) if p.bind_point == ash::vk::PipelineBindPoint::GRAPHICS => Stage::Fragment,
            _ => Stage::Compute,
        }
    }

    /// Reads every mip level of `id` through `sampler` (the next binding).
    pub fn sample(self, id: ImageId, sampler: SamplerKind) -> Self {
        let stage = self.shader_stage();
        let b = self.uses(id.0, Access::Sampled(stage), None, false);
        let step = b.graph.desc.passes[b.pass].steps.last_mut().expect("a pass starts with one step");
        if let Some(last) = step.binds.last_mut() {
            last.sampler = sampler;
        }
        b
    }

    /// Declares the push-constant block the current step pushes (declare
    /// the pipeline first): its size and member offsets must be what the
    /// shader's SPIR-V declares, else the graph refuses to compile, naming
    /// the shader, `P` and both layouts. The step's recording may push only `P`.
    pub fn push_constants<P: PushBlock>(self) -> Self {
        let pipeline = self.graph.pipelines[self.pass].last().copied().flatten();
        let pass = &self.graph.desc.passes[self.pass];
        let error = match pipeline {
            None => Some(format!("push constants {} declared before the step's pipeline", P::type_name())),
            Some(p) => p.check_push::<P>().err(),
        };
        if let Some(what) = error {
            self.graph.errors.push(GraphError::Declaration { pass: pass.name.clone(), what });
        }
        *self.graph.push_types[self.pass].last_mut().expect("a pass starts with one step") = Some(PushType::of::<P>());
        self
    }

    /// Binds the declared descriptors, pushes `push` and dispatches enough
    /// workgroups (the shader's own size) to cover `size` threads.
    pub fn dispatch<P: PushBlock>(self, push: &P, size: [u32; 3]) -> Self {
        let push = *push;
        self.push_constants::<P>().record(move |cx| {
            cx.bind(&push)?;
            cx.dispatch_cover(size)
        })
    }

    pub fn read(self, id: impl Into<ResourceId>, access: Access) -> Self {
        self.uses(id.into(), access, None, false)
    }
    pub fn write(self, id: impl Into<ResourceId>, access: Access) -> Self {
        self.uses(id.into(), access, None, true)
    }
    pub fn read_mips(self, id: ImageId, access: Access, mips: Range<u32>) -> Self {
        self.uses(id.0, access, Some(mips), false)
    }
    pub fn write_mips(self, id: ImageId, access: Access, mips: Range<u32>) -> Self {
        self.uses(id.0, access, Some(mips), true)
    }

    /// Names the binding the last descriptor use takes as the shader does
    /// (its GLSL variable): where the SPIR-V keeps names (unoptimized
    /// modules) a different one is refused when the graph compiles.
    pub fn binding(self, name: &'static str) -> Self {
        let step = self.graph.desc.passes[self.pass].steps.last_mut().expect("a pass starts with one step");
        match step.binds.last_mut() {
            Some(b) if b.use_index + 1 == step.uses.len() => b.name = Some(name),
            _ => {
                let pass = self.graph.desc.passes[self.pass].name.clone();
                let what = format!("binding({name:?}) follows no descriptor use");
                self.graph.errors.push(GraphError::Declaration { pass, what });
            }
        }
        self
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

    /// Times the current step on its own as well, nested inside the pass's
    /// time (profile `scopes`, e.g. `voxel_mips/level 3`).
    pub fn scope(self, name: impl Into<String>) -> Self {
        let step = self.graph.desc.passes[self.pass].steps.last_mut().expect("a pass starts with one step");
        step.scope = Some(name.into());
        self
    }

    /// Starts the next step of the same pass; the graph orders the steps with
    /// barriers where they conflict (a mip chain); timing stays per pass
    /// unless the step is given a [`scope`](Self::scope).
    pub fn next_step(self) -> Self {
        self.graph.desc.passes[self.pass].steps.push(StepDecl::default());
        self.graph.records[self.pass].push(None);
        self.graph.pipelines[self.pass].push(None);
        self.graph.push_types[self.pass].push(None);
        self
    }
}
