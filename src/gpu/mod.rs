//! The Vulkan layer: every `unsafe` block of the crate lives under here, each
//! with the invariant it relies on. Above this layer, code handles typed
//! wrappers (`Image`, `Buffer`, `Pipeline`) and never calls `ash` directly.

mod clock;
mod commands;
mod context;
mod debug;
mod pipeline;
mod push;
mod record;
pub mod reflect;
mod resources;
mod swapchain;
mod timestamps;

pub use ash::vk;
pub use clock::{monotonic_ns, Calibration};
pub use commands::{download_buffer, upload_buffer, upload_image, FrameSlot};
pub use context::{list_devices, Context, DeviceInfo, Gpu, GpuOptions, HostDevice, WindowHandles};
pub use gpu_allocator::MemoryLocation;
pub use pipeline::{named, Bind, Declared, DescriptorArena, GraphicsDesc, Pipeline, Spirv};
pub use push::{check_push_layout, PushBlock, PushField};
pub use record::{ColorTarget, Recorder};
pub use reflect::{DescriptorKind, PushMember, ReflectedBinding};
pub use resources::{format_aspects, Buffer, Image, ImageDesc, SamplerKind};
pub use swapchain::{Acquired, Swapchain};
pub use timestamps::TimestampPool;
