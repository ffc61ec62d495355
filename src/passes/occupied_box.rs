//! `occupied_box` (compute, one workgroup, after the voxel pyramid changed,
//! when light cones are traced): the box of the occupied cells of pyramid
//! level `OCCUPIED_LEVEL`, which holds every occupied level-0 voxel, into a
//! 2×1 image of its corners in voxel units that outlives the frame. The
//! light cones stop once they leave it for good (`cone_trace.glsl`). Shaders:
//! `occupied_box.comp`, `occupied_box_anisotropic.comp`
//! (`occupied_box.glsl`).

use super::voxel_mips::Pyramid;
use crate::error::Result;
use crate::gpu::{upload_image, vk, Gpu, Image, ImageDesc, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::shaders::Shaders;
use crate::voxel::VoxelMips;

/// Texel 0: the box's low corner, texel 1: its high one (xyz, voxel units).
pub const BOX_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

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

    /// The image the box lives in, the whole grid of `resolution` voxels
    /// until the pass first runs: a cone reading it before would only not
    /// stop early.
    pub fn create_image(gpu: &Gpu, resolution: u32) -> Result<Image> {
        let usage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST;
        let image = Image::new(gpu, "occupied box", ImageDesc::d2(BOX_FORMAT, 2, 1, usage))?;
        let whole: [[f32; 4]; 2] = [[0.0; 4], [resolution as f32, resolution as f32, resolution as f32, 0.0]];
        upload_image(gpu, &image, bytemuck::cast_slice(&whole))?;
        Ok(image)
    }

    /// Adds the pass over `pyramid` (fully built), writing `image` (of
    /// [`create_image`](Self::create_image)).
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, pyramid: Pyramid, image: ImageId) {
        assert_eq!(pyramid.kind(), self.kind, "occupied_box was made for the other pyramid");
        let level = pyramid.upper_levels();
        let lanes = self.pipeline.local_size[0];
        g.pass(PassKey::OccupiedBox, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(level, SamplerKind::Nearest)
            .write(image, Access::StorageWrite(Stage::Compute))
            .dispatch(&(), [lanes, 1, 1]);
    }
}
