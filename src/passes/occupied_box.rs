//! `occupied_box` (compute, one workgroup, before each `cone_trace`): the
//! box of the occupied cells of pyramid level `OCCUPIED_LEVEL`, which holds
//! every occupied level-0 voxel, as a 2×1 image of its corners in voxel
//! units. The light cones stop once they leave it for good
//! (`cone_trace.glsl`); a frame without light cones gets the whole grid
//! without a scan. Shaders:
//! `occupied_box.comp`, `occupied_box_anisotropic.comp`
//! (`occupied_box.glsl`).

use super::voxel_mips::Pyramid;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, Queue, Stage};
use crate::shaders::Shaders;
use crate::voxel::VoxelMips;

/// Texel 0: the box's low corner, texel 1: its high one (xyz, voxel units).
pub const BOX_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    /// x: 1 to scan the pyramid, 0 for the whole grid.
    mode: [u32; 4],
}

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
    /// Without `lights` (no light cone reads it) the box is the whole grid,
    /// found without reading the pyramid.
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, pyramid: Pyramid, lights: bool) -> ImageId {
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
            .dispatch(&Push { mode: [lights as u32, 0, 0, 0] }, [lanes, 1, 1]);
        image
    }
}
