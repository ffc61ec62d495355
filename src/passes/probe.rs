//! Probes: run a shader at arbitrary world normals, outside the frame, and
//! read the values back. How tests (and `dirocc prefilter --at`) see exactly
//! what the frame's passes compute.

use crate::error::{Error, Result};
use crate::gpu::{
    vk, Bind, Buffer, DescriptorArena, Gpu, Image, MemoryLocation, Pipeline, PushBlock, Recorder, SamplerKind,
};
use crate::shaders::Shaders;

crate::push_block! {
    /// The lookups' and the frame probe's block.
    struct CountPush {
        /// Normals; tiles (`prefiltered_tiles_lookup.comp`).
        count: [u32; 4],
    }
}

/// Binds `binds`, then the normals (vec4) and value (vec4) buffers, and runs
/// `pipeline` with one invocation per normal.
pub fn run<P: PushBlock>(
    gpu: &Gpu,
    pipeline: &Pipeline,
    binds: &[Bind],
    push: &P,
    normals: &[[f32; 3]],
) -> Result<Vec<[f32; 3]>> {
    Ok(run_values(gpu, pipeline, binds, push, normals, 1, 1)?.into_iter().map(|v| [v[0], v[1], v[2]]).collect())
}

/// As `run`, with `per_normal` vec4 values per normal, written by
/// `threads_per_normal` invocations each normal (1, `per_normal`, or a
/// workgroup).
pub fn run_values<P: PushBlock>(
    gpu: &Gpu,
    pipeline: &Pipeline,
    binds: &[Bind],
    push: &P,
    normals: &[[f32; 3]],
    per_normal: usize,
    threads_per_normal: usize,
) -> Result<Vec<[f32; 4]>> {
    pipeline.check_push::<P>().map_err(Error::Shader)?;
    let n4: Vec<[f32; 4]> = normals.iter().map(|n| [n[0], n[1], n[2], 0.0]).collect();
    let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let input = Buffer::with_data(gpu, "probe normals", bytemuck::cast_slice(&n4), usage)?;
    let out_bytes = n4.len() * 16 * per_normal;
    let output = Buffer::new(gpu, "probe values", out_bytes as u64, usage, MemoryLocation::GpuToCpu)?;
    let mut all: Vec<Bind> = binds.iter().map(|b| b.clone_ref()).collect();
    all.push(Bind::StorageBuffer(&input));
    all.push(Bind::StorageBuffer(&output));
    let mut arena = DescriptorArena::new(gpu)?;
    let mut result = Ok(());
    gpu.one_shot(|cmd| {
        let mut rec = Recorder::new(gpu, cmd, &mut arena);
        result = rec.bind(pipeline, &all, bytemuck::bytes_of(push));
        if result.is_ok() {
            rec.dispatch_cover([(normals.len() * threads_per_normal) as u32, 1, 1], pipeline.local_size);
        }
        let to_host = vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
            .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ);
        gpu.pipeline_barrier(cmd, &[], &[], &[to_host]);
    })?;
    result?;
    Ok(bytemuck::cast_slice::<u8, [f32; 4]>(&output.read()?[..out_bytes]).to_vec())
}

/// The GLSL tangent frame (`frame.glsl`) at arbitrary normals, as (t, b).
/// Shader: `tangent_frame_probe.comp`.
pub struct FrameProbe {
    pipeline: Pipeline,
}

impl FrameProbe {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(FrameProbe { pipeline: Pipeline::compute(gpu, &shaders.get("tangent_frame_probe.comp")?)? })
    }

    pub fn frames(&self, gpu: &Gpu, normals: &[[f32; 3]]) -> Result<Vec<([f32; 3], [f32; 3])>> {
        let push = CountPush { count: [normals.len() as u32, 0, 0, 0] };
        let v = run_values(gpu, &self.pipeline, &[], &push, normals, 2, 1)?;
        Ok(v.chunks(2).map(|c| ([c[0][0], c[0][1], c[0][2]], [c[1][0], c[1][1], c[1][2]])).collect())
    }
}

/// Reads a prefiltered lat-long map (in READ_ONLY_OPTIMAL, written by an earlier,
/// completed frame) the way the resolve reads it. Shader: `prefiltered_lookup.comp`.
pub struct PrefilteredLookup {
    pipeline: Pipeline,
}

impl PrefilteredLookup {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(PrefilteredLookup { pipeline: Pipeline::compute(gpu, &shaders.get("prefiltered_lookup.comp")?)? })
    }

    pub fn sample(&self, gpu: &Gpu, map: &Image, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        let push = CountPush { count: [normals.len() as u32, 0, 0, 0] };
        run(gpu, &self.pipeline, &[Bind::Sampled(map, SamplerKind::LatLong)], &push, normals)
    }
}

/// Reads each of `tiles` stacked prefiltered maps (sector maps) at normals.
/// Shader: `prefiltered_tiles_lookup.comp`.
pub struct TilesLookup {
    pipeline: Pipeline,
}

impl TilesLookup {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(TilesLookup { pipeline: Pipeline::compute(gpu, &shaders.get("prefiltered_tiles_lookup.comp")?)? })
    }

    /// Per normal, `tiles` values.
    pub fn sample(&self, gpu: &Gpu, map: &Image, tiles: u32, normals: &[[f32; 3]]) -> Result<Vec<Vec<[f32; 3]>>> {
        let push = CountPush { count: [normals.len() as u32, tiles, 0, 0] };
        let n = tiles as usize;
        let v = run_values(gpu, &self.pipeline, &[Bind::Sampled(map, SamplerKind::LatLong)], &push, normals, n, n)?;
        Ok(v.chunks(n).map(|c| c.iter().map(|x| [x[0], x[1], x[2]]).collect()).collect())
    }
}
