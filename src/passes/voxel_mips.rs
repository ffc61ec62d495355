//! `voxel_mips` (compute): every level of the voxel pyramid down to 1³, one
//! step per level so the graph puts a barrier on exactly the level each step
//! reads. Shader: `voxel_mips.comp`.

use crate::error::Result;
use crate::gpu::{Gpu, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, Queue, Stage};
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

pub struct VoxelMipsPass {
    pipeline: Pipeline,
}

impl VoxelMipsPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(VoxelMipsPass { pipeline: Pipeline::compute(gpu, &shaders.get("voxel_mips.comp")?)? })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, grid: VoxelGrid, voxels: ImageId) {
        let levels = grid.mip_levels();
        let mut pass = g.pass("voxel_mips", Queue::Compute);
        for k in 0..levels - 1 {
            if k > 0 {
                pass = pass.next_step();
            }
            let size = (grid.resolution >> (k + 1)).max(1);
            pass = pass
                .pipeline(&self.pipeline)
                .read_mips(voxels, Access::StorageRead(Stage::Compute), k..k + 1)
                .write_mips(voxels, Access::StorageWrite(Stage::Compute), k + 1..k + 2)
                .dispatch(&[size, 0, 0, 0], [size; 3]);
        }
    }
}
