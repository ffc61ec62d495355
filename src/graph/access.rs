//! How a pass touches a resource, and what that means to Vulkan: pipeline
//! stage, access mask, image layout. The only table of its kind.

use crate::gpu::DescriptorKind;
use ash::vk;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    Vertex,
    Geometry,
    Fragment,
    Compute,
}

impl Stage {
    fn flags(self) -> vk::PipelineStageFlags2 {
        match self {
            Stage::Vertex => vk::PipelineStageFlags2::VERTEX_SHADER,
            Stage::Geometry => vk::PipelineStageFlags2::GEOMETRY_SHADER,
            Stage::Fragment => vk::PipelineStageFlags2::FRAGMENT_SHADER,
            Stage::Compute => vk::PipelineStageFlags2::COMPUTE_SHADER,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Access {
    /// Through a sampler (images) — layout READ_ONLY_OPTIMAL.
    Sampled(Stage),
    /// imageLoad / SSBO read.
    StorageRead(Stage),
    /// imageStore / SSBO write; previous contents are not needed.
    StorageWrite(Stage),
    /// Read and written by the same shader (atomics, read-modify-write).
    StorageReadWrite(Stage),
    /// Writes some texels and keeps the others (scattered stores into a
    /// cleared image): previous contents matter, nothing is read.
    StorageUpdate(Stage),
    UniformRead(Stage),
    /// Vertex and index buffers.
    VertexInput,
    ColorAttachment,
    DepthAttachment,
    TransferRead,
    TransferWrite,
    /// Mapped and read by the CPU after the frame's fence.
    HostRead,
    /// Handed back to a host engine in this layout: everything before is
    /// finished and visible to anything after (the end of a core frame).
    Handover(vk::ImageLayout),
}

impl Access {
    pub fn writes(self) -> bool {
        matches!(
            self,
            Access::StorageWrite(_)
                | Access::StorageReadWrite(_)
                | Access::StorageUpdate(_)
                | Access::ColorAttachment
                | Access::DepthAttachment
                | Access::TransferWrite
                | Access::Handover(_)
        )
    }

    /// Whether the previous contents matter (everything except pure writes).
    pub fn reads(self) -> bool {
        !matches!(
            self,
            Access::StorageWrite(_) | Access::ColorAttachment | Access::DepthAttachment | Access::TransferWrite
        )
    }

    pub fn stages(self) -> vk::PipelineStageFlags2 {
        use vk::PipelineStageFlags2 as S;
        match self {
            Access::Sampled(s)
            | Access::StorageRead(s)
            | Access::StorageWrite(s)
            | Access::StorageReadWrite(s)
            | Access::StorageUpdate(s)
            | Access::UniformRead(s) => s.flags(),
            Access::VertexInput => S::VERTEX_ATTRIBUTE_INPUT | S::INDEX_INPUT,
            Access::ColorAttachment => S::COLOR_ATTACHMENT_OUTPUT,
            Access::DepthAttachment => S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
            Access::TransferRead | Access::TransferWrite => S::ALL_TRANSFER,
            Access::HostRead => S::HOST,
            Access::Handover(_) => S::ALL_COMMANDS,
        }
    }

    pub fn access(self) -> vk::AccessFlags2 {
        use vk::AccessFlags2 as A;
        match self {
            Access::Sampled(_) => A::SHADER_SAMPLED_READ,
            Access::StorageRead(_) => A::SHADER_STORAGE_READ,
            Access::StorageWrite(_) => A::SHADER_STORAGE_WRITE,
            Access::StorageReadWrite(_) => A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
            Access::StorageUpdate(_) => A::SHADER_STORAGE_WRITE,
            Access::UniformRead(_) => A::UNIFORM_READ,
            Access::VertexInput => A::VERTEX_ATTRIBUTE_READ | A::INDEX_READ,
            // Cleared on load: a write, but blending/loads would add READ.
            Access::ColorAttachment => A::COLOR_ATTACHMENT_WRITE,
            Access::DepthAttachment => A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
            Access::TransferRead => A::TRANSFER_READ,
            Access::TransferWrite => A::TRANSFER_WRITE,
            Access::HostRead => A::HOST_READ,
            Access::Handover(_) => A::MEMORY_READ | A::MEMORY_WRITE,
        }
    }

    /// The image layout this access needs (buffers ignore it).
    pub fn layout(self) -> vk::ImageLayout {
        use vk::ImageLayout as L;
        match self {
            Access::Sampled(_) | Access::UniformRead(_) | Access::VertexInput | Access::HostRead => {
                L::READ_ONLY_OPTIMAL
            }
            Access::StorageRead(_)
            | Access::StorageWrite(_)
            | Access::StorageReadWrite(_)
            | Access::StorageUpdate(_) => L::GENERAL,
            // synchronization2's aspect-agnostic layout: no separateDepthStencilLayouts needed.
            Access::ColorAttachment | Access::DepthAttachment => L::ATTACHMENT_OPTIMAL,
            Access::TransferRead => L::TRANSFER_SRC_OPTIMAL,
            Access::TransferWrite => L::TRANSFER_DST_OPTIMAL,
            Access::Handover(layout) => layout,
        }
    }

    /// Whether the access goes through a descriptor (and so takes the next
    /// binding of the step's pipeline).
    pub fn is_descriptor(self) -> bool {
        matches!(
            self,
            Access::Sampled(_)
                | Access::StorageRead(_)
                | Access::StorageWrite(_)
                | Access::StorageReadWrite(_)
                | Access::StorageUpdate(_)
                | Access::UniformRead(_)
        )
    }

    /// The descriptor this access binds a resource as (`None`: not a descriptor).
    pub fn descriptor(self, image: bool) -> Option<DescriptorKind> {
        Some(match self {
            Access::Sampled(_) => DescriptorKind::CombinedImageSampler,
            Access::UniformRead(_) => DescriptorKind::UniformBuffer,
            a if a.is_descriptor() && image => DescriptorKind::StorageImage,
            a if a.is_descriptor() => DescriptorKind::StorageBuffer,
            _ => return None,
        })
    }

    /// Image usage bits an image needs for this access.
    pub fn image_usage(self) -> vk::ImageUsageFlags {
        use vk::ImageUsageFlags as U;
        match self {
            Access::Sampled(_) => U::SAMPLED,
            Access::StorageRead(_)
            | Access::StorageWrite(_)
            | Access::StorageReadWrite(_)
            | Access::StorageUpdate(_) => U::STORAGE,
            Access::ColorAttachment => U::COLOR_ATTACHMENT,
            Access::DepthAttachment => U::DEPTH_STENCIL_ATTACHMENT,
            Access::TransferRead => U::TRANSFER_SRC,
            Access::TransferWrite => U::TRANSFER_DST,
            Access::UniformRead(_) | Access::VertexInput | Access::HostRead | Access::Handover(_) => U::empty(),
        }
    }
}
