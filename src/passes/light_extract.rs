//! `light_extract` (compute, when the environment changed and its analysis
//! found lights): cuts the extracted lights out of the environment on the
//! GPU, writing the residual's prefilter tables that `env_sectors` then
//! integrates. Shader: `light_extract.comp`.
//!
//! The analysis itself (which texels are lights, the fill level around
//! each, the cap fits) runs on the CPU when the environment is set
//! (`env::lights::extract`): connected components over the bright texels
//! and a sort, work a compute pass does badly. It also fills a CPU copy of
//! the map (`Extraction::residual`), which the f64 references integrate.
//! The tables the prefilters read, L·dω of every texel, the block sums
//! over all of them and the row prefix sums, are this pass's.

use super::env_tables::EnvTables;
use crate::env::lights::Extraction;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Buffer, Gpu, Pipeline};
use crate::graph::{Access, FrameGraph, ImportState, PassKey, Queue, ResourceStates, Stage};
use crate::profile::FrameTiming;
use crate::shaders::Shaders;

crate::push_block! {
    struct Push {
        env: [u32; 4],
        fine: [u32; 4],
    }
}

/// The analysis' result as the pass reads it, and the residual tables it writes.
pub struct Residual {
    pub tables: EnvTables,
    /// Per texel: 0, or 1 + the light it belonged to.
    labels: Buffer,
    /// Per light: its fill radiance (rgb, w unused).
    fills: Buffer,
}

impl Residual {
    /// `None` when the analysis extracted no light: the original's tables serve.
    pub fn new(gpu: &Gpu, env: &EnvMap, extraction: &Extraction) -> Result<Option<Residual>> {
        if extraction.lights.is_empty() {
            return Ok(None);
        }
        if extraction.labels.len() != env.texels.len() || extraction.fills.len() != extraction.lights.len() {
            return Err(Error::Invalid(format!("light extraction of {:?} does not match the map", env.name)));
        }
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let labels: Vec<u32> = extraction.labels.iter().map(|&l| l as u32).collect();
        let fills: Vec<[f32; 4]> = extraction.fills.iter().map(|f| [f[0], f[1], f[2], 0.0]).collect();
        Ok(Some(Residual {
            tables: EnvTables::for_pass(gpu, &format!("env {} (lights removed)", env.name), env)?,
            labels: upload_buffer(gpu, "light labels", bytemuck::cast_slice(&labels), storage)?,
            fills: upload_buffer(gpu, "light fills", bytemuck::cast_slice(&fills), storage)?,
        }))
    }
}

pub struct LightExtractPass {
    pipeline: Pipeline,
}

impl LightExtractPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        Ok(LightExtractPass { pipeline: Pipeline::compute(gpu, &shaders.get("light_extract.comp")?)? })
    }

    /// Adds the pass writing `residual.tables` from `source`'s.
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        source: &'a EnvTables,
        residual: &'a Residual,
        states: &ResourceStates,
    ) {
        // A mismatch would read past the source's buffers on the GPU. Both
        // callers build the two from the same map; `run_once` checks.
        assert_eq!(source.size, residual.tables.size, "light_extract: {:?} vs {:?}", source.name, residual.tables.name);
        let [src_blocks, angles, src_weighted, _, _] = source.import(g, states);
        let [blocks, _, weighted, high, low] = residual.tables.import(g, states);
        // Uploaded, never written by a pass.
        let labels = g.import_buffer("light labels", &residual.labels, ImportState::Ready);
        let fills = g.import_buffer("light fills", &residual.fills, ImportState::Ready);
        let [w, h] = source.size;
        let b = source.blocks_xy;
        let push = Push { env: [w, h, b[0], b[1]], fine: [b[2], b[3], 0, 0] };
        // One invocation per block, then one per row (light_extract.comp).
        let count = b[0] * b[1] + b[2] * b[3] + h;
        let read = Access::StorageRead(Stage::Compute);
        let write = Access::StorageWrite(Stage::Compute);
        g.pass(PassKey::LightExtract, Queue::Compute)
            .pipeline(&self.pipeline)
            .read(src_blocks, read)
            .read(angles, read)
            .read(src_weighted, read)
            .read(labels, read)
            .read(fills, read)
            .write(blocks, write)
            .write(weighted, write)
            .write(high, write)
            .write(low, write)
            .dispatch(&push, [count, 1, 1]);
    }

    /// Writes the residual tables in a submission of their own and releases
    /// them to compute-shader reads, which is how the prefilters and their
    /// probes read them (the prefilter command, tests).
    pub fn run_once(&self, gpu: &Gpu, source: &EnvTables, residual: &mut Residual) -> Result<FrameTiming> {
        if source.size != residual.tables.size {
            return Err(Error::Invalid(format!(
                "light_extract: source {:?} is {:?}, residual {:?} is {:?}",
                source.name, source.size, residual.tables.name, residual.tables.size
            )));
        }
        let states = ResourceStates::default();
        let mut g = FrameGraph::new();
        self.add(&mut g, source, residual, &states);
        let [blocks, _, weighted, high, low] = residual.tables.import(&mut g, &states);
        for table in [blocks, weighted, high, low] {
            g.release(table, Access::StorageRead(Stage::Compute));
        }
        let timing = g.run_once(gpu)?;
        residual.tables.mark_ready();
        Ok(timing)
    }
}
