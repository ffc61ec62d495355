//! `env_sectors` (compute, only when the environment or the layout changed):
//! the N multi-irradiance maps E_i(n), lat-long RGBA32F tiles stacked
//! vertically in one image (tile i = rows [i·H, (i+1)·H), pole-aligned rows
//! like the classic map, so bilinear lookups never cross tiles).
//! Shaders: `env_sectors.comp`, `env_sectors_probe.comp` (`sectors.glsl`).

use super::env_tables::EnvTables;
use super::tables::ConeTable;
use crate::error::{Error, Result};
use crate::gpu::{vk, Bind, Buffer, Gpu, Image, ImageDesc, MemoryLocation, Pipeline};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, ResourceStates, Stage};
use crate::profile::FrameTiming;
use crate::shaders::Shaders;

/// Default tile size of one sector map (`--sector-map WxH`). Each texel
/// walks every env row's crossings of its sector borders, so a tile costs
/// more than the classic map's texels. The lookup error it leaves is measured in
/// tests/sectors.rs.
pub const SECTOR_MAP_SIZE: [u32; 2] = [64, 32];

/// Checks a `--sector-map` size: at least 8×4 (pole rows plus interior),
/// at most 1024×512.
pub fn check_map_size(size: [u32; 2]) -> Result<()> {
    let [w, h] = size;
    if !(8..=1024).contains(&w) || !(4..=512).contains(&h) {
        return Err(Error::Invalid(format!("--sector-map {w}x{h}: expected 8x4 up to 1024x512")));
    }
    Ok(())
}

pub struct EnvSectorsPass {
    map_pipeline: Pipeline,
    probe_pipeline: Pipeline,
}

/// The sector maps read back: `sectors` tiles of `size`, tile-major.
pub struct SectorMaps {
    /// The maps on the GPU (READ_ONLY_OPTIMAL after the readback frame).
    pub image: Image,
    pub size: [u32; 2],
    pub sectors: u32,
    pub texels: Vec<[f32; 4]>,
    pub timing: FrameTiming,
}

impl SectorMaps {
    pub fn texel(&self, sector: u32, x: u32, y: u32) -> [f32; 4] {
        self.texels[((sector * self.size[1] + y) * self.size[0] + x) as usize]
    }
}

impl EnvSectorsPass {
    pub fn new(gpu: &Gpu, shaders: &Shaders) -> Result<Self> {
        let pass = EnvSectorsPass {
            map_pipeline: Pipeline::compute(gpu, &shaders.get("env_sectors.comp")?)?,
            probe_pipeline: Pipeline::compute(gpu, &shaders.get("env_sectors_probe.comp")?)?,
        };
        // One lane per cone places the cones in world space (sectors.glsl).
        let lanes = pass.map_pipeline.local_size[0];
        if (lanes as usize) < super::tables::MAX_CONES {
            return Err(Error::Invalid(format!(
                "env_sectors: {lanes} lanes cannot place {} cones",
                super::tables::MAX_CONES
            )));
        }
        Ok(pass)
    }

    /// N stacked tiles of `size`.
    pub fn create_maps(gpu: &Gpu, sectors: u32, size: [u32; 2]) -> Result<Image> {
        check_map_size(size)?;
        // TRANSFER_SRC/DST: read back, and loaded by a host that cached them.
        let usage = vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::SAMPLED
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        let [w, h] = size;
        Image::new(gpu, "sector maps", ImageDesc::d2(vk::Format::R32G32B32A32_SFLOAT, w, h * sectors, usage))
    }

    /// Adds the prefilter writing `maps` (from `create_maps` with `size`).
    pub fn add<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        env: &'a EnvTables,
        states: &ResourceStates,
        cones: &'a ConeTable,
        maps: ImageId,
        size: [u32; 2],
    ) {
        let [_, angles, _, high, low] = env.import(g, states);
        let table = g.import_buffer("cones", &cones.buffer, ImportState::Ready);
        let cells = g.import_buffer("sector cells", &cones.cells, ImportState::Ready);
        let borders = g.import_buffer("sector borders", &cones.borders, ImportState::Ready);
        let push = env.push(size, 0, [cones.cones, cones.sectors, cones.border_count]);
        let [w, h] = size;
        // One workgroup per texel integrates all its sectors (sectors.glsl).
        let lanes = self.map_pipeline.local_size[0];
        let read = Access::StorageRead(Stage::Compute);
        g.pass(PassKey::EnvSectors, Queue::Compute)
            .pipeline(&self.map_pipeline)
            .read(angles, read)
            .read(high, read)
            .read(low, read)
            .read(table, Access::UniformRead(Stage::Compute))
            .read(cells, read)
            .read(borders, read)
            .write(maps, Access::StorageWrite(Stage::Compute))
            .dispatch(&push, [w * lanes, h, 1]);
    }

    /// E_i at arbitrary world normals: per normal, N values.
    pub fn probe(
        &self,
        gpu: &Gpu,
        env: &EnvTables,
        cones: &ConeTable,
        normals: &[[f32; 3]],
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        let push = env.push(SECTOR_MAP_SIZE, normals.len() as u32, [cones.cones, cones.sectors, cones.border_count]);
        let [angles, high, low] = env.row_binds();
        let binds = [
            angles,
            high,
            low,
            Bind::Uniform(&cones.buffer),
            Bind::StorageBuffer(&cones.cells),
            Bind::StorageBuffer(&cones.borders),
        ];
        let n = cones.sectors as usize;
        // One workgroup per normal (sectors.glsl).
        let lanes = self.probe_pipeline.local_size[0] as usize;
        let v = super::probe::run_values(gpu, &self.probe_pipeline, &binds, &push, normals, n, lanes)?;
        Ok(v.chunks(n).map(|c| c.iter().map(|x| [x[0], x[1], x[2]]).collect()).collect())
    }

    /// Prefilters the maps in a frame of their own and reads them back.
    pub fn render_maps(&self, gpu: &Gpu, env: &EnvTables, cones: &ConeTable, size: [u32; 2]) -> Result<SectorMaps> {
        let image = Self::create_maps(gpu, cones.sectors, size)?;
        let [w, h] = size;
        let bytes = (w * h * cones.sectors) as u64 * 16;
        let buffer = Buffer::new(
            gpu,
            "sector maps readback",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let mut g = FrameGraph::new();
        let maps = g.import_image("sector maps", &image, ImportState::Undefined);
        self.add(&mut g, env, &ResourceStates::default(), cones, maps, size);
        let copy = super::readback::Copy { image: maps, mip: 0, buffer: &buffer, name: buffer.name.clone() };
        super::readback::add(&mut g, &ResourceStates::default(), vec![copy]);
        g.release(maps, Access::Sampled(Stage::Compute));
        let done = g.run_once(gpu)?;
        let texels = bytemuck::cast_slice::<u8, [f32; 4]>(&buffer.read()?[..bytes as usize]).to_vec();
        Ok(SectorMaps { image, size, sectors: cones.sectors, texels, timing: done })
    }
}
