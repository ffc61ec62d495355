//! `env_irradiance` (compute, only when the environment changed): the classic
//! irradiance map E(n) = ∫ L(l) max(n·l, 0) dl as a lat-long RGBA32F image.
//! Shaders: `env_irradiance.comp`, `env_irradiance_probe.comp`, both built on
//! `irradiance_integrate.glsl`.
//!
//! fp32 throughout: a 1e6 texel times a solid angle stays far inside f32's
//! range, whereas half floats would overflow at 65504.

use super::env_tables::EnvTables;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Image, ImageDesc, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, ResourceKey, ResourceStates, Stage};
use crate::shaders::Shaders;

/// Irradiance map size. E(n) is a cosine convolution, smooth except at the
/// horizon of a sun, so 128×64 bilinear texels keep the lookup error of real
/// HDRIs near 1e-3 of E (measured in tests/irradiance.rs) while the
/// prefilter stays well under a second on lavapipe.
pub const MAP_SIZE: [u32; 2] = [128, 64];

pub struct EnvIrradiancePass {
    map_pipeline: Pipeline,
    probe_pipeline: Pipeline,
}

impl EnvIrradiancePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(EnvIrradiancePass {
            map_pipeline: Pipeline::compute(gpu, &shaders.get("env_irradiance.comp")?)?,
            probe_pipeline: Pipeline::compute(gpu, &shaders.get("env_irradiance_probe.comp")?)?,
        })
    }

    pub fn create_map(gpu: &Gpu) -> Result<Image> {
        let usage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED;
        Image::new(
            gpu,
            "irradiance map",
            ImageDesc::d2(vk::Format::R32G32B32A32_SFLOAT, MAP_SIZE[0], MAP_SIZE[1], usage),
        )
    }

    /// Adds the prefilter writing `map` (an imported, persistent image).
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, env: &'a EnvTables, states: &ResourceStates, map: ImageId) {
        let [blocks, angles, weighted, _, _] = env.import(g, states);
        let push = env.push(MAP_SIZE, 0, [0, 0, 0]);
        let read = Access::StorageRead(Stage::Compute);
        g.pass(PassKey::EnvIrradiance, Queue::Compute)
            .pipeline(&self.map_pipeline)
            .read(blocks, read)
            .read(angles, read)
            .read(weighted, read)
            .write(map, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [MAP_SIZE[0], MAP_SIZE[1], 1]);
    }

    /// Prefilters the classic map in a frame of its own, leaving it ready to
    /// sample (for probes and exports outside the renderer).
    pub fn render_map(&self, gpu: &Gpu, env: &EnvTables) -> Result<Image> {
        let image = Self::create_map(gpu)?;
        let mut g = FrameGraph::new();
        let map = g.import_image(ResourceKey::IrradianceMap.name(), &image, ImportState::Undefined);
        self.add(&mut g, env, &ResourceStates::default(), map);
        g.release(map, Access::Sampled(Stage::Compute));
        g.run_once(gpu)?;
        Ok(image)
    }

    /// Evaluates the GPU integral at arbitrary world normals (one-off submit).
    pub fn probe(&self, gpu: &Gpu, env: &EnvTables, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        let push = env.push(MAP_SIZE, normals.len() as u32, [0, 0, 0]);
        let binds = env.table_binds();
        super::probe::run(gpu, &self.probe_pipeline, &binds, &push, normals)
    }
}
