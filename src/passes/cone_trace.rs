//! `cone_trace` (compute): per trace pixel, the K cones of the layout through
//! the voxel pyramid → AO, bent normal and the N sector visibilities, plus
//! one shadow cone per extracted light. Shader: `cone_trace.glsl`; CPU twin:
//! `occlusion::twin`.

use super::empty_distance::EmptyDistancePass;
use super::occupied_box::OccupiedBoxPass;
use super::tables::{ConeTable, LightTable, TraceInputs};
use super::voxel_mips::Pyramid;
use crate::error::Result;
use crate::gpu::{vk, Gpu, Image, Pipeline, SamplerKind};
use crate::graph::{Access, FrameGraph, ImageId, ImportState, PassKey, Queue, ResourceStates, Stage};
use crate::occlusion::{visibility_tiles, TraceParams, VoxelFilter};
use crate::shaders::Shaders;
use crate::voxel::{VoxelGrid, VoxelMips};

/// Visibilities lie in [0, 1] and bent-normal components in [−1, 1]: 16-bit
/// snorm keeps both to 1.5e-5 (half floats would round values near 1 to
/// 4.9e-4 steps).
pub const VISIBILITY_FORMAT: vk::Format = vk::Format::R16G16B16A16_SNORM;
crate::push_block! {
    struct Push {
        grid: [f32; 4],
        size: [u32; 4],
        set: [u32; 4],
        params: [f32; 4],
        mode: [u32; 4],
    }
}
const _: () = assert!(std::mem::size_of::<Push>() == 80);

pub struct ConeTracePass {
    /// By `VoxelFilter`: hardware trilinear, exact.
    hardware: Pipeline,
    exact: Pipeline,
    kind: VoxelMips,
    /// What the light cones read of the empty space, made again only after
    /// the pyramid changed: the box they leave for good (`occupied_box`)
    /// and the distances they jump by (`empty_distance`), and their images.
    occupied: OccupiedBoxPass,
    distance: EmptyDistancePass,
    occupied_image: Image,
    distance_image: Image,
}

/// Whether a trace makes the light cones' empty space again (`occupied_box`
/// and `empty_distance`), or why not (the profile's "left out" list).
pub enum EmptySpace {
    Make,
    Keep(String),
}

/// The images one `cone_trace` pass writes, or wrote for it.
pub struct TraceOutputs {
    /// Visibility tiles at the trace resolution.
    pub visibility: ImageId,
    /// The light cones' empty distances (`empty_distance`; written only
    /// where lights are traced).
    pub empty_distance: ImageId,
}

/// What one `cone_trace` pass is asked to do.
pub struct TraceJob<'a> {
    pub inputs: TraceInputs,
    pub pyramid: Pyramid,
    pub grid: VoxelGrid,
    pub cones: &'a ConeTable,
    pub lights: &'a LightTable,
    pub params: TraceParams,
    pub empty_space: EmptySpace,
    /// Where the empty-space images were left by earlier frames.
    pub states: &'a ResourceStates,
}

impl ConeTracePass {
    /// The tracer of one pyramid: a shader variant per pyramid and filter
    /// (`cone_trace.glsl` says why the filter is not a push constant).
    pub fn new(gpu: &Gpu, shaders: &Shaders, kind: VoxelMips, grid: &VoxelGrid) -> Result<Self> {
        let pyramid = match kind {
            VoxelMips::Isotropic => "cone_trace",
            VoxelMips::Anisotropic => "cone_trace_anisotropic",
        };
        let variant = |suffix: &str| Pipeline::compute(gpu, &shaders.get(&format!("{pyramid}{suffix}.comp"))?);
        let occupied = OccupiedBoxPass::new(gpu, shaders, kind)?;
        let distance = EmptyDistancePass::new(gpu, shaders, kind)?;
        Ok(ConeTracePass {
            hardware: variant("")?,
            exact: variant("_exact")?,
            kind,
            occupied,
            distance,
            occupied_image: OccupiedBoxPass::create_image(gpu, grid.resolution)?,
            distance_image: EmptyDistancePass::create_image(gpu, grid)?,
        })
    }

    /// Adds the pass, after `occupied_box` and `empty_distance` where
    /// `job.empty_space` asks for them. Without lights their images are
    /// bound but never read.
    pub fn add<'a>(&'a self, g: &mut FrameGraph<'a>, job: TraceJob<'a>) -> TraceOutputs {
        // Uploaded at creation: ready before any frame wrote them.
        let mut import = |image: &'a Image| {
            g.import_image(&image.name, image, job.states.import_or(&image.name, ImportState::Ready))
        };
        let occupied = import(&self.occupied_image);
        let empty_distance = import(&self.distance_image);
        match &job.empty_space {
            EmptySpace::Make => {
                self.occupied.add(g, job.pyramid, occupied);
                self.distance.add(g, &job.grid, job.pyramid, empty_distance);
            }
            EmptySpace::Keep(why) => {
                g.skip(PassKey::OccupiedBox, why.clone());
                g.skip(PassKey::EmptyDistance, why.clone());
            }
        }
        let TraceInputs { position, normal, screen, .. } = job.inputs;
        let size = screen.size;
        let tiles = visibility_tiles(job.cones.sectors, job.lights.count);
        let vis = g.transient_image("trace visibility", VISIBILITY_FORMAT, screen.extent(tiles), 1);
        // Same name as the sector prefilter's import: one resource in the graph.
        let cones = g.import_buffer("cones", &job.cones.buffer, ImportState::Ready);
        let lights = g.import_buffer("lights", &job.lights.buffer, ImportState::Ready);
        let grid = job.grid;
        let push = Push {
            grid: [grid.origin[0], grid.origin[1], grid.origin[2], grid.voxel_size],
            size: [size[0], size[1], 0, 0],
            set: [job.cones.cones, job.cones.sectors, job.lights.count, 0],
            params: [job.params.step, job.params.opaque, job.params.guard_margin, job.params.density],
            mode: [
                super::scattered_row_stride(size[1].div_ceil(self.hardware.local_size[1])),
                0,
                job.params.guard_step.to_bits(),
                0,
            ],
        };
        assert_eq!(job.pyramid.kind(), self.kind, "cone_trace was made for the other pyramid");
        // The isotropic pyramid has no directional image: its own image
        // fills the binding, never read.
        let directional = job.pyramid.upper_levels();
        let pipeline = match job.params.filter {
            VoxelFilter::Hardware => &self.hardware,
            VoxelFilter::Exact => &self.exact,
        };
        g.pass(PassKey::ConeTrace, Queue::Compute)
            .pipeline(pipeline)
            .sample(position, SamplerKind::Nearest)
            .sample(normal, SamplerKind::Nearest)
            .sample(job.pyramid.level0(), SamplerKind::Trilinear)
            .sample(directional, SamplerKind::Trilinear)
            .read(cones, Access::UniformRead(Stage::Compute))
            .read(lights, Access::UniformRead(Stage::Compute))
            .read(occupied, Access::StorageRead(Stage::Compute))
            .write(vis, Access::StorageWrite(Stage::Compute))
            .read(empty_distance, Access::StorageRead(Stage::Compute))
            .dispatch(&push, [size[0], size[1], 1]);
        TraceOutputs { visibility: vis, empty_distance }
    }
}
