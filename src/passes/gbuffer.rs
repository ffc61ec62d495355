//! `gbuffer` (raster): depth, world normal, albedo and world position at
//! full resolution. The position is written, not reconstructed from depth:
//! with the near plane at 1e-3 of the target distance, unprojecting an f32
//! depth loses ~1e-4 of the distance (a few hundredths of a voxel), and the
//! cone tracer's start point would wobble by that much.
//! Shaders: `gbuffer.vert`, `gbuffer.frag`.

use super::gbuffer_conventions::GBufferConventions;
use crate::camera::View;
use crate::error::Result;
use crate::gpu::{vk, ColorTarget, Gpu, GraphicsDesc, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::scene_gpu::{SceneGpu, SceneResources};
use crate::shaders::Shaders;

pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
pub const NORMAL_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const ALBEDO_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// xyz world position, w = 1 on geometry (0 where cleared: background).
pub const POSITION_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

crate::push_block! {
    struct Push {
        view_proj: [f32; 16],
        eye: [f32; 4],
        instance: [u32; 4],
    }
}
const _: () = assert!(std::mem::size_of::<Push>() == 96);

pub struct GBufferPass {
    pipeline: Pipeline,
}

#[derive(Clone, Copy, Debug)]
pub struct GBuffer {
    pub depth: ImageId,
    pub normal: ImageId,
    pub albedo: ImageId,
    pub position: ImageId,
    /// How `depth` and `normal` are encoded (this pass's: the default).
    pub conventions: GBufferConventions,
}

impl GBufferPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        let vert = shaders.get("gbuffer.vert")?;
        let frag = shaders.get("gbuffer.frag")?;
        let desc = GraphicsDesc {
            vertex: &vert,
            fragment: &frag,
            geometry: None,
            vertex_stride: 24,
            attributes: &[(0, vk::Format::R32G32B32_SFLOAT, 0), (1, vk::Format::R32G32B32_SFLOAT, 12)],
            color_formats: &[NORMAL_FORMAT, ALBEDO_FORMAT, POSITION_FORMAT],
            depth_format: Some(DEPTH_FORMAT),
            // Two-sided: thin walls and planes are seen from both sides.
            cull: vk::CullModeFlags::NONE,
            conservative: None,
        };
        let pipeline = Pipeline::graphics(gpu, PassKey::Gbuffer.name(), &desc)?;
        Ok(GBufferPass { pipeline })
    }

    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        scene: &'a SceneGpu,
        ids: SceneResources,
        view: View,
        size: [u32; 2],
    ) -> GBuffer {
        let extent = [size[0], size[1], 1];
        let out = GBuffer {
            depth: g.transient_image("depth", DEPTH_FORMAT, extent, 1),
            normal: g.transient_image("normal", NORMAL_FORMAT, extent, 1),
            albedo: g.transient_image("albedo", ALBEDO_FORMAT, extent, 1),
            position: g.transient_image("position", POSITION_FORMAT, extent, 1),
            conventions: GBufferConventions::default(),
        };
        let SceneResources { vertices, indices, instances } = ids;
        let view_proj = view.view_proj;
        let eye = view.eye.extend(1.0).to_array();
        g.pass(PassKey::Gbuffer, Queue::Graphics)
            .pipeline(&self.pipeline)
            .push_constants::<Push>()
            .read(vertices, Access::VertexInput)
            .read(indices, Access::VertexInput)
            .read(instances, Access::StorageRead(Stage::Vertex))
            .write(out.depth, Access::DepthAttachment)
            .write(out.normal, Access::ColorAttachment)
            .write(out.albedo, Access::ColorAttachment)
            .write(out.position, Access::ColorAttachment)
            .record(move |cx| {
                let colors = [
                    ColorTarget { image: cx.image(out.normal), clear: [0.0; 4] },
                    ColorTarget { image: cx.image(out.albedo), clear: [0.0; 4] },
                    ColorTarget { image: cx.image(out.position), clear: [0.0; 4] },
                ];
                let depth = cx.image(out.depth);
                let (vb, ib) = (cx.buffer(vertices), cx.buffer(indices));
                let mut push = Push { view_proj: view_proj.to_cols_array(), eye, instance: [0; 4] };
                cx.rec.begin_rendering(&colors, Some(depth));
                cx.bind(&push)?;
                cx.rec.bind_geometry(vb, ib, vk::IndexType::UINT32);
                for d in &scene.draws {
                    push.instance[0] = d.instance;
                    cx.push(&push)?;
                    cx.rec.draw_indexed(d.index_count, d.first_index, d.vertex_offset);
                }
                cx.rec.end_rendering();
                Ok(())
            });
        out
    }
}
