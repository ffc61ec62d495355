//! Voxelizes a scene on the GPU outside the renderer (the `dirocc voxelize`
//! command and the tests): one frame graph with `voxel_clear`, `voxelize`,
//! `voxel_mips` and a readback of every level.

use super::VoxelGrid;
use crate::error::Result;
use crate::gpu::{vk, Buffer, Gpu, MemoryLocation};
use crate::graph::{FrameGraph, ImportState, ResourceStates};
use crate::passes::readback;
use crate::passes::voxel_mips::VoxelMipsPass;
use crate::passes::voxelize::{VoxelizePass, VoxelizerChoice};
use crate::profile::FrameTiming;
use crate::scene::Scene;
use crate::scene_gpu::SceneGpu;
use crate::shaders::Shaders;

pub struct GpuVoxels {
    pub grid: VoxelGrid,
    /// Which conservative rasterization ran (never `Auto`).
    pub voxelizer: VoxelizerChoice,
    /// Every level, `[z][y][x]` unorm8 (level 0: 0 or 255).
    pub levels: Vec<Vec<u8>>,
    pub timing: FrameTiming,
}

impl GpuVoxels {
    /// Level 0 as 0/1 occupancy, the `.npy` and CPU-reference convention.
    pub fn occupancy(&self) -> Vec<u8> {
        self.levels[0].iter().map(|v| (*v != 0) as u8).collect()
    }
}

pub fn voxelize_on_gpu(
    gpu: &Gpu,
    shaders: &Shaders,
    scene: &Scene,
    grid: VoxelGrid,
    choice: VoxelizerChoice,
) -> Result<GpuVoxels> {
    let scene_gpu = SceneGpu::upload(gpu, scene)?;
    let voxelize = VoxelizePass::new(gpu, shaders, choice, 24, 0)?;
    let mips = VoxelMipsPass::new(gpu, shaders)?;
    let image = VoxelizePass::create_volume(gpu, &grid)?;
    let buffers: Vec<Buffer> = (0..grid.mip_levels())
        .map(|k| {
            let r = (grid.resolution >> k).max(1) as u64;
            Buffer::new(
                gpu,
                &format!("voxels readback {k}"),
                r * r * r,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )
        })
        .collect::<Result<_>>()?;
    let states = ResourceStates::default();
    let mut g = FrameGraph::new();
    let voxels = g.import_image("voxels", &image, ImportState::Undefined);
    let ids = scene_gpu.import(&mut g);
    voxelize.add(&mut g, &scene_gpu, ids, grid, voxels);
    mips.add(&mut g, grid, voxels);
    let copies = buffers
        .iter()
        .enumerate()
        .map(|(k, b)| readback::Copy { image: voxels, mip: k as u32, buffer: b, name: b.name.clone() })
        .collect();
    readback::add(&mut g, &states, copies);
    let done = g.run_once(gpu)?;
    let levels = buffers
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let r = (grid.resolution >> k).max(1) as usize;
            // Buffers are at least 4 bytes; the 1³ level holds one.
            b.read().map(|d| d[..r * r * r].to_vec())
        })
        .collect::<Result<_>>()?;
    Ok(GpuVoxels { grid, voxelizer: voxelize.kind, levels, timing: done })
}
