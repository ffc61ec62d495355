//! `upsample` (compute): the visibility tiles from the trace resolution to
//! full resolution, bilinear × depth × normal weights with a nearest-depth
//! fallback (see the shader's header). Absent at trace-scale 1.
//! Shader: `upsample.comp`.

use super::cone_trace::VISIBILITY_FORMAT;
use super::gbuffer::GBuffer;
use super::screen::Screen;
use super::tables::TraceInputs;
use crate::error::Result;
use crate::gpu::{Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::shaders::Shaders;

/// Depth similarity scale: a trace sample whose position lies this fraction
/// of the view distance off the pixel's tangent plane gets weight e⁻¹.
pub const DEPTH_SIGMA: f32 = 0.02;

crate::push_block! {
    struct Push {
        eye: [f32; 4],
        size: [u32; 4],
        set: [u32; 4],
        gbuffer: [u32; 4],
    }
}

pub struct UpsamplePass {
    pipeline: Pipeline,
}

impl UpsamplePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(UpsamplePass { pipeline: Pipeline::compute(gpu, &shaders.get("upsample.comp")?)? })
    }

    /// Full-resolution tiles from `vis` (trace resolution); at factor 1 the
    /// trace already is full resolution and no pass is added.
    #[allow(clippy::too_many_arguments)]
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        trace: TraceInputs,
        vis: ImageId,
        tiles: u32,
        eye: glam::Vec3,
        screen: Screen,
    ) -> ImageId {
        let full = screen.size;
        if trace.factor == 1 {
            g.skip(PassKey::Upsample, "trace-scale 1: visibility is traced at full resolution");
            return vis;
        }
        let out = g.transient_image("visibility", VISIBILITY_FORMAT, screen.extent(tiles), 1);
        let push = Push {
            eye: eye.extend(DEPTH_SIGMA).to_array(),
            size: [trace.screen.size[0], trace.screen.size[1], full[0], full[1]],
            set: [tiles, trace.factor, 0, 0],
            gbuffer: gb.conventions.push_words(),
        };
        g.pass(PassKey::Upsample, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(gb.position, SamplerKind::Nearest)
            .sample(gb.normal, SamplerKind::Nearest)
            .sample(trace.position, SamplerKind::Nearest)
            .sample(trace.normal, SamplerKind::Nearest)
            .sample(vis, SamplerKind::Nearest)
            .write(out, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [full[0], full[1], 1]);
        out
    }
}
