//! `tonemap` (compute): HDR → 8-bit sRGB display image. Shader: `tonemap.comp`.

use crate::error::Result;
use crate::gpu::{vk, Bind, BindingKind, Gpu, Pipeline};
use crate::graph::{Access, FrameGraph, Queue, ResourceId, Stage};
use crate::shaders::Shaders;

pub const DISPLAY_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    params: [f32; 4],
    size: [u32; 4],
}

pub struct TonemapPass {
    pipeline: Pipeline,
}

impl TonemapPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        let bindings = [BindingKind::StorageImage, BindingKind::StorageImage];
        let pipeline = Pipeline::compute(
            gpu,
            "tonemap",
            &shaders.get("tonemap.comp")?,
            &bindings,
            std::mem::size_of::<Push>() as u32,
        )?;
        Ok(TonemapPass { pipeline })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, hdr: ResourceId, size: [u32; 2], exposure: f32) -> ResourceId {
        let display = g.transient_image("display", DISPLAY_FORMAT, [size[0], size[1], 1], 1);
        let push = Push { params: [exposure, 0.0, 0.0, 0.0], size: [size[0], size[1], 0, 0] };
        let pipeline = &self.pipeline;
        g.pass("tonemap", Queue::Compute)
            .read(hdr, Access::StorageRead(Stage::Compute))
            .write(display, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds = [Bind::StorageImage(cx.image(hdr), 0), Bind::StorageImage(cx.image(display), 0)];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([size[0], size[1], 1], [8, 8, 1]);
                Ok(())
            });
        display
    }
}
