//! `cone_trace` (compute): per trace pixel, the K cones of the layout through
//! the voxel pyramid → AO, bent normal and the N sector visibilities, plus
//! one shadow cone per extracted light. Shader: `cone_trace.comp`; CPU twin:
//! `occlusion::reference`.

use super::env_sectors::ConeTable;
use crate::env::lights::Light;
use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Bind, BindingKind, Buffer, Gpu, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImportState, Queue, ResourceId, Stage};
use crate::occlusion::{visibility_tiles, TraceParams};
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

/// Visibilities lie in [0, 1] and bent-normal components in [−1, 1]: 16-bit
/// snorm keeps both to 1.5e-5 (half floats would round values near 1 to
/// 4.9e-4 steps).
pub const VISIBILITY_FORMAT: vk::Format = vk::Format::R16G16B16A16_SNORM;
/// `MAX_LIGHTS` in `lights.glsl`.
pub const MAX_LIGHTS: usize = 8;

/// The extracted lights as the shaders see them (`lights.glsl`).
pub struct LightTable {
    pub(crate) buffer: Buffer,
    pub count: u32,
}

impl LightTable {
    pub fn upload(gpu: &Gpu, lights: &[Light]) -> Result<LightTable> {
        if lights.len() > MAX_LIGHTS {
            return Err(Error::Invalid(format!("{} lights: the shaders take at most {MAX_LIGHTS}", lights.len())));
        }
        let mut dirs = [[0f32; 4]; MAX_LIGHTS];
        let mut radiance = [[0f32; 4]; MAX_LIGHTS];
        for (i, l) in lights.iter().enumerate() {
            let a = l.half_angle();
            let d = l.direction;
            dirs[i] = [d[0] as f32, d[1] as f32, d[2] as f32, a as f32];
            radiance[i] = [l.radiance[0] as f32, l.radiance[1] as f32, l.radiance[2] as f32, a.tan() as f32];
        }
        let mut bytes: Vec<u8> = bytemuck::cast_slice(&dirs).to_vec();
        bytes.extend_from_slice(bytemuck::cast_slice(&radiance));
        let buffer = upload_buffer(gpu, "lights", &bytes, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        Ok(LightTable { buffer, count: lights.len() as u32 })
    }
}

/// Position and normal at the trace resolution (`gbuffer_downsample`, or the
/// G-buffer itself at trace-scale 1).
#[derive(Clone, Copy, Debug)]
pub struct TraceInputs {
    pub position: ResourceId,
    pub normal: ResourceId,
    /// Trace resolution.
    pub size: [u32; 2],
    /// Full-resolution pixels per trace pixel, per axis.
    pub factor: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    grid: [f32; 4],
    size: [u32; 4],
    set: [u32; 4],
    params: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<Push>() == 64);

pub struct ConeTracePass {
    pipeline: Pipeline,
}

/// What one `cone_trace` pass is asked to do.
pub struct TraceJob<'a> {
    pub inputs: TraceInputs,
    pub voxels: ResourceId,
    pub grid: VoxelGrid,
    pub cones: &'a ConeTable,
    pub lights: &'a LightTable,
    pub params: TraceParams,
}

impl ConeTracePass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        use BindingKind::*;
        let bindings = [SampledImage, SampledImage, SampledImage, UniformBuffer, UniformBuffer, StorageImage];
        let pipeline = Pipeline::compute(
            gpu,
            "cone_trace",
            &shaders.get("cone_trace.comp")?,
            &bindings,
            std::mem::size_of::<Push>() as u32,
        )?;
        Ok(ConeTracePass { pipeline })
    }

    /// Adds the pass; returns the visibility tiles at the trace resolution.
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, job: TraceJob<'a>) -> ResourceId {
        let TraceInputs { position, normal, size, .. } = job.inputs;
        let tiles = visibility_tiles(job.cones.sectors, job.lights.count);
        let vis = g.transient_image("trace visibility", VISIBILITY_FORMAT, [size[0], size[1] * tiles, 1], 1);
        // Same name as the sector prefilter's import: one resource in the graph.
        let cones = g.import_buffer("cones", &job.cones.buffer, ImportState::Ready);
        let lights = g.import_buffer("lights", &job.lights.buffer, ImportState::Ready);
        let grid = job.grid;
        let push = Push {
            grid: [grid.origin[0], grid.origin[1], grid.origin[2], grid.voxel_size],
            size: [size[0], size[1], 0, 0],
            set: [job.cones.cones, job.cones.sectors, job.lights.count, job.params.filter as u32],
            params: [job.params.step, job.params.opaque, job.params.guard_margin, job.params.density],
        };
        let pipeline = &self.pipeline;
        let sampled = Access::Sampled(Stage::Compute);
        let voxels = job.voxels;
        g.pass("cone_trace", Queue::Compute)
            .read(position, sampled)
            .read(normal, sampled)
            .read(voxels, sampled)
            .read(cones, Access::UniformRead(Stage::Compute))
            .read(lights, Access::UniformRead(Stage::Compute))
            .write(vis, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds = [
                    Bind::Sampled(cx.image(position), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(normal), SamplerKind::Nearest),
                    Bind::Sampled(cx.image(voxels), SamplerKind::Trilinear),
                    Bind::Uniform(cx.buffer(cones)),
                    Bind::Uniform(cx.buffer(lights)),
                    Bind::StorageImage(cx.image(vis), 0),
                ];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([size[0], size[1], 1], [8, 8, 1]);
                Ok(())
            });
        vis
    }
}
