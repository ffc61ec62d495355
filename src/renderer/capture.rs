//! Copies of the final frame for the CPU: the tonemapped and HDR images, and
//! with `settings.capture` the G-buffer, the voxels and the tracer's inputs
//! and outputs (tests, tools, the ray-traced reference).

use super::Renderer;
use crate::error::{Error, Result};
use crate::gpu::{vk, Buffer, MemoryLocation};
use crate::occlusion::twin::VoxelPyramid;
use crate::occlusion::{value_slot, visibility_tiles};
use crate::occlusion_core::CaptureItem;
use crate::passes::readback::{halves_to_rgb, halves_to_rgba};
use crate::voxel::{VoxelGrid, VoxelMips};
use glam::DVec3;

/// What the final frame's readback holds.
pub struct FrameImages {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA, A = 1 on geometry and 0 on background.
    pub hdr: Vec<[f32; 4]>,
    /// Tonemapped sRGB RGBA8.
    pub display: Vec<u8>,
}

/// The cone tracer's inputs and outputs of the last captured frame.
pub struct TraceCapture {
    pub grid: VoxelGrid,
    /// Every level of the voxel image, `[z][y][x]` unorm8 (the isotropic
    /// pyramid; level 0 alone under the anisotropic one).
    pub voxel_levels: Vec<Vec<u8>>,
    /// The anisotropic pyramid's levels 0.. (extinction per voxel along x,
    /// y, z) and the depth of an occupied level-0 voxel; empty and None for
    /// the isotropic pyramid.
    pub directional_levels: Vec<Vec<[f32; 3]>>,
    pub voxel_depth: Option<f32>,
    pub trace_size: [u32; 2],
    /// Full-resolution world position (the G-buffer's; w = 1 on geometry).
    pub position: Vec<[f32; 4]>,
    /// Trace-resolution world position (xyz, w = 1 on geometry) and normal
    /// (xyz, w = 1 on geometry).
    pub trace_position: Vec<[f32; 4]>,
    pub trace_normal: Vec<[f32; 4]>,
    /// Visibility tiles at the trace resolution and at full resolution
    /// (`occlusion::visibility_tiles`; [`TraceCapture::trace_sector`] and
    /// [`TraceCapture::trace_light`] read them by name).
    pub trace_visibility: Vec<[f32; 4]>,
    pub visibility: Vec<[f32; 4]>,
    /// The light cones' empty distances (`empty_distance`, `[z][y][x]`);
    /// None without traced lights.
    pub empty_distance: Option<Vec<u8>>,
    /// Sectors N traced (the values before the lights' in the tiles).
    pub sectors: u32,
}

impl TraceCapture {
    /// The voxel pyramid as the CPU twin of the tracer reads it.
    pub fn pyramid(&self) -> VoxelPyramid {
        match self.voxel_depth {
            Some(_) => VoxelPyramid::anisotropic(self.grid.resolution, &self.directional_levels),
            None => VoxelPyramid::from_unorm(self.grid.resolution, &self.voxel_levels),
        }
    }

    /// World position and unit normal of trace pixel `p` (None: background).
    pub fn trace_point(&self, p: [u32; 2]) -> Option<(DVec3, DVec3)> {
        let i = (p[1] * self.trace_size[0] + p[0]) as usize;
        let [x, y, z, w] = self.trace_position[i];
        if w < 0.5 {
            return None;
        }
        let nw = self.trace_normal[i];
        let n = DVec3::new(nw[0] as f64, nw[1] as f64, nw[2] as f64).normalize();
        Some((DVec3::new(x as f64, y as f64, z as f64), n))
    }

    /// Visibility tile `tile` at trace pixel `p`.
    pub fn trace_tile(&self, tile: u32, p: [u32; 2]) -> [f32; 4] {
        tile_at(&self.trace_visibility, self.trace_size, tile, p)
    }

    /// Sector `i`'s visibility at trace pixel `p`.
    pub fn trace_sector(&self, i: u32, p: [u32; 2]) -> f32 {
        value_at(&self.trace_visibility, self.trace_size, i, p)
    }

    /// Light `l`'s visibility at trace pixel `p`.
    pub fn trace_light(&self, l: u32, p: [u32; 2]) -> f32 {
        value_at(&self.trace_visibility, self.trace_size, self.sectors + l, p)
    }

    /// Full-resolution visibility tile `tile` at pixel `p` of a `size` frame.
    pub fn tile(&self, size: [u32; 2], tile: u32, p: [u32; 2]) -> [f32; 4] {
        tile_at(&self.visibility, size, tile, p)
    }

    /// Full-resolution sector `i`'s visibility at pixel `p` of a `size` frame.
    pub fn sector(&self, size: [u32; 2], i: u32, p: [u32; 2]) -> f32 {
        value_at(&self.visibility, size, i, p)
    }

    /// Full-resolution light `l`'s visibility at pixel `p` of a `size` frame.
    pub fn light(&self, size: [u32; 2], l: u32, p: [u32; 2]) -> f32 {
        value_at(&self.visibility, size, self.sectors + l, p)
    }
}

fn tile_at(vis: &[[f32; 4]], size: [u32; 2], tile: u32, p: [u32; 2]) -> [f32; 4] {
    vis[((p[1] + tile * size[1]) * size[0] + p[0]) as usize]
}

/// Value `j` of the tiles (`occlusion::value_slot`) at pixel `p`.
fn value_at(vis: &[[f32; 4]], size: [u32; 2], j: u32, p: [u32; 2]) -> f32 {
    let (tile, channel) = value_slot(j);
    tile_at(vis, size, tile, p)[channel]
}

/// The G-buffer of the last captured frame (`settings.capture`, any method):
/// what every pixel is shaded at, for references computed outside the GPU.
pub struct GBufferCapture {
    pub size: [u32; 2],
    /// World position (xyz, w = 1 on geometry, 0 on background).
    pub position: Vec<[f32; 4]>,
    /// Shading normal as the resolve reads it (RGBA16F: unit to ~1e-3, on the
    /// side of its triangle the camera sees).
    pub normal: Vec<[f32; 4]>,
}

/// RGBA16 snorm → f32 (the visibility images).
fn snorm16_to_rgba(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(8)
        .map(|c| std::array::from_fn(|i| (i16::from_le_bytes([c[2 * i], c[2 * i + 1]]) as f32 / 32767.0).max(-1.0)))
        .collect()
}

impl Renderer {
    /// Bytes of each item a frame traced at `trace_factor` captures.
    pub(super) fn capture_sizes(&self, trace_factor: u32) -> Vec<(CaptureItem, u64)> {
        let s = &self.settings;
        let f = s.size[0] as u64 * s.size[1] as u64;
        let mut sizes = vec![(CaptureItem::Position, f * 16), (CaptureItem::Normal, f * 8)];
        let Some((grid, _)) = self.core.voxel_setup().filter(|_| self.core.settings().traces()) else {
            return sizes;
        };
        let [tw, th] = crate::passes::gbuffer_downsample::trace_size(s.size, trace_factor);
        let tiles = visibility_tiles(self.core.traced_sectors(), self.core.lights().len() as u32) as u64;
        let t = tw as u64 * th as u64;
        let voxels = |k: u32| ((grid.resolution >> k).max(1) as u64).pow(3);
        let kind = self.core.settings().voxel_mips;
        let anisotropic = kind == VoxelMips::Anisotropic;
        let image_levels = crate::passes::voxel_mips::VoxelMipsPass::voxel_image_levels(kind, &grid);
        sizes.extend((0..image_levels).map(|k| (CaptureItem::VoxelLevel(k), voxels(k).max(4))));
        if anisotropic {
            sizes.extend((0..grid.mip_levels()).map(|k| (CaptureItem::DirectionalLevel(k), voxels(k) * 8)));
        }
        // At trace-scale 1 the trace inputs are the G-buffer's own images (same formats).
        sizes.extend([
            (CaptureItem::TracePosition, t * 16),
            (CaptureItem::TraceNormal, t * 8),
            (CaptureItem::TraceVisibility, t * tiles * 8),
            (CaptureItem::Visibility, f * tiles * 8),
        ]);
        if !self.core.lights().is_empty() {
            let r = crate::passes::empty_distance::EmptyDistancePass::resolution(&grid) as u64;
            sizes.push((CaptureItem::EmptyDistance, r.pow(3).max(4)));
        }
        sizes
    }

    pub(super) fn make_capture_buffers(&self, trace_factor: u32) -> Result<Vec<(CaptureItem, Buffer)>> {
        self.capture_sizes(trace_factor)
            .into_iter()
            .map(|(item, bytes)| {
                let name = format!("capture {item:?}");
                Buffer::new(&self.gpu, &name, bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)
                    .map(|b| (item, b))
            })
            .collect()
    }

    /// The bytes of one captured item of the last captured frame (`sizes`:
    /// `capture_sizes` of that frame).
    fn read_captured(&self, sizes: &[(CaptureItem, u64)], item: CaptureItem) -> Result<Vec<u8>> {
        let size = sizes.iter().find(|(i, _)| *i == item).map(|(_, n)| *n);
        let buffer = self.capture_buffers.iter().find(|(i, _)| *i == item).map(|(_, b)| b);
        match (size, buffer) {
            (Some(size), Some(b)) => Ok(b.read()?[..size as usize].to_vec()),
            _ => Err(Error::Invalid(format!("{item:?} was not captured (settings.capture and readback)"))),
        }
    }

    /// The G-buffer of the last frame rendered with readback and `settings.capture`.
    pub fn read_gbuffer(&mut self) -> Result<GBufferCapture> {
        self.wait_all()?;
        let sizes = self.capture_sizes(self.request()?.trace_factor);
        Ok(GBufferCapture {
            size: self.readback_size.unwrap_or(self.settings.size),
            position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&self.read_captured(&sizes, CaptureItem::Position)?),
            normal: halves_to_rgba(&self.read_captured(&sizes, CaptureItem::Normal)?),
        })
    }

    /// The trace inputs and outputs of the last frame rendered with readback
    /// and `settings.capture`.
    pub fn read_capture(&mut self) -> Result<TraceCapture> {
        self.wait_all()?;
        let (Some((grid, _)), false) = (self.core.voxel_setup(), self.capture_buffers.is_empty()) else {
            return Err(Error::Invalid("no frame was captured (settings.capture, a tracing method, readback)".into()));
        };
        let s = &self.settings;
        let request = self.request()?;
        let sizes = self.capture_sizes(request.trace_factor);
        let read = |item: CaptureItem| self.read_captured(&sizes, item);
        let voxels = |k: u32| ((grid.resolution >> k).max(1) as usize).pow(3);
        let has = |item: CaptureItem| sizes.iter().any(|(i, _)| *i == item);
        let voxel_levels = (0..grid.mip_levels())
            .filter(|&k| has(CaptureItem::VoxelLevel(k)))
            .map(|k| read(CaptureItem::VoxelLevel(k)).map(|d| d[..voxels(k)].to_vec()))
            .collect::<Result<_>>()?;
        let directional_levels: Vec<Vec<[f32; 3]>> = (0..grid.mip_levels())
            .filter(|&k| has(CaptureItem::DirectionalLevel(k)))
            .map(|k| read(CaptureItem::DirectionalLevel(k)).map(|d| halves_to_rgb(&d)))
            .collect::<Result<_>>()?;
        Ok(TraceCapture {
            grid,
            voxel_levels,
            voxel_depth: self.core.voxel_depth(&request.trace),
            directional_levels,
            trace_size: crate::passes::gbuffer_downsample::trace_size(s.size, request.trace_factor),
            position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&read(CaptureItem::Position)?),
            trace_position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&read(CaptureItem::TracePosition)?),
            trace_normal: halves_to_rgba(&read(CaptureItem::TraceNormal)?),
            trace_visibility: snorm16_to_rgba(&read(CaptureItem::TraceVisibility)?),
            visibility: snorm16_to_rgba(&read(CaptureItem::Visibility)?),
            empty_distance: match has(CaptureItem::EmptyDistance) {
                true => {
                    let r = crate::passes::empty_distance::EmptyDistancePass::resolution(&grid) as usize;
                    Some(read(CaptureItem::EmptyDistance)?[..r.pow(3)].to_vec())
                }
                false => None,
            },
            sectors: self.core.traced_sectors(),
        })
    }

    /// The images of the last frame rendered with `readback`.
    pub fn read_images(&mut self) -> Result<FrameImages> {
        self.wait_all()?;
        let ([w, h], Some(hb), Some(db)) =
            (self.readback_size.unwrap_or([0, 0]), &self.hdr_readback, &self.display_readback)
        else {
            return Err(Error::Invalid("no frame was rendered with readback".into()));
        };
        let px = (w * h) as usize;
        let hdr: &[[f32; 4]] = bytemuck::cast_slice(&hb.read()?[..px * 16]);
        Ok(FrameImages { width: w, height: h, hdr: hdr.to_vec(), display: db.read()?[..px * 4].to_vec() })
    }
}
