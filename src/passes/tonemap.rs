//! `tonemap` (compute): HDR → 8-bit sRGB display image. Shader: `tonemap.comp`.

use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::shaders::Shaders;

pub const DISPLAY_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

crate::push_block! {
    struct Push {
        params: [f32; 4],
        size: [u32; 4],
    }
}

pub struct TonemapPass {
    pipeline: Pipeline,
}

impl TonemapPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(TonemapPass { pipeline: Pipeline::compute(gpu, &shaders.get("tonemap.comp")?)? })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, hdr: ImageId, size: [u32; 2], exposure: f32) -> ImageId {
        let display = g.transient_image("display", DISPLAY_FORMAT, [size[0], size[1], 1], 1);
        let push = Push { params: [exposure, 0.0, 0.0, 0.0], size: [size[0], size[1], 0, 0] };
        g.pass(PassKey::Tonemap, Queue::Compute)
            .pipeline(&self.pipeline)
            .read(hdr, Access::StorageRead(Stage::Compute))
            .binding("hdr")
            .write(display, Access::StorageWrite(Stage::Compute))
            .binding("display")
            .dispatch(&push, [size[0], size[1], 1]);
        display
    }
}
