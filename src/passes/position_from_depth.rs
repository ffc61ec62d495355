//! `position_from_depth` (compute): world position from a host's depth and
//! its inverse view-projection, for G-buffers without a position target.
//! Shader: `position_from_depth.comp`.

use super::gbuffer::POSITION_FORMAT;
use super::gbuffer_conventions::GBufferConventions;
use super::screen::Screen;
use crate::camera::View;
use crate::error::Result;
use crate::gpu::{Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, PassKey, Queue, Stage};
use crate::shaders::Shaders;

crate::push_block! {
    struct Push {
        inv_view_proj: [f32; 16],
        size: [u32; 4],
        gbuffer: [u32; 4],
    }
}

pub struct PositionFromDepthPass {
    pipeline: Pipeline,
}

impl PositionFromDepthPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(PositionFromDepthPass { pipeline: Pipeline::compute(gpu, &shaders.get("position_from_depth.comp")?)? })
    }

    /// The world-position image of `depth` (`screen.size` pixels, encoded as `conventions` say).
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        depth: ImageId,
        conventions: &GBufferConventions,
        view: View,
        screen: Screen,
    ) -> ImageId {
        let size = screen.size;
        let position = g.transient_image("position", POSITION_FORMAT, screen.extent(1), 1);
        let push = Push {
            inv_view_proj: view.view_proj.inverse().to_cols_array(),
            size: [size[0], size[1], 0, 0],
            gbuffer: conventions.push_words(),
        };
        g.pass(PassKey::PositionFromDepth, Queue::Compute)
            .pipeline(&self.pipeline)
            .sample(depth, SamplerKind::Nearest)
            .write(position, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [size[0], size[1], 1]);
        position
    }
}
