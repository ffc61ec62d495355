//! `gbuffer_downsample` (compute): position and normal at the trace resolution,
//! one full-resolution pixel kept per block — the nearest (see the shader's
//! header for why). Shader: `gbuffer_downsample.comp`.

use super::gbuffer::GBuffer;
use super::gbuffer_conventions::NormalEncoding;
use super::screen::Screen;
use super::tables::TraceInputs;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, PassKey, Queue, Stage};
use crate::shaders::Shaders;

/// xyz world position, w = 1 on geometry.
pub const TRACE_POSITION_FORMAT: vk::Format = super::gbuffer::POSITION_FORMAT;
/// xyz normal, w = 1 on geometry (the G-buffer normal's convention).
pub const TRACE_NORMAL_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

/// `--trace-scale` values: trace pixels per full pixel, per axis, and the
/// block size each stands for.
pub const TRACE_SCALES: [(f32, u32); 3] = [(1.0, 1), (0.5, 2), (0.25, 4)];

pub fn trace_factor(scale: f32) -> std::result::Result<u32, String> {
    TRACE_SCALES
        .iter()
        .find(|(s, _)| (*s - scale).abs() < 1e-6)
        .map(|(_, f)| *f)
        .ok_or_else(|| format!("--trace-scale {scale}: expected one of 1, 0.5, 0.25"))
}

pub fn trace_size(full: [u32; 2], factor: u32) -> [u32; 2] {
    [full[0].div_ceil(factor), full[1].div_ceil(factor)]
}

crate::push_block! {
    struct Push {
        /// Trace width, height; full width, height.
        size: [u32; 4],
        factor: [u32; 4],
        gbuffer: [u32; 4],
        /// xyz: the eye, which "nearest" is measured from.
        eye: [f32; 4],
    }
}

pub struct GBufferDownsamplePass {
    pipeline: Pipeline,
}

impl GBufferDownsamplePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(GBufferDownsamplePass { pipeline: Pipeline::compute(gpu, &shaders.get("gbuffer_downsample.comp")?)? })
    }

    /// The trace inputs at `factor` (1: the G-buffer itself, no pass, when
    /// its normals are float xyz as the tracer reads them; else the pass
    /// decodes them at full resolution).
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        eye: glam::Vec3,
        screen: Screen,
        factor: u32,
    ) -> TraceInputs {
        let full = screen.size;
        if factor == 1 && gb.conventions.normal == NormalEncoding::default() {
            g.skip(PassKey::GbufferDownsample, "trace-scale 1: the cone tracer reads the G-buffer itself");
            return TraceInputs { position: gb.position, normal: gb.normal, screen, factor };
        }
        let trace = screen.scaled(factor);
        let size = trace.size;
        let position = g.transient_image("trace position", TRACE_POSITION_FORMAT, trace.extent(1), 1);
        let normal = g.transient_image("trace normal", TRACE_NORMAL_FORMAT, trace.extent(1), 1);
        let push = Push {
            size: [size[0], size[1], full[0], full[1]],
            factor: [factor, 0, 0, 0],
            gbuffer: gb.conventions.push_words(),
            eye: eye.extend(0.0).to_array(),
        };
        let write = Access::StorageWrite(Stage::Compute);
        g.pass(PassKey::GbufferDownsample, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(gb.depth, SamplerKind::Nearest)
            .sample(gb.normal, SamplerKind::Nearest)
            .sample(gb.position, SamplerKind::Nearest)
            .write(position, write)
            .write(normal, write)
            .dispatch(&push, [size[0], size[1], 1]);
        TraceInputs { position, normal, screen: trace, factor }
    }
}
