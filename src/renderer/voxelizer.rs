//! Voxelizes a scene on the GPU outside the renderer (the `dirocc voxelize`
//! command and the tests): one frame graph with `voxel_clear`, `voxelize`,
//! `voxel_mips` and a readback of every level.

use crate::error::{Error, Result};
use crate::gpu::{upload_image, vk, Buffer, Gpu, MemoryLocation};
use crate::graph::{FrameGraph, ImageId, ImportState, ResourceKey, ResourceStates};
use crate::passes::readback;
use crate::passes::voxel_mips::{Pyramid, VoxelMipsPass};
use crate::passes::voxelize::{full_coverage, Level0, VoxelizeJob, VoxelizePass, VoxelizerChoice};
use crate::profile::FrameTiming;
use crate::scene::Scene;
use crate::scene_gpu::{HostGeometry, SceneGpu};
use crate::shaders::Shaders;
use crate::voxel::{VoxelGrid, VoxelMips};

pub struct GpuVoxels {
    pub grid: VoxelGrid,
    /// Which conservative rasterization ran (never `Auto`).
    pub voxelizer: VoxelizerChoice,
    /// Every level, `[z][y][x]` unorm8 (level 0: 0 or 255).
    pub levels: Vec<Vec<u8>>,
    /// Level 0's face coverage, `[z][y][x]`, packed
    /// (`passes::voxelize::COVERAGE_FORMAT`; `voxel::coverage::unpack`).
    pub coverage: Vec<u32>,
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
    voxelize_scene_gpu(gpu, shaders, &SceneGpu::upload(gpu, scene)?, grid, choice)
}

/// The same for a host's buffers, in any of their layouts and formats.
pub fn voxelize_host_on_gpu(
    gpu: &Gpu,
    shaders: &Shaders,
    geometry: &HostGeometry,
    grid: VoxelGrid,
    choice: VoxelizerChoice,
) -> Result<GpuVoxels> {
    voxelize_scene_gpu(gpu, shaders, &SceneGpu::from_host(gpu, geometry)?, grid, choice)
}

fn voxelize_scene_gpu(
    gpu: &Gpu,
    shaders: &Shaders,
    scene_gpu: &SceneGpu,
    grid: VoxelGrid,
    choice: VoxelizerChoice,
) -> Result<GpuVoxels> {
    let layout = (scene_gpu.position_offset, scene_gpu.position_format);
    let voxelize = VoxelizePass::new(gpu, shaders, choice, scene_gpu.vertex_stride, layout)?;
    let mips = VoxelMipsPass::new(gpu, shaders, VoxelMips::Isotropic)?;
    let image = VoxelizePass::create_volume(gpu, &grid, grid.mip_levels())?;
    let coverage_image = VoxelizePass::create_coverage(gpu, &grid)?;
    let buffers = level_buffers(gpu, ResourceKey::Voxels.name(), &grid, 0..grid.mip_levels(), 1)?;
    let coverage_buffer = level_buffers(gpu, ResourceKey::VoxelCoverage.name(), &grid, 0..1, 4)?;
    let states = ResourceStates::default();
    let mut g = FrameGraph::new();
    let voxels = g.import_image(ResourceKey::Voxels.name(), &image, ImportState::Undefined);
    let coverage = g.import_image(ResourceKey::VoxelCoverage.name(), &coverage_image, ImportState::Undefined);
    let ids = scene_gpu.import(&mut g, crate::graph::ImportState::Ready);
    voxelize.add(&mut g, scene_gpu, ids, grid, Level0 { voxels, coverage }, VoxelizeJob::full(scene_gpu, &grid));
    mips.add(&mut g, grid, Pyramid::Isotropic(voxels), None);
    let mut copies = level_copies(voxels, 0, &buffers);
    copies.extend(level_copies(coverage, 0, &coverage_buffer));
    readback::add(&mut g, &states, copies);
    let done = g.run_once(gpu)?;
    let levels = buffers.iter().map(|(b, bytes)| b.read().map(|d| d[..*bytes].to_vec())).collect::<Result<_>>()?;
    let (b, bytes) = &coverage_buffer[0];
    let coverage = bytemuck::pod_collect_to_vec::<u8, u32>(&b.read()?[..*bytes]);
    Ok(GpuVoxels { grid, voxelizer: voxelize.kind, levels, coverage, timing: done })
}

/// One readback buffer per level `first..` of a pyramid image, with the
/// bytes each level holds (buffers are at least 4 bytes; the 1³ level of
/// the R8 image holds one).
/// Readback buffers for mips `levels` of an image over `grid` with `texel` bytes per voxel.
fn level_buffers(
    gpu: &Gpu,
    what: &str,
    grid: &VoxelGrid,
    levels: std::ops::Range<u32>,
    texel: u64,
) -> Result<Vec<(Buffer, usize)>> {
    levels
        .map(|k| {
            let r = (grid.resolution >> k).max(1) as u64;
            let bytes = r * r * r * texel;
            let usage = vk::BufferUsageFlags::TRANSFER_DST;
            let b = Buffer::new(gpu, &format!("{what} readback {k}"), bytes.max(4), usage, MemoryLocation::GpuToCpu)?;
            Ok((b, bytes as usize))
        })
        .collect()
}

/// The copies of mips `first`.. of `image` into `buffers`.
fn level_copies(image: ImageId, first: u32, buffers: &[(Buffer, usize)]) -> Vec<readback::Copy<'_>> {
    buffers
        .iter()
        .zip(first..)
        .map(|((b, _), mip)| readback::Copy { image, mip, buffer: b, name: b.name.clone() })
        .collect()
}

/// Levels 1.. of the anisotropic pyramid the GPU builds from a level-0
/// occupancy (`[z][y][x]`, non-zero = occupied) with optical depth `depth`
/// per occupied voxel (extinction per voxel along x, y, z per level):
/// the tests' way to feed `voxel_mips` grids no scene makes. An occupied
/// voxel is wholly covered along every axis, so level 0 holds `depth` there.
pub fn directional_on_gpu(
    gpu: &Gpu,
    shaders: &Shaders,
    occupancy: &[u8],
    resolution: u32,
    depth: f32,
) -> Result<(Vec<Vec<[f32; 3]>>, FrameTiming)> {
    let full = full_coverage();
    let packed: Vec<u32> = occupancy.iter().map(|&o| if o != 0 { full } else { 0 }).collect();
    let (mut levels, done) = directional_from_coverage_on_gpu(gpu, shaders, &packed, resolution, depth)?;
    levels.remove(0);
    Ok((levels, done))
}

/// Every level, 0.., of the anisotropic pyramid the GPU builds from a
/// level-0 face coverage (`[z][y][x]`, packed as `COVERAGE_FORMAT`).
pub fn directional_from_coverage_on_gpu(
    gpu: &Gpu,
    shaders: &Shaders,
    coverage: &[u32],
    resolution: u32,
    depth: f32,
) -> Result<(Vec<Vec<[f32; 3]>>, FrameTiming)> {
    let grid = VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution };
    if resolution < 2 || !resolution.is_power_of_two() {
        return Err(Error::Invalid(format!("resolution {resolution}: expected a power of two ≥ 2")));
    }
    if coverage.len() != grid.voxel_count() {
        return Err(Error::Invalid(format!("{} voxels for a {resolution}³ grid", coverage.len())));
    }
    let mips = VoxelMipsPass::new(gpu, shaders, VoxelMips::Anisotropic)?;
    // The occupancy is bound but not read by the anisotropic levels.
    let image = VoxelizePass::create_volume(gpu, &grid, 1)?;
    let coverage_image = VoxelizePass::create_coverage(gpu, &grid)?;
    upload_image(gpu, &coverage_image, bytemuck::cast_slice(coverage))?;
    let directional = VoxelMipsPass::create_directional(gpu, &grid)?;
    let buffers = level_buffers(gpu, "directional", &grid, 0..grid.mip_levels(), 8)?;
    let states = ResourceStates::default();
    let mut g = FrameGraph::new();
    let voxels = g.import_image(ResourceKey::Voxels.name(), &image, ImportState::Undefined);
    let coverage = g.import_image(ResourceKey::VoxelCoverage.name(), &coverage_image, ImportState::Ready);
    let dir = g.import_image(ResourceKey::VoxelDirectional.name(), &directional, ImportState::Undefined);
    mips.add(&mut g, grid, Pyramid::Anisotropic { voxels, coverage, directional: dir, depth }, None);
    readback::add(&mut g, &states, level_copies(dir, 0, &buffers));
    let done = g.run_once(gpu)?;
    let levels = buffers
        .iter()
        .map(|(b, bytes)| b.read().map(|d| readback::halves_to_rgb(&d[..*bytes])))
        .collect::<Result<_>>()?;
    Ok((levels, done))
}
