//! `voxel_debug` (compute, `--debug-view voxels`): ray-marches one level of
//! the voxel pyramid so a person can look at what was voxelized.
//! Shader: `voxel_debug.comp`.

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::{Bind, BindingKind, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, Queue, ResourceId, Stage};
use crate::passes::resolve::HDR_FORMAT;
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    inv_view_proj: [f32; 16],
    eye: [f32; 4],
    grid: [f32; 4],
    size: [u32; 4],
}

pub struct VoxelDebugPass {
    pipeline: Pipeline,
}

impl VoxelDebugPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        let bindings = [BindingKind::SampledImage, BindingKind::StorageImage];
        let code = shaders.get("voxel_debug.comp")?;
        Ok(VoxelDebugPass {
            pipeline: Pipeline::compute(gpu, "voxel_debug", &code, &bindings, std::mem::size_of::<Push>() as u32)?,
        })
    }

    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        voxels: ResourceId,
        grid: VoxelGrid,
        level: u32,
        camera: &Camera,
        size: [u32; 2],
    ) -> ResourceId {
        let hdr = g.transient_image("voxel view", HDR_FORMAT, [size[0], size[1], 1], 1);
        let inv = camera.view_proj(size[0] as f32 / size[1] as f32).inverse();
        let push = Push {
            inv_view_proj: inv.to_cols_array(),
            eye: camera.eye.extend(1.0).to_array(),
            grid: [grid.origin[0], grid.origin[1], grid.origin[2], grid.voxel_size],
            size: [size[0], size[1], level.min(grid.mip_levels() - 1), grid.resolution],
        };
        let pipeline = &self.pipeline;
        g.pass("voxel_debug", Queue::Compute)
            .read(voxels, Access::Sampled(Stage::Compute))
            .write(hdr, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds =
                    [Bind::Sampled(cx.image(voxels), SamplerKind::Nearest), Bind::StorageImage(cx.image(hdr), 0)];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([size[0], size[1], 1], [8, 8, 1]);
                Ok(())
            });
        hdr
    }
}
