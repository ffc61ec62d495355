//! `voxel_mips` (compute): every level of the voxel pyramid down to 1³, one
//! step per level so the graph puts a barrier on exactly the level each step
//! reads. Shader: `voxel_mips.comp`.

use crate::error::Result;
use crate::gpu::{Bind, BindingKind, Gpu, Pipeline};
use crate::graph::{Access, FrameGraph, Queue, ResourceId, Stage};
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

pub struct VoxelMipsPass {
    pipeline: Pipeline,
}

impl VoxelMipsPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        let bindings = [BindingKind::StorageImage, BindingKind::StorageImage];
        Ok(VoxelMipsPass {
            pipeline: Pipeline::compute(gpu, "voxel_mips", &shaders.get("voxel_mips.comp")?, &bindings, 16)?,
        })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, grid: VoxelGrid, voxels: ResourceId) {
        let levels = grid.mip_levels();
        let mut pass = g.pass("voxel_mips", Queue::Compute);
        for k in 0..levels - 1 {
            if k > 0 {
                pass = pass.next_step();
            }
            let size = (grid.resolution >> (k + 1)).max(1);
            let pipeline = &self.pipeline;
            pass = pass
                .read_mips(voxels, Access::StorageRead(Stage::Compute), k..k + 1)
                .write_mips(voxels, Access::StorageWrite(Stage::Compute), k + 1..k + 2)
                .record(move |cx| {
                    let image = cx.image(voxels);
                    let push = [size, 0, 0, 0];
                    cx.rec.bind(
                        pipeline,
                        &[Bind::StorageImage(image, k), Bind::StorageImage(image, k + 1)],
                        bytemuck::bytes_of(&push),
                    )?;
                    cx.rec.dispatch_cover([size; 3], [4, 4, 4]);
                    Ok(())
                });
        }
    }
}
