//! `occupied_box` (compute, one workgroup, before each `cone_trace`): the
//! box of the occupied cells of pyramid level `OCCUPIED_LEVEL`, which holds
//! every occupied level-0 voxel, as a 2×1 image of cell indices. The light
//! cones stop once they leave it for good (`cone_trace.glsl`). Shaders:
//! `occupied_box.comp`, `occupied_box_anisotropic.comp`
//! (`occupied_box.glsl`).

use super::voxel_mips::Pyramid;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, Queue, Stage};
use crate::shaders::Shaders;
use crate::voxel::VoxelMips;

/// Texel 0: the lowest occupied cell, texel 1: the highest (xyz).
pub const BOX_FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;

pub struct OccupiedBoxPass {
    pipeline: Pipeline,
    kind: VoxelMips,
}

impl OccupiedBoxPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders, kind: VoxelMips) -> Result<Self> {
        let name = match kind {
            VoxelMips::Isotropic => "occupied_box.comp",
            VoxelMips::Anisotropic => "occupied_box_anisotropic.comp",
        };
        Ok(OccupiedBoxPass { pipeline: Pipeline::compute(gpu, &shaders.get(name)?)?, kind })
    }

    /// Adds the pass over `pyramid` (fully built); returns the box image.
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, pyramid: Pyramid) -> ImageId {
        assert_eq!(pyramid.kind(), self.kind, "occupied_box was made for the other pyramid");
        let level = match pyramid {
            Pyramid::Isotropic(voxels) => voxels,
            Pyramid::Anisotropic { directional, .. } => directional,
        };
        let lanes = self.pipeline.local_size[0];
        let image = g.transient_image("occupied box", BOX_FORMAT, [2, 1, 1], 1);
        g.pass("occupied_box", Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(level, SamplerKind::Nearest)
            .write(image, Access::StorageWrite(Stage::Compute))
            .dispatch(&[0u32; 0], [lanes, 1, 1]);
        image
    }
}
