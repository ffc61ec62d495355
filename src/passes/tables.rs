//! The tables several passes read, as the shaders see them: the cone set
//! and sector layout (`cones.glsl`, `sector_cells.glsl`), the extracted lights (`lights.glsl`),
//! and the trace-resolution inputs. Their size limits come from
//! `src/shader_constants.rs`, which the shaders receive as defines.

use crate::env::lights::{Light, MAX_LIGHTS};
use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Buffer, Gpu};
use crate::graph::ImageId;
use crate::hemisphere::{sector_borders, ConeSet, SectorCells, SectorLayout};

/// The cone table's size (`src/shader_constants.rs`).
pub const MAX_CONES: usize = crate::shader_constants::MAX_CONES as usize;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuCone {
    axis: [f32; 4],
    shape: [f32; 4],
    sector: [u32; 4],
}
// Must match `struct Cone` in cones.glsl (std140).
const _: () = assert!(std::mem::size_of::<GpuCone>() == 48);

/// One sector border as `struct Border` in sectors.glsl sees it (std430).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuBorder {
    /// Bisector plane normal, w: half-length of the arc.
    plane: [f32; 4],
    /// Arc midpoint.
    mid: [f32; 4],
}

/// A cone set and sector layout as the shaders see them.
pub struct ConeTable {
    pub(crate) buffer: Buffer,
    /// The candidate cones per cell (`sector_cells.glsl`) and the borders between
    /// sectors (`hemisphere::sector_borders`), read by the sector prefilter
    /// only.
    pub(crate) cells: Buffer,
    pub(crate) borders: Buffer,
    pub border_count: u32,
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
        let buffer = upload_buffer(gpu, "cones", bytemuck::cast_slice(&data), vk::BufferUsageFlags::UNIFORM_BUFFER)?;
        let cells = SectorCells::new(cones).cells;
        let cells =
            upload_buffer(gpu, "sector cells", bytemuck::cast_slice(&cells), vk::BufferUsageFlags::STORAGE_BUFFER)?;
        let mut borders: Vec<GpuBorder> = sector_borders(cones, layout)
            .iter()
            .map(|b| GpuBorder {
                plane: [b.plane.x as f32, b.plane.y as f32, b.plane.z as f32, b.half_length as f32],
                mid: [b.mid.x as f32, b.mid.y as f32, b.mid.z as f32, 0.0],
            })
            .collect();
        let border_count = borders.len() as u32;
        // A buffer is never empty (one sector: no borders, none read).
        if borders.is_empty() {
            borders.push(GpuBorder { plane: [0.0; 4], mid: [0.0; 4] });
        }
        let borders =
            upload_buffer(gpu, "sector borders", bytemuck::cast_slice(&borders), vk::BufferUsageFlags::STORAGE_BUFFER)?;
        Ok(ConeTable {
            buffer,
            cells,
            borders,
            border_count,
            cones: cones.len() as u32,
            sectors: layout.sectors as u32,
        })
    }
}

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
    pub position: ImageId,
    pub normal: ImageId,
    /// Trace resolution, and the allocation it lies in.
    pub screen: super::screen::Screen,
    /// Full-resolution pixels per trace pixel, per axis.
    pub factor: u32,
}
