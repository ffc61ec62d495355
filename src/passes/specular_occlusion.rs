//! `specular_occlusion` (compute, when a host asks for it): the visibility
//! of each pixel's GGX lobe from the full-resolution visibility tiles, by
//! the sector estimator and by the bent-cone baseline
//! (`occlusion::specular`, its f64 twin). Shader: `specular_occlusion.comp`.

use super::gbuffer::GBuffer;
use super::screen::Screen;
use super::tables::{ConeTable, LightTable};
use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, Stage};
use crate::shaders::Shaders;

crate::push_block! {
    struct Push {
        /// Width, height, sectors N, lights L.
        size: [u32; 4],
        /// The eye; w: every pixel's roughness, or −1: the roughness image's r.
        eye: [f32; 4],
        /// Cones K.
        set: [u32; 4],
        gbuffer: [u32; 4],
    }
}

/// What the pass writes: (sector estimate, bent-cone baseline) per pixel,
/// 1 on the background.
pub const SPECULAR_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;

/// Where a frame's roughness comes from.
#[derive(Clone, Copy, Debug)]
pub enum Roughness {
    /// One perceptual roughness (0..1) for every pixel.
    Constant(f32),
    /// The r channel of an image of the frame's size.
    Image(ImageId),
}

/// One frame's specular occlusion: its inputs and the image it writes.
pub struct SpecularJob<'a> {
    pub gb: GBuffer,
    pub visibility: ImageId,
    pub cones: &'a ConeTable,
    pub lights: &'a LightTable,
    pub roughness: Roughness,
    /// Read where `roughness` is a constant (a sampled image must be bound).
    pub stand_in: ImageId,
    pub eye: glam::Vec3,
    pub screen: Screen,
    pub target: ImageId,
}

pub struct SpecularOcclusionPass {
    pipeline: Pipeline,
}

impl SpecularOcclusionPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(SpecularOcclusionPass { pipeline: Pipeline::compute(gpu, &shaders.get("specular_occlusion.comp")?)? })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, job: SpecularJob<'a>) {
        let size = job.screen.size;
        let (roughness, image) = match job.roughness {
            Roughness::Constant(r) => (r.clamp(0.0, 1.0), job.stand_in),
            Roughness::Image(id) => (-1.0, id),
        };
        let push = Push {
            size: [size[0], size[1], job.cones.sectors, job.lights.count],
            eye: job.eye.extend(roughness).to_array(),
            set: [job.cones.cones, 0, 0, 0],
            gbuffer: job.gb.conventions.push_words(),
        };
        // Same names as the tracer's imports: one resource each in the graph.
        let cones = g.import_buffer("cones", &job.cones.buffer, ImportState::Ready);
        let lights = g.import_buffer("lights", &job.lights.buffer, ImportState::Ready);
        g.pass(PassKey::SpecularOcclusion, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(job.gb.position, SamplerKind::Nearest)
            .sample(job.gb.normal, SamplerKind::Nearest)
            .sample(job.visibility, SamplerKind::Nearest)
            .read(cones, Access::UniformRead(Stage::Compute))
            .read(lights, Access::UniformRead(Stage::Compute))
            .sample(image, SamplerKind::Nearest)
            .write(job.target, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [size[0], size[1], 1]);
    }
}
