//! `env_sectors` (compute, only when the environment or the layout changed):
//! the N multi-irradiance maps E_i(n), lat-long RGBA32F tiles stacked
//! vertically in one image (tile i = rows [i·H, (i+1)·H), pole-aligned rows
//! like the classic map, so bilinear lookups never cross tiles).
//! Shaders: `env_sectors.comp`, `env_sectors_probe.comp` (`sectors.glsl`).

use super::env_irradiance::{EnvTables, Push};
use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Bind, BindingKind, Buffer, Gpu, Image, ImageDesc, MemoryLocation, Pipeline};
use crate::graph::{Access, FrameGraph, ImportState, Queue, ResourceId, ResourceStates, Stage};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::renderer::{frame_timing, FrameTiming};
use crate::shaders::Shaders;

/// Default tile size of one sector map (`--sector-map WxH`). Each texel
/// classifies the env texels near sector borders, so a tile costs more than
/// the classic map's texels; 64×32 keeps lavapipe's prefilter of 5 tiles of
/// a 512×256 map near 16 s. The lookup error it leaves is measured in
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

/// `MAX_CONES` in `sectors.glsl`.
pub const MAX_CONES: usize = 24;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuCone {
    axis: [f32; 4],
    shape: [f32; 4],
    sector: [u32; 4],
}
// Must match `struct Cone` in cones.glsl (std140).
const _: () = assert!(std::mem::size_of::<GpuCone>() == 48);

/// A cone set and sector layout as the shaders see them.
pub struct ConeTable {
    pub(crate) buffer: Buffer,
    pub cones: u32,
    pub sectors: u32,
}

impl ConeTable {
    pub fn upload(gpu: &Gpu, cones: &ConeSet, layout: &SectorLayout) -> Result<ConeTable> {
        if cones.len() > MAX_CONES || layout.sector_of_cone.len() != cones.len() {
            return Err(Error::Invalid(format!("{} cones: the shaders take at most {MAX_CONES}", cones.len())));
        }
        // Padded to MAX_CONES: the shader declares a fixed-size uniform array.
        let mut data: Vec<GpuCone> = (0..cones.len())
            .map(|j| {
                let a = cones.axes[j];
                GpuCone {
                    axis: [a.x as f32, a.y as f32, a.z as f32, cones.weights[j] as f32],
                    shape: [cones.half_angles[j].tan() as f32, 0.0, 0.0, 0.0],
                    sector: [layout.sector_of_cone[j], 0, 0, 0],
                }
            })
            .collect();
        data.resize(MAX_CONES, GpuCone { axis: [0.0; 4], shape: [0.0; 4], sector: [0; 4] });
        let mut bytes: Vec<u8> = bytemuck::cast_slice(&data).to_vec();
        for i in 0..MAX_CONES {
            for j in 0..MAX_CONES {
                let m = if i < cones.len() && j < cones.len() && i != j {
                    (cones.axes[i] - cones.axes[j]).normalize().as_vec3().extend(0.0).to_array()
                } else {
                    [0.0; 4]
                };
                bytes.extend_from_slice(bytemuck::cast_slice(&m));
            }
        }
        let buffer = upload_buffer(gpu, "cones", &bytes, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        Ok(ConeTable { buffer, cones: cones.len() as u32, sectors: layout.sectors as u32 })
    }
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
        use BindingKind::*;
        let push = std::mem::size_of::<Push>() as u32;
        let tables = [StorageBuffer, StorageBuffer, StorageBuffer, UniformBuffer];
        Ok(EnvSectorsPass {
            map_pipeline: Pipeline::compute(
                gpu,
                "env_sectors",
                &shaders.get("env_sectors.comp")?,
                &[&tables[..], &[StorageImage]].concat(),
                push,
            )?,
            probe_pipeline: Pipeline::compute(
                gpu,
                "env_sectors_probe",
                &shaders.get("env_sectors_probe.comp")?,
                &[StorageBuffer, StorageBuffer, StorageBuffer, UniformBuffer, StorageBuffer, StorageBuffer],
                push,
            )?,
        })
    }

    /// N stacked tiles of `size`.
    pub fn create_maps(gpu: &Gpu, sectors: u32, size: [u32; 2]) -> Result<Image> {
        check_map_size(size)?;
        let usage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC;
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
        maps: ResourceId,
        size: [u32; 2],
    ) {
        let [blocks, angles, weighted] = env.import(g, states);
        let table = g.import_buffer("cones", &cones.buffer, ImportState::Ready);
        let push = env.push(size, 0, [cones.cones, cones.sectors]);
        let pipeline = &self.map_pipeline;
        let [w, h] = size;
        let sectors = cones.sectors;
        let read = Access::StorageRead(Stage::Compute);
        g.pass("env_sectors", Queue::Compute)
            .read(blocks, read)
            .read(angles, read)
            .read(weighted, read)
            .read(table, Access::UniformRead(Stage::Compute))
            .write(maps, Access::StorageWrite(Stage::Compute))
            .record(move |cx| {
                let binds = [
                    Bind::StorageBuffer(cx.buffer(blocks)),
                    Bind::StorageBuffer(cx.buffer(angles)),
                    Bind::StorageBuffer(cx.buffer(weighted)),
                    Bind::Uniform(cx.buffer(table)),
                    Bind::StorageImage(cx.image(maps), 0),
                ];
                cx.rec.bind(pipeline, &binds, bytemuck::bytes_of(&push))?;
                cx.rec.dispatch_cover([w, h, sectors], [8, 8, 1]);
                Ok(())
            });
    }

    /// E_i at arbitrary world normals: per normal, N values.
    pub fn probe(
        &self,
        gpu: &Gpu,
        env: &EnvTables,
        cones: &ConeTable,
        normals: &[[f32; 3]],
    ) -> Result<Vec<Vec<[f32; 3]>>> {
        let push = env.push(SECTOR_MAP_SIZE, normals.len() as u32, [cones.cones, cones.sectors]);
        let [blocks, angles, weighted] = env.table_binds();
        let binds = [blocks, angles, weighted, Bind::Uniform(&cones.buffer)];
        let n = cones.sectors as usize;
        let v = super::probe::run_values(gpu, &self.probe_pipeline, &binds, bytemuck::bytes_of(&push), normals, n, n)?;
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
        Ok(SectorMaps { image, size, sectors: cones.sectors, texels, timing: frame_timing(done) })
    }
}
