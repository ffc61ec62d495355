//! `voxel_mips` (compute): every level of the voxel pyramid down to 1³, one
//! step per level so the graph puts a barrier on exactly the level each step
//! reads; each step is a profile scope (`voxel_mips/level K` writes level
//! K). Isotropic: the coverage mean of each 2×2×2 block, in the voxel
//! image's own mips (`voxel_mips.comp`). Anisotropic: three directional
//! extinctions per voxel in a second image whose mip k is level k
//! (`voxel_mips_directional_first.comp` makes level 0 from the voxelizer's
//! face coverage, `voxel_mips_directional.comp` the rest;
//! src/voxel/coverage.rs, src/voxel/directional.rs).

use crate::error::Result;
use crate::gpu::{vk, Gpu, Image, ImageDesc, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, ResourceKey, Stage};
use crate::passes::voxelize::BoxPush;
use crate::shaders::Shaders;
use crate::voxel::region::{disjoint, VoxelBox};
use crate::voxel::{VoxelGrid, VoxelMips};

/// The anisotropic pyramid, every level: RGB = extinction per voxel along
/// x, y, z (A unused: Vulkan guarantees no three-channel storage format).
/// Half floats: the values span 64 (an opaque voxel) down to ~1e-4 (a
/// pillar's share of a 128-voxel cell), which unorm8 cannot hold, at a
/// relative rounding of 2^−11. At 256³: 256³ × 8 B × 8/7 = 153 MB, beside
/// the 16.8 MB occupancy and the 67 MB coverage it is made from (the
/// isotropic pyramid: 19.2 MB).
pub const DIRECTIONAL_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

crate::push_block! {
    struct Push {
        box_min: [u32; 4],
        box_max: [u32; 4],
        params: [f32; 4],
    }
}

impl Push {
    fn new(b: BoxPush, params: [f32; 4]) -> Push {
        Push { box_min: b.box_min, box_max: b.box_max, params }
    }
}

/// Where the pyramid's levels live.
#[derive(Clone, Copy, Debug)]
pub enum Pyramid {
    /// Every level in the voxel image's mips.
    Isotropic(ImageId),
    /// The occupancy in `voxels` (bound, not read), the face coverage level
    /// 0 is made from, every level as mip k of `directional`, and the
    /// optical depth of a wholly covered level-0 voxel (`directional::voxel_depth`).
    Anisotropic { voxels: ImageId, coverage: ImageId, directional: ImageId, depth: f32 },
}

impl Pyramid {
    pub fn kind(&self) -> VoxelMips {
        match self {
            Pyramid::Isotropic(_) => VoxelMips::Isotropic,
            Pyramid::Anisotropic { .. } => VoxelMips::Anisotropic,
        }
    }

    /// The image holding level 0.
    pub fn level0(&self) -> ImageId {
        match *self {
            Pyramid::Isotropic(v) | Pyramid::Anisotropic { voxels: v, .. } => v,
        }
    }

    /// The image the tracer reads levels 1.. from: the voxel image's own
    /// mips (isotropic), or the directional image, whose mip k is level k
    /// (level 0 too).
    pub fn upper_levels(&self) -> ImageId {
        match *self {
            Pyramid::Isotropic(v) | Pyramid::Anisotropic { directional: v, .. } => v,
        }
    }
}

enum Pipelines {
    Isotropic(Pipeline),
    Anisotropic { first: Pipeline, next: Pipeline },
}

pub struct VoxelMipsPass {
    pipelines: Pipelines,
}

impl VoxelMipsPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders, kind: VoxelMips) -> Result<Self> {
        let compute = |name: &str| Pipeline::compute(gpu, &shaders.get(name)?);
        let pipelines = match kind {
            VoxelMips::Isotropic => Pipelines::Isotropic(compute("voxel_mips.comp")?),
            VoxelMips::Anisotropic => Pipelines::Anisotropic {
                first: compute("voxel_mips_directional_first.comp")?,
                next: compute("voxel_mips_directional.comp")?,
            },
        };
        Ok(VoxelMipsPass { pipelines })
    }

    /// Mip levels of the voxel image itself: all for the isotropic pyramid,
    /// level 0 alone for the anisotropic one (its levels are elsewhere).
    pub fn voxel_image_levels(kind: VoxelMips, grid: &VoxelGrid) -> u32 {
        match kind {
            VoxelMips::Isotropic => grid.mip_levels(),
            VoxelMips::Anisotropic => 1,
        }
    }

    /// The image of levels 1.. of the anisotropic pyramid.
    pub fn create_directional(gpu: &Gpu, grid: &VoxelGrid) -> Result<Image> {
        let r = grid.resolution;
        let usage = vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        let desc = ImageDesc { format: DIRECTIONAL_FORMAT, extent: [r, r, r], mip_levels: grid.mip_levels(), usage };
        Image::new(gpu, ResourceKey::VoxelDirectional.name(), desc)
    }

    /// Adds the pass filling levels 1.. of `pyramid` from its level 0: all
    /// of them, or (`changed`, disjoint boxes of level 0) only the cells over
    /// those voxels. The pyramid must be of the kind the pass was made for.
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, grid: VoxelGrid, pyramid: Pyramid, changed: Option<&[VoxelBox]>) {
        // The anisotropic level 0 closes a voxel by its neighbours'
        // coverage (voxel_mips_directional_first.comp): a change reaches one
        // voxel past its box.
        let grown: Option<Vec<VoxelBox>> = match pyramid {
            Pyramid::Anisotropic { .. } => changed.map(|b| b.iter().map(|b| b.grown(1, &grid)).collect()),
            Pyramid::Isotropic(_) => changed.map(<[VoxelBox]>::to_vec),
        };
        let changed = grown.as_deref();
        let read = Access::StorageRead(Stage::Compute);
        let write = Access::StorageWrite(Stage::Compute);
        let mut pass = g.pass(PassKey::VoxelMips, Queue::Compute);
        let mut first_step = true;
        // The anisotropic pyramid makes level 0 too (from the coverage).
        let lowest = match pyramid {
            Pyramid::Anisotropic { .. } => 0,
            Pyramid::Isotropic(_) => 1,
        };
        for level in lowest..grid.mip_levels() {
            let boxes = match changed {
                Some(b) => disjoint(b.iter().map(|b| b.at_level(level)).collect()),
                None => vec![VoxelBox::all(&grid).at_level(level)],
            };
            for (i, b) in boxes.iter().enumerate() {
                if !first_step {
                    pass = pass.next_step();
                }
                first_step = false;
                // Each level timed on its own: the fine levels carry the cost.
                pass = pass.scope(if i == 0 { format!("level {level}") } else { format!("level {level} box {i}") });
                let push = BoxPush::of(b);
                // Level `level` from mip k below it.
                let k = level.saturating_sub(1);
                pass = match (&self.pipelines, pyramid) {
                    (Pipelines::Isotropic(p), Pyramid::Isotropic(voxels)) => pass
                        .pipeline(p)
                        .read_mips(voxels, read, k..k + 1)
                        .write_mips(voxels, write, level..level + 1)
                        .dispatch(&push, b.extent()),
                    (
                        Pipelines::Anisotropic { first, .. },
                        Pyramid::Anisotropic { coverage, directional, depth, .. },
                    ) if level == 0 => pass
                        .pipeline(first)
                        .read_mips(coverage, read, 0..1)
                        .write_mips(directional, write, 0..1)
                        .dispatch(&Push::new(push, [depth, 0.0, 0.0, 0.0]), b.extent()),
                    (Pipelines::Anisotropic { next, .. }, Pyramid::Anisotropic { directional, .. }) => {
                        // Mip k is pyramid level k: children of 2^k voxels.
                        let cell = (1u32 << k) as f32;
                        pass.pipeline(next)
                            .read_mips(directional, read, k..k + 1)
                            .write_mips(directional, write, level..level + 1)
                            .dispatch(&Push::new(push, [cell, 0.0, 0.0, 0.0]), b.extent())
                    }
                    _ => panic!("voxel_mips was made for the other kind of pyramid"),
                };
            }
        }
    }
}
