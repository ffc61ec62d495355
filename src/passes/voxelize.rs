//! `voxel_clear` (transfer) and `voxelize` (raster, conservative): surface
//! occupancy of the scene in level 0 of the voxel image and the face
//! coverage beside it (each triangle clipped to each voxel it touches,
//! src/voxel/coverage.rs); or, after objects moved, a clear and a
//! voxelization clipped to the boxes they changed.
//! Shaders: `voxelize.vert`, `voxelize.geom`, `voxelize.frag` (+ `voxel_common.glsl`),
//! `voxel_clear_box.comp`.
//!
//! Storage: R8_UNORM, 16 MiB at 256³. Occupancy is binary at level 0, and the
//! mips hold coverage fractions that the cone tracer filters trilinearly, so
//! unorm (sampleable, filterable) beats a uint format; 8 bits are plenty for
//! an opacity that the mips average (rounding error ≤ 1/510 per level).

use crate::error::{Error, Result};
use crate::gpu::{vk, Gpu, GraphicsDesc, Image, ImageDesc, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, ResourceKey, Stage};
use crate::scene_gpu::{PositionFormat, SceneGpu, SceneResources};
use crate::shaders::Shaders;
use crate::voxel::region::VoxelBox;
use crate::voxel::VoxelGrid;

pub const VOXEL_FORMAT: vk::Format = vk::Format::R8_UNORM;

/// Level 0's face coverage: per voxel, the fraction of its face along x, y
/// and z that the triangles inside it cover, summed over triangles in
/// 8-bit fields (x, y, z from bit 0) of `COVERAGE_SCALE` per unit, and in
/// bits 24 + 2a (+ 1) whether a piece's normal pointed + (−) along axis a;
/// 4 B per voxel, 64 MiB at 256³. Atomics need a 32-bit integer format.
pub const COVERAGE_FORMAT: vk::Format = vk::Format::R32_UINT;

/// Units of coverage per unit of a voxel face in `COVERAGE_FORMAT`'s fields
/// (`voxelize.frag` and `voxel_mips_directional_first.comp` read it from
/// the shader constants).
pub const COVERAGE_SCALE: u32 = crate::shader_constants::COVERAGE_SCALE;

/// A voxel wholly covered along x, y and z, packed.
pub fn full_coverage() -> u32 {
    COVERAGE_SCALE | COVERAGE_SCALE << 8 | COVERAGE_SCALE << 16
}

/// Where a voxelization writes: the occupancy image's level 0 and the
/// coverage image.
#[derive(Clone, Copy, Debug)]
pub struct Level0 {
    pub voxels: ImageId,
    pub coverage: ImageId,
}

/// `--voxelizer`: how conservative rasterization is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "lowercase"))]
pub enum VoxelizerChoice {
    /// Hardware when the device has VK_EXT_conservative_rasterization, else emulated.
    #[default]
    Auto,
    /// VK_EXT_conservative_rasterization, overestimating.
    Hardware,
    /// Geometry-shader triangle expansion + fragment clipping (any device).
    Emulated,
}

crate::push_block! {
    struct Push {
        grid: [f32; 4],
        params: [u32; 4],
        clip_min: [u32; 4],
        clip_max: [u32; 4],
    }
}

crate::push_block! {
    /// `voxel_clear_box.comp`'s (and the mips') box.
    pub(crate) struct BoxPush {
        /// xyz: the first texel.
        pub box_min: [u32; 4],
        /// xyz: one past the last.
        pub box_max: [u32; 4],
    }
}

impl BoxPush {
    pub(crate) fn of(b: &VoxelBox) -> BoxPush {
        BoxPush { box_min: [b.min[0], b.min[1], b.min[2], 0], box_max: [b.max[0], b.max[1], b.max[2], 0] }
    }
}

pub struct VoxelizePass {
    pipeline: Pipeline,
    /// Zeroes the boxes moved objects may have changed.
    clear_box: Pipeline,
    /// `Hardware` or `Emulated`, never `Auto`.
    pub kind: VoxelizerChoice,
}

impl VoxelizePass {
    /// For vertices of `vertex_stride` bytes with the position at
    /// `position_offset` in `position_format` (dirocc's own scene upload:
    /// 24, 0, f32×3).
    pub fn new(
        gpu: &Gpu,
        shaders: &Shaders,
        choice: VoxelizerChoice,
        vertex_stride: u32,
        (position_offset, position_format): (u32, PositionFormat),
    ) -> Result<Self> {
        let info = &gpu.info;
        let missing = |what: &str| Error::MissingFeature { device: info.name.clone(), what: what.into() };
        if !info.geometry_shader {
            return Err(missing("geometryShader (the voxelizer projects each triangle in a geometry shader)"));
        }
        if !info.fragment_stores_and_atomics {
            return Err(missing("fragmentStoresAndAtomics (the voxelizer stores from fragment shaders)"));
        }
        if !info.storage_image_extended_formats {
            return Err(missing("shaderStorageImageExtendedFormats (r8 storage images)"));
        }
        let kind = match choice {
            VoxelizerChoice::Auto if info.conservative_rasterization => VoxelizerChoice::Hardware,
            VoxelizerChoice::Auto => VoxelizerChoice::Emulated,
            VoxelizerChoice::Hardware if !info.conservative_rasterization => {
                return Err(missing(
                    "VK_EXT_conservative_rasterization (--voxelizer hardware); use --voxelizer emulated",
                ))
            }
            other => other,
        };
        let (vert, geom, frag) =
            (shaders.get("voxelize.vert")?, shaders.get("voxelize.geom")?, shaders.get("voxelize.frag")?);
        let desc = GraphicsDesc {
            vertex: &vert,
            fragment: &frag,
            geometry: Some(&geom),
            vertex_stride,
            attributes: &[(0, position_format.format(), position_offset)],
            color_formats: &[],
            depth_format: None,
            cull: vk::CullModeFlags::NONE,
            // A little extra so faces exactly on pixel borders are covered;
            // the fragment shader's exact edge tests remove the surplus.
            conservative: (kind == VoxelizerChoice::Hardware).then(|| info.max_extra_overestimation.min(0.0625)),
        };
        let pipeline = Pipeline::graphics(gpu, PassKey::Voxelize.name(), &desc)?;
        let clear_box = Pipeline::compute(gpu, &shaders.get("voxel_clear_box.comp")?)?;
        Ok(VoxelizePass { pipeline, clear_box, kind })
    }

    /// The voxel image with `mip_levels` levels (`VoxelMipsPass::voxel_image_levels`).
    pub fn create_volume(gpu: &Gpu, grid: &VoxelGrid, mip_levels: u32) -> Result<Image> {
        VoxelizePass::create_named(gpu, ResourceKey::Voxels.name(), grid, mip_levels)
    }

    /// Level 0's face coverage (`COVERAGE_FORMAT`).
    pub fn create_coverage(gpu: &Gpu, grid: &VoxelGrid) -> Result<Image> {
        VoxelizePass::create_coverage_named(gpu, ResourceKey::VoxelCoverage.name(), grid)
    }

    fn create_coverage_named(gpu: &Gpu, name: &str, grid: &VoxelGrid) -> Result<Image> {
        let r = grid.resolution;
        let usage =
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
        let desc = ImageDesc { format: COVERAGE_FORMAT, extent: [r, r, r], mip_levels: 1, usage };
        Image::new(gpu, name, desc)
    }

    /// The layered strategy's voxels and coverage of the instances that never moved.
    pub fn create_static_layer(gpu: &Gpu, grid: &VoxelGrid) -> Result<(Image, Image)> {
        Ok((
            VoxelizePass::create_named(gpu, ResourceKey::VoxelsStatic.name(), grid, 1)?,
            VoxelizePass::create_coverage_named(gpu, ResourceKey::VoxelCoverageStatic.name(), grid)?,
        ))
    }

    fn create_named(gpu: &Gpu, name: &str, grid: &VoxelGrid, mip_levels: u32) -> Result<Image> {
        let r = grid.resolution;
        let usage = vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_DST
            | vk::ImageUsageFlags::TRANSFER_SRC;
        let desc = ImageDesc { format: VOXEL_FORMAT, extent: [r, r, r], mip_levels, usage };
        Image::new(gpu, name, desc)
    }

    /// Adds the job's clear and its draws writing level 0 of `voxels`.
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        scene: &'a SceneGpu,
        ids: SceneResources,
        grid: VoxelGrid,
        target: Level0,
        job: VoxelizeJob,
    ) {
        let Level0 { voxels, coverage } = target;
        let (clear_name, draw_name) = job.names;
        match job.clear {
            Clear::None => {}
            Clear::All => {
                g.pass(clear_name, Queue::Transfer)
                    .write_mips(voxels, Access::TransferWrite, 0..1)
                    .write_mips(coverage, Access::TransferWrite, 0..1)
                    .record(move |cx| {
                        cx.rec.clear_color(cx.image(voxels), 0..1, [0.0; 4]);
                        cx.rec.clear_color(cx.image(coverage), 0..1, [0.0; 4]);
                        Ok(())
                    });
            }
            Clear::Boxes(boxes) => {
                let mut pass = g.pass(clear_name, Queue::Compute);
                for (i, b) in boxes.iter().enumerate() {
                    if i > 0 {
                        // A barrier between boxes: storage writes are tracked per image level.
                        pass = pass.next_step();
                    }
                    let push = BoxPush::of(b);
                    // Timed per box, named by its size (the profile shows what a move cost).
                    let [x, y, z] = b.extent();
                    pass = pass
                        .scope(format!("box {i}: {x}x{y}x{z}"))
                        .pipeline(&self.clear_box)
                        .write_mips(voxels, Access::StorageWrite(Stage::Compute), 0..1)
                        .write_mips(coverage, Access::StorageWrite(Stage::Compute), 0..1)
                        .dispatch(&push, b.extent());
                }
            }
        }
        if job.draws.is_empty() {
            return;
        }
        let SceneResources { vertices, indices, instances } = ids;
        let r = grid.resolution;
        let emulated = (self.kind == VoxelizerChoice::Emulated) as u32;
        let mut push = Push {
            grid: [grid.origin[0], grid.origin[1], grid.origin[2], grid.voxel_size],
            params: [r, 0, emulated, 0],
            clip_min: [0; 4],
            clip_max: [0; 4],
        };
        // Pair 0: the geometry's buffers; then a host's draws' own.
        let state = scene.geometry_state();
        let mut pairs = vec![(vertices, indices)];
        for (v, i) in &scene.draw_buffers {
            pairs.push((g.import_buffer(&v.name, v, state.clone()), g.import_buffer(&i.name, i, state.clone())));
        }
        let mut pass = g
            .pass(draw_name, Queue::Graphics)
            .pipeline(&self.pipeline)
            .push_constants::<Push>()
            .read(instances, Access::StorageRead(Stage::Vertex));
        for &(v, i) in &pairs {
            pass = pass.read(v, Access::VertexInput).read(i, Access::VertexInput);
        }
        pass.write_mips(voxels, Access::StorageUpdate(Stage::Fragment), 0..1)
            .write_mips(coverage, Access::StorageReadWrite(Stage::Fragment), 0..1)
            .record(move |cx| {
                cx.rec.begin_rendering_empty([r, r]);
                cx.bind(&push)?;
                let mut bound = None;
                for (draw, clip) in &job.draws {
                    let d = &scene.draws[*draw];
                    if bound != Some(d.buffers) {
                        let (v, i) = pairs[d.buffers as usize];
                        cx.rec.bind_geometry(cx.buffer(v), cx.buffer(i), scene.index_width.index_type());
                        bound = Some(d.buffers);
                    }
                    push.params[1] = d.instance;
                    push.clip_min = [clip.min[0], clip.min[1], clip.min[2], 0];
                    push.clip_max = [clip.max[0], clip.max[1], clip.max[2], 0];
                    cx.push(&push)?;
                    cx.rec.draw_indexed(d.index_count, d.first_index, d.vertex_offset);
                }
                cx.rec.end_rendering();
                Ok(())
            });
    }
}

/// What one voxelization clears and draws.
#[derive(Clone, Debug)]
pub struct VoxelizeJob {
    /// The names of its clear and draw passes.
    pub names: (PassKey, PassKey),
    pub clear: Clear,
    /// (index into the scene's draws, the voxels it may write).
    pub draws: Vec<(usize, VoxelBox)>,
}

impl VoxelizeJob {
    /// Every draw over the cleared grid: `voxel_clear`, `voxelize`.
    pub fn full(scene: &SceneGpu, grid: &VoxelGrid) -> VoxelizeJob {
        let all = VoxelBox::all(grid);
        VoxelizeJob {
            names: (PassKey::VoxelClear, PassKey::Voxelize),
            clear: Clear::All,
            draws: (0..scene.draws.len()).map(|d| (d, all)).collect(),
        }
    }
}

/// What a voxelization clears first.
#[derive(Clone, Debug)]
pub enum Clear {
    /// Nothing: it adds to what level 0 holds.
    None,
    /// All of level 0 (a transfer clear).
    All,
    /// These boxes, which share no voxel (a compute pass, one step each).
    Boxes(Vec<VoxelBox>),
}
