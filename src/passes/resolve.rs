//! `resolve` (compute): radiance = albedo/π · E(n) on geometry (or E/π with
//! `--output-quantity irradiance`), the environment as background (A = 0).
//! Shader: `resolve.comp`.

use super::gbuffer::GBuffer;
use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::{vk, Bind, BindingKind, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, Queue, ResourceId, Stage};
use crate::shaders::Shaders;

pub const HDR_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputQuantity {
    /// albedo/π · E (plus the sky where there is no geometry).
    #[default]
    Radiance,
    /// E/π: the radiance of a white Lambertian surface.
    Irradiance,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    inv_view_proj: [f32; 16],
    eye: [f32; 4],
    size: [u32; 4],
}

pub struct ResolvePass {
    pipeline: Pipeline,
}

impl ResolvePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        use BindingKind::*;
        let bindings = [SampledImage, SampledImage, SampledImage, SampledImage, SampledImage, StorageImage];
        let pipeline = Pipeline::compute(
            gpu,
            "resolve",
            &shaders.get("resolve.comp")?,
            &bindings,
            std::mem::size_of::<Push>() as u32,
        )?;
        Ok(ResolvePass { pipeline })
    }

    #[allow(clippy::too_many_arguments)]
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        irradiance: ResourceId,
        env: ResourceId,
        camera: &Camera,
        size: [u32; 2],
        quantity: OutputQuantity,
    ) -> ResourceId {
        let hdr = g.transient_image("hdr", HDR_FORMAT, [size[0], size[1], 1], 1);
        let inv = camera.view_proj(size[0] as f32 / size[1] as f32).inverse();
        let push = Push {
            inv_view_proj: inv.to_cols_array(),
            eye: camera.eye.extend(1.0).to_array(),
            size: [size[0], size[1], (quantity == OutputQuantity::Irradiance) as u32, 0],
        };
        let pipeline = &self.pipeline;
        let sampled = Access::Sampled(Stage::Compute);
        g.pass("resolve", Queue::Compute)
            .read(gb.depth, sampled)
            .read(gb.normal, sampled)
            .read(gb.albedo, sampled)
            .read(irradiance, sampled)
            .read(env, sampled)
            .write(hdr, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds = [
                    Bind::Sampled(cx.image(gb.depth), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(gb.normal), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(gb.albedo), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(irradiance), SamplerKind::LatLong),
                    Bind::Sampled(cx.image(env), SamplerKind::LatLong),
                    Bind::StorageImage(cx.image(hdr), 0),
                ];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([size[0], size[1], 1], [8, 8, 1]);
                Ok(())
            });
        hdr
    }
}
