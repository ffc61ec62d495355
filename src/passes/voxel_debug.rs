//! `voxel_debug` (compute, `--debug-view voxels`): ray-marches one level of
//! the voxel pyramid so a person can look at what was voxelized (the
//! anisotropic pyramid's levels show their most opaque direction).
//! Shader: `voxel_debug.comp`.

use crate::camera::View;
use crate::error::Result;
use crate::gpu::{Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::passes::resolve::HDR_FORMAT;
use crate::passes::voxel_mips::Pyramid;
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

crate::push_block! {
    struct Push {
        inv_view_proj: [f32; 16],
        eye: [f32; 4],
        grid: [f32; 4],
        size: [u32; 4],
    }
}

pub struct VoxelDebugPass {
    pipeline: Pipeline,
}

impl VoxelDebugPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(VoxelDebugPass { pipeline: Pipeline::compute(gpu, &shaders.get("voxel_debug.comp")?)? })
    }

    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        pyramid: Pyramid,
        grid: VoxelGrid,
        level: u32,
        view: View,
        size: [u32; 2],
    ) -> ImageId {
        let hdr = g.transient_image("voxel view", HDR_FORMAT, [size[0], size[1], 1], 1);
        let level = level.min(grid.mip_levels() - 1);
        // The image holding the level, its mip there, and that image's mip-0 size.
        // The extinction levels also need their cell side to show opacity.
        let (image, mip, r0, cell) = match pyramid {
            Pyramid::Anisotropic { directional, .. } if level > 0 => {
                (directional, level, grid.resolution, (1u32 << level) as f32)
            }
            p => (p.level0(), level, grid.resolution, 0.0),
        };
        let inv = view.view_proj.inverse();
        let push = Push {
            inv_view_proj: inv.to_cols_array(),
            eye: view.eye.extend(cell).to_array(),
            grid: [grid.origin[0], grid.origin[1], grid.origin[2], grid.voxel_size],
            size: [size[0], size[1], mip, r0],
        };
        g.pass(PassKey::VoxelDebug, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(image, SamplerKind::Nearest)
            .write(hdr, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [size[0], size[1], 1]);
        hdr
    }
}
