//! `resolve` (compute): radiance = albedo/π · E on geometry (or E/π with
//! `--output-quantity irradiance`), the environment as background (A = 0);
//! E by `--method` (none, ao, bent-normal, multi), or a debug view.
//! Shader: `resolve.comp`.

use super::cone_trace::LightTable;
use super::gbuffer::GBuffer;
use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::{vk, Bind, BindingKind, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImportState, Queue, ResourceId, Stage};
use crate::occlusion::Method;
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
    set: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<Push>() == 112);

/// What the resolve shows: the shaded image, or one intermediate (codes:
/// `VIEW_*` in resolve.comp).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ResolveView {
    #[default]
    Shaded,
    Ao,
    Sector(u32),
    BentNormal,
    Lights,
}

impl ResolveView {
    fn codes(self) -> [u32; 2] {
        match self {
            ResolveView::Shaded => [0, 0],
            ResolveView::Ao => [1, 0],
            ResolveView::Sector(i) => [2, i],
            ResolveView::BentNormal => [3, 0],
            ResolveView::Lights => [4, 0],
        }
    }
}

/// Inputs of one resolve.
pub struct ResolveJob<'a> {
    pub gb: GBuffer,
    /// The classic irradiance map (baselines), or the N stacked sector maps (multi).
    pub maps: ResourceId,
    pub map_tiles: u32,
    pub env: ResourceId,
    /// Full-resolution visibility tiles (a 1×1 image of ones for `none`).
    pub visibility: ResourceId,
    pub lights: &'a LightTable,
    pub method: Method,
    pub view: ResolveView,
    pub camera: &'a Camera,
    pub size: [u32; 2],
    pub quantity: OutputQuantity,
}

pub struct ResolvePass {
    pipeline: Pipeline,
}

impl ResolvePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        use BindingKind::*;
        let bindings = [
            SampledImage,
            SampledImage,
            SampledImage,
            SampledImage,
            SampledImage,
            StorageImage,
            SampledImage,
            UniformBuffer,
        ];
        let pipeline = Pipeline::compute(
            gpu,
            "resolve",
            &shaders.get("resolve.comp")?,
            &bindings,
            std::mem::size_of::<Push>() as u32,
        )?;
        Ok(ResolvePass { pipeline })
    }

    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, job: ResolveJob<'a>) -> ResourceId {
        let size = job.size;
        let hdr = g.transient_image("hdr", HDR_FORMAT, [size[0], size[1], 1], 1);
        let inv = job.camera.view_proj(size[0] as f32 / size[1] as f32).inverse();
        // Only multi adds the extracted lights.
        let lights = if job.method == Method::Multi { job.lights.count } else { 0 };
        let [view, index] = job.view.codes();
        let push = Push {
            inv_view_proj: inv.to_cols_array(),
            eye: job.camera.eye.extend(1.0).to_array(),
            size: [size[0], size[1], (job.quantity == OutputQuantity::Irradiance) as u32, job.method.code()],
            set: [job.map_tiles, lights, view, index],
        };
        let pipeline = &self.pipeline;
        let sampled = Access::Sampled(Stage::Compute);
        let ResolveJob { gb, maps, env, visibility, .. } = job;
        let light_table = g.import_buffer("lights", &job.lights.buffer, ImportState::Ready);
        g.pass("resolve", Queue::Compute)
            .read(gb.depth, sampled)
            .read(gb.normal, sampled)
            .read(gb.albedo, sampled)
            .read(maps, sampled)
            .read(env, sampled)
            .read(visibility, sampled)
            .read(light_table, Access::UniformRead(Stage::Compute))
            .write(hdr, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds = [
                    Bind::Sampled(cx.image(gb.depth), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(gb.normal), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(gb.albedo), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(maps), SamplerKind::LatLong),
                    Bind::Sampled(cx.image(env), SamplerKind::LatLong),
                    Bind::StorageImage(cx.image(hdr), 0),
                    Bind::Sampled(cx.image(visibility), SamplerKind::Nearest),
                    Bind::Uniform(cx.buffer(light_table)),
                ];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([size[0], size[1], 1], [8, 8, 1]);
                Ok(())
            });
        hdr
    }
}
