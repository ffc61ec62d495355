//! `empty_distance` (compute, after the voxel pyramid changed, when light
//! cones are traced): per cell of pyramid level `DISTANCE_LEVEL`, the
//! Chebyshev distance in cells to the nearest occupied cell, capped at
//! `DISTANCE_CAP`, into an 8-bit image that outlives the frame. The light
//! cones jump across the empty cube it promises (`cone_trace.glsl`). Three
//! steps, one per axis (profile scopes `empty_distance/x`, `/y`, `/z`): the
//! first reads the pyramid, the others the step before, ping-ponging with
//! a transient image. Shaders:
//! `empty_distance.comp`, `empty_distance_anisotropic.comp`,
//! `empty_distance_axis.comp` (`empty_distance.glsl`); CPU twin:
//! `VoxelPyramid::empty_distance`.

use super::voxel_mips::Pyramid;
use crate::error::Result;
use crate::gpu::{upload_image, vk, Gpu, Image, ImageDesc, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::shader_constants::DISTANCE_LEVEL;
use crate::shaders::Shaders;
use crate::voxel::{VoxelGrid, VoxelMips};

/// One distance in cells per texel (at most `DISTANCE_CAP` ≤ 255).
pub const DISTANCE_FORMAT: vk::Format = vk::Format::R8_UINT;

crate::push_block! {
    struct Push {
        /// x: the axis the step searches.
        mode: [u32; 4],
    }
}

pub struct EmptyDistancePass {
    /// The first step, from the pyramid of `kind`.
    first: Pipeline,
    /// The steps along y and z.
    axis: Pipeline,
    kind: VoxelMips,
}

impl EmptyDistancePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders, kind: VoxelMips) -> Result<Self> {
        let first = match kind {
            VoxelMips::Isotropic => "empty_distance.comp",
            VoxelMips::Anisotropic => "empty_distance_anisotropic.comp",
        };
        let compute = |name: &str| Pipeline::compute(gpu, &shaders.get(name)?);
        Ok(EmptyDistancePass { first: compute(first)?, axis: compute("empty_distance_axis.comp")?, kind })
    }

    /// The image the distances of `grid` live in (copied out by captures),
    /// all zeros until the pass first runs: no cell is known empty, so a
    /// cone reading it before would only not jump.
    pub fn create_image(gpu: &Gpu, grid: &VoxelGrid) -> Result<Image> {
        let r = Self::resolution(grid);
        let usage =
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::TRANSFER_DST;
        let desc = ImageDesc { format: DISTANCE_FORMAT, extent: [r, r, r], mip_levels: 1, usage };
        let image = Image::new(gpu, "empty distance", desc)?;
        upload_image(gpu, &image, &vec![0u8; (r as usize).pow(3)])?;
        Ok(image)
    }

    /// Cells per side of the distance image of `grid`.
    pub fn resolution(grid: &VoxelGrid) -> u32 {
        grid.resolution >> DISTANCE_LEVEL
    }

    /// Adds the pass over `pyramid` (fully built), writing `image` (of
    /// [`create_image`](Self::create_image) for `grid`).
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, grid: &VoxelGrid, pyramid: Pyramid, image: ImageId) {
        assert_eq!(pyramid.kind(), self.kind, "empty_distance was made for the other pyramid");
        let level = pyramid.upper_levels();
        let r = Self::resolution(grid);
        let scratch = g.transient_image("empty distance scratch", DISTANCE_FORMAT, [r, r, r], 1);
        let write = Access::StorageWrite(Stage::Compute);
        let read = Access::StorageRead(Stage::Compute);
        // One invocation per line along the step's axis, named by the
        // line's two other coordinates.
        let cells = [r, r, 1];
        let mut pass = g
            .pass(PassKey::EmptyDistance, Queue::Compute)
            .scope("x")
            .pipeline(&self.first)
            .sample(level, SamplerKind::Nearest)
            .write(image, write)
            .dispatch(&Push { mode: [0; 4] }, cells);
        for (axis, name, from, to) in [(1, "y", image, scratch), (2, "z", scratch, image)] {
            pass = pass
                .next_step()
                .scope(name)
                .pipeline(&self.axis)
                .read(from, read)
                .write(to, write)
                .dispatch(&Push { mode: [axis, 0, 0, 0] }, cells);
        }
    }
}
