//! `upsample` (compute): the visibility tiles from the trace resolution to
//! full resolution, bilinear × depth × normal weights with a nearest-depth
//! fallback (see the shader's header). Absent at trace-scale 1.
//! Shader: `upsample.comp`.

use super::cone_trace::{TraceInputs, VISIBILITY_FORMAT};
use super::gbuffer::GBuffer;
use crate::error::Result;
use crate::gpu::{Bind, BindingKind, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, Queue, ResourceId, Stage};
use crate::shaders::Shaders;

/// Depth similarity scale: a trace sample whose position lies this fraction
/// of the view distance off the pixel's tangent plane gets weight e⁻¹.
pub const DEPTH_SIGMA: f32 = 0.02;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    eye: [f32; 4],
    size: [u32; 4],
    set: [u32; 4],
}

pub struct UpsamplePass {
    pipeline: Pipeline,
}

impl UpsamplePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        use BindingKind::*;
        let pipeline = Pipeline::compute(
            gpu,
            "upsample",
            &shaders.get("upsample.comp")?,
            &[SampledImage, SampledImage, SampledImage, SampledImage, SampledImage, StorageImage],
            std::mem::size_of::<Push>() as u32,
        )?;
        Ok(UpsamplePass { pipeline })
    }

    /// Full-resolution tiles from `vis` (trace resolution); at factor 1 the
    /// trace already is full resolution and no pass is added.
    #[allow(clippy::too_many_arguments)]
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        trace: TraceInputs,
        vis: ResourceId,
        tiles: u32,
        eye: glam::Vec3,
        full: [u32; 2],
    ) -> ResourceId {
        if trace.factor == 1 {
            g.skip("upsample", "trace-scale 1: visibility is traced at full resolution");
            return vis;
        }
        let out = g.transient_image("visibility", VISIBILITY_FORMAT, [full[0], full[1] * tiles, 1], 1);
        let push = Push {
            eye: eye.extend(DEPTH_SIGMA).to_array(),
            size: [trace.size[0], trace.size[1], full[0], full[1]],
            set: [tiles, trace.factor, 0, 0],
        };
        let pipeline = &self.pipeline;
        let sampled = Access::Sampled(Stage::Compute);
        g.pass("upsample", Queue::Compute)
            .read(gb.position, sampled)
            .read(gb.normal, sampled)
            .read(trace.position, sampled)
            .read(trace.normal, sampled)
            .read(vis, sampled)
            .write(out, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let nearest = |id| Bind::Sampled(cx.image(id), SamplerKind::Nearest);
                let binds = [
                    nearest(gb.position),
                    nearest(gb.normal),
                    nearest(trace.position),
                    nearest(trace.normal),
                    nearest(vis),
                    Bind::StorageImage(cx.image(out), 0),
                ];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([full[0], full[1], 1], [8, 8, 1]);
                Ok(())
            });
        out
    }
}
