//! The declarative half of the frame graph: resources, passes, steps and the
//! uses that connect them. Plain data, so compilation is testable without a GPU.

use super::access::Access;
use crate::gpu::SamplerKind;
use ash::vk;
use std::ops::Range;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResourceId(pub usize);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Queue {
    Graphics,
    Compute,
    Transfer,
}

/// Synchronization state of one subresource (an image mip level, or a whole
/// buffer) between uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubState {
    pub layout: vk::ImageLayout,
    /// Stage and access of the last write (or layout transition); empty if none pending.
    pub write_stages: vk::PipelineStageFlags2,
    pub write_access: vk::AccessFlags2,
    /// Stages that read since the last write (a later write must wait for them).
    pub read_stages: vk::PipelineStageFlags2,
    /// Stage/access pairs the last write has already been made visible to.
    pub visible_stages: vk::PipelineStageFlags2,
    pub visible_access: vk::AccessFlags2,
    /// Whether the contents are defined (written at some point).
    pub initialized: bool,
}

impl SubState {
    /// Never written: contents undefined.
    pub const UNDEFINED: SubState = SubState {
        layout: vk::ImageLayout::UNDEFINED,
        write_stages: vk::PipelineStageFlags2::NONE,
        write_access: vk::AccessFlags2::NONE,
        read_stages: vk::PipelineStageFlags2::NONE,
        visible_stages: vk::PipelineStageFlags2::NONE,
        visible_access: vk::AccessFlags2::NONE,
        initialized: false,
    };

    /// Uploaded outside the graph and made visible to every shader read, in
    /// READ_ONLY_OPTIMAL (see `gpu::upload_image`). Readers may still be in
    /// flight from an earlier frame, so a writer waits for all commands.
    pub const READY: SubState = SubState {
        layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
        write_stages: vk::PipelineStageFlags2::NONE,
        write_access: vk::AccessFlags2::NONE,
        read_stages: vk::PipelineStageFlags2::ALL_COMMANDS,
        visible_stages: vk::PipelineStageFlags2::NONE,
        visible_access: vk::AccessFlags2::NONE,
        initialized: true,
    };
}

#[derive(Clone, Debug, PartialEq)]
pub enum ResourceKind {
    Image { format: vk::Format, extent: [u32; 3], mip_levels: u32 },
    Buffer { size: u64 },
}

impl ResourceKind {
    pub fn subresources(&self) -> u32 {
        match self {
            ResourceKind::Image { mip_levels, .. } => *mip_levels,
            ResourceKind::Buffer { .. } => 1,
        }
    }
    pub fn is_image(&self) -> bool {
        matches!(self, ResourceKind::Image { .. })
    }
}

#[derive(Clone, Debug)]
pub struct ResourceDecl {
    pub name: String,
    pub kind: ResourceKind,
    /// Imported resources outlive the frame; their state comes in and goes out.
    pub imported: bool,
    /// Per subresource; for transients all `UNDEFINED`.
    pub initial: Vec<SubState>,
    /// A sink: passes that (transitively) produce it are kept.
    pub export: bool,
    /// The CPU maps it after the frame: a final barrier makes it host-visible.
    pub host_readback: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Use {
    pub resource: ResourceId,
    pub access: Access,
    /// Mip levels touched (buffers: 0..1).
    pub mips: Range<u32>,
}

/// A pass is one or more steps: the graph puts barriers between steps of the
/// same pass (a mip chain reading level k and writing k+1), while timestamps
/// and labels bracket the pass as a whole; a step with a `scope` name gets
/// a timestamp pair of its own as well, nested in the pass's.
#[derive(Clone, Debug, Default)]
pub struct StepDecl {
    pub scope: Option<String>,
    pub uses: Vec<Use>,
    /// The uses bound as descriptors, in declaration order: binding `i` of
    /// the step's pipeline is `uses[binds[i].use_index]`.
    pub binds: Vec<BindDecl>,
}

/// A use that is also a descriptor binding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BindDecl {
    pub use_index: usize,
    /// Sampled images only.
    pub sampler: SamplerKind,
    /// The shader's name of the binding (`PassBuilder::binding`), compared
    /// with the SPIR-V's where it keeps names.
    pub name: Option<&'static str>,
}

#[derive(Clone, Debug)]
pub struct PassDecl {
    pub name: String,
    pub queue: Queue,
    pub steps: Vec<StepDecl>,
    /// Kept even if nothing reads its outputs (readbacks, debug captures).
    pub side_effect: bool,
}

#[derive(Clone, Debug, Default)]
pub struct GraphDesc {
    pub resources: Vec<ResourceDecl>,
    pub passes: Vec<PassDecl>,
}
