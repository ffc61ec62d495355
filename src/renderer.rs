//! Builds, each frame, the frame graph the scene and the method call for,
//! and runs it with two frames in flight. Passes whose inputs did not change
//! are left out with their reason (the prefilters after the first frame, the
//! voxelization of a static scene), and so are passes the method does not
//! need (no voxels without occlusion, no upsample at trace-scale 1).

use crate::camera::Camera;
use crate::env::lights::{extract_up_to, Light};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{upload_image, vk, Buffer, Gpu, Image, ImageDesc};
use crate::graph::{
    to_dot, Culled, ExecutedFrame, FrameGraph, FrameResources, ImportState, ResourceId, ResourceStates,
};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::occlusion::{visibility_tiles, Method, TraceParams};
use crate::passes::cone_trace::{ConeTracePass, LightTable, TraceJob, VISIBILITY_FORMAT};
use crate::passes::env_irradiance::{EnvGpu, EnvIrradiancePass};
use crate::passes::env_sectors::{ConeTable, EnvSectorsPass};
use crate::passes::gbuffer::GBufferPass;
use crate::passes::gbuffer_downsample::GBufferDownsamplePass;
use crate::passes::light_extract::{LightExtractPass, Residual};
use crate::passes::readback;
use crate::passes::resolve::{OutputQuantity, ResolveJob, ResolvePass, ResolveView};
use crate::passes::tonemap::TonemapPass;
use crate::passes::upsample::UpsamplePass;
use crate::passes::voxel_debug::VoxelDebugPass;
use crate::passes::voxel_mips::VoxelMipsPass;
use crate::passes::voxelize::{VoxelizePass, VoxelizerChoice};
use crate::scene::Scene;
use crate::scene_gpu::SceneGpu;
use crate::shaders::Shaders;
use crate::voxel::VoxelGrid;

pub const FRAMES_IN_FLIGHT: usize = 2;
/// Timestamp pool capacity, in passes per frame.
const MAX_PASSES: u32 = 32;

#[derive(Clone, Debug)]
pub struct RenderSettings {
    pub size: [u32; 2],
    pub camera: Camera,
    pub quantity: OutputQuantity,
    pub exposure: f32,
    /// Voxel grid resolution per axis.
    pub voxels: u32,
    pub voxelizer: VoxelizerChoice,
    pub debug_view: Option<DebugView>,
    /// Mip level the voxel debug view marches.
    pub debug_level: u32,
    pub method: Method,
    /// Cone count K (`--cones`).
    pub cones: usize,
    /// Sector count N (`--sectors`, multi only).
    pub sectors: usize,
    /// Tile size of each sector map (`--sector-map`).
    pub sector_map: [u32; 2],
    /// Most lights extracted for multi (`--max-lights`, 0 = off).
    pub max_lights: usize,
    /// Full-resolution pixels per trace pixel, per axis (`--trace-scale` 0.5 → 2).
    pub trace_factor: u32,
    pub trace: TraceParams,
    /// Copy the G-buffer (`Renderer::read_gbuffer`, any method) and, when
    /// tracing, the voxels and the trace inputs and outputs
    /// (`Renderer::read_capture`) back with the final frame: for tests,
    /// tools and the ray-traced reference.
    pub capture: bool,
}

impl RenderSettings {
    pub fn new(size: [u32; 2], camera: Camera, quantity: OutputQuantity) -> Self {
        RenderSettings {
            size,
            camera,
            quantity,
            exposure: 1.0,
            voxels: 256,
            voxelizer: VoxelizerChoice::Auto,
            debug_view: None,
            debug_level: 0,
            method: Method::default(),
            cones: 15,
            sectors: DEFAULT_SECTORS,
            sector_map: crate::passes::env_sectors::SECTOR_MAP_SIZE,
            max_lights: crate::env::lights::MAX_LIGHTS,
            trace_factor: 2,
            trace: TraceParams::default(),
            capture: false,
        }
    }
}

/// `--sectors` default: see the README (what the measurements justify).
pub const DEFAULT_SECTORS: usize = 5;

/// `--debug-view`: an intermediate image instead of the shaded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugView {
    /// Ray-march the voxel grid (level `--debug-level`).
    Voxels,
    /// Ambient occlusion (grey).
    Ao,
    /// Visibility V_i of sector i (grey).
    Sector(u32),
    /// The bent normal, xyz · 0.5 + 0.5.
    BentNormal,
    /// The lit share of the extracted lights' irradiance (a shadow mask).
    Lights,
}

impl std::str::FromStr for DebugView {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "voxels" => Ok(DebugView::Voxels),
            "ao" => Ok(DebugView::Ao),
            "bent-normal" => Ok(DebugView::BentNormal),
            "lights" => Ok(DebugView::Lights),
            _ => match s.strip_prefix("sector:").map(str::parse::<u32>) {
                Some(Ok(i)) => Ok(DebugView::Sector(i)),
                _ => Err(format!("--debug-view {s:?}: expected voxels, ao, sector:I, bent-normal or lights")),
            },
        }
    }
}

impl std::fmt::Display for DebugView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DebugView::Voxels => write!(f, "voxels"),
            DebugView::Ao => write!(f, "ao"),
            DebugView::Sector(i) => write!(f, "sector:{i}"),
            DebugView::BentNormal => write!(f, "bent-normal"),
            DebugView::Lights => write!(f, "lights"),
        }
    }
}

/// The voxel grid of the scene and the passes that fill, show and trace it.
struct Voxels {
    grid: VoxelGrid,
    image: Image,
    voxelize: VoxelizePass,
    mips: VoxelMipsPass,
    /// The voxel view (`--debug-view voxels`) only.
    debug: Option<VoxelDebugPass>,
    /// Methods that trace only.
    tracing: Option<TracingPasses>,
    /// Frame that voxelized the (static) scene.
    made: Option<u64>,
}

/// Downsample, trace and upsample: what an occlusion method adds.
struct TracingPasses {
    downsample: GBufferDownsamplePass,
    trace: ConeTracePass,
    upsample: UpsamplePass,
}

/// The multi-irradiance maps of `multi` and the passes that make them:
/// built at construction, since N and the tile size are fixed then.
struct SectorMaps {
    cut: LightExtractPass,
    prefilter: EnvSectorsPass,
    image: Image,
    /// Whether the resolve reads them for this environment (N > 1, or
    /// lights were extracted); else the classic map serves.
    in_use: bool,
    /// The environment they integrate: the residual `light_extract` writes
    /// when lights were extracted (else the original's tables are used).
    residual: Option<Residual>,
    /// (environment version, frame) of the last prefilter.
    made: Option<(u64, u64)>,
}

/// What `lighting_for` derives from an environment, applied only once all
/// of it was made (a failed `set_env` leaves the old lighting whole).
struct Lighting {
    reason: String,
    lights: Vec<Light>,
    table: LightTable,
    uses_maps: bool,
    residual: Option<Residual>,
}

#[derive(Clone, Debug)]
pub struct PassTiming {
    pub name: String,
    pub gpu_ms: f64,
}

#[derive(Clone, Debug)]
pub struct FrameTiming {
    pub index: u64,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub passes: Vec<PassTiming>,
    pub culled: Vec<Culled>,
}

impl FrameTiming {
    /// GPU time of the pass `name`, if it ran in this frame.
    pub fn pass_ms(&self, name: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.name == name).map(|p| p.gpu_ms)
    }
}

/// What the final frame's readback holds.
pub struct FrameImages {
    pub width: u32,
    pub height: u32,
    /// Linear RGBA, A = 1 on geometry and 0 on background.
    pub hdr: Vec<[f32; 4]>,
    /// Tonemapped sRGB RGBA8.
    pub display: Vec<u8>,
}

/// What `settings.capture` copies back (one host buffer each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CaptureItem {
    VoxelLevel(u32),
    Position,
    Normal,
    TracePosition,
    TraceNormal,
    TraceVisibility,
    Visibility,
}

/// The cone tracer's inputs and outputs of the last captured frame.
pub struct TraceCapture {
    pub grid: VoxelGrid,
    /// Every voxel level, `[z][y][x]` unorm8.
    pub voxel_levels: Vec<Vec<u8>>,
    pub trace_size: [u32; 2],
    /// Full-resolution world position (the G-buffer's; w = 1 on geometry).
    pub position: Vec<[f32; 4]>,
    /// Trace-resolution world position (xyz, w = 1 on geometry) and normal
    /// (xyz, w = 1 on geometry).
    pub trace_position: Vec<[f32; 4]>,
    pub trace_normal: Vec<[f32; 4]>,
    /// Visibility tiles at the trace resolution and at full resolution.
    pub trace_visibility: Vec<[f32; 4]>,
    pub visibility: Vec<[f32; 4]>,
}

/// The G-buffer of the last captured frame (`settings.capture`, any method):
/// what every pixel is shaded at, for references computed outside the GPU.
pub struct GBufferCapture {
    pub size: [u32; 2],
    /// World position (xyz, w = 1 on geometry, 0 on background).
    pub position: Vec<[f32; 4]>,
    /// Shading normal as the resolve reads it (RGBA16F: unit to ~1e-3, facing the camera).
    pub normal: Vec<[f32; 4]>,
}

/// RGBA16F → f32 (the normal images).
fn halves_to_rgba(bytes: &[u8]) -> Vec<[f32; 4]> {
    let half = |b: [u8; 2]| exr::prelude::f16::from_bits(u16::from_le_bytes(b)).to_f32();
    bytes.chunks_exact(8).map(|c| std::array::from_fn(|i| half([c[2 * i], c[2 * i + 1]]))).collect()
}

/// RGBA16 snorm → f32 (the visibility images).
fn snorm16_to_rgba(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(8)
        .map(|c| std::array::from_fn(|i| (i16::from_le_bytes([c[2 * i], c[2 * i + 1]]) as f32 / 32767.0).max(-1.0)))
        .collect()
}

pub struct Renderer {
    pub gpu: Gpu,
    gbuffer: GBufferPass,
    env_irradiance: EnvIrradiancePass,
    resolve: ResolvePass,
    tonemap: TonemapPass,
    scene: SceneGpu,
    env: EnvGpu,
    irradiance: Image,
    /// Bumped when the environment changes; the prefilter runs when the map lags.
    env_version: u64,
    irradiance_made: Option<(u64, u64)>,
    states: ResourceStates,
    frames: Vec<FrameResources>,
    frame_index: u64,
    hdr_readback: Option<Buffer>,
    display_readback: Option<Buffer>,
    readback_size: Option<[u32; 2]>,
    voxels: Option<Voxels>,
    /// `multi` only.
    sector_maps: Option<SectorMaps>,
    /// The cones and the sector layout traced (N = 1 for the baselines) and
    /// prefiltered.
    cone_table: ConeTable,
    lights: Vec<Light>,
    light_table: LightTable,
    /// Why lights were (not) extracted.
    pub light_reason: String,
    /// 1×1 visibility of ones: what the resolve reads when nothing is traced.
    unit_visibility: Image,
    /// Host buffers of `settings.capture`, by resource.
    capture_buffers: Vec<(CaptureItem, Buffer)>,
    pub timings: Vec<FrameTiming>,
    /// Size, camera, trace parameters and the visibility views may change
    /// between frames; what `MadeFor` lists may not (`render_frame` says so).
    pub settings: RenderSettings,
    made_for: MadeFor,
}

impl Renderer {
    pub fn new(
        gpu: &Gpu,
        shaders: &Shaders,
        scene: &Scene,
        env: &EnvMap,
        settings: RenderSettings,
    ) -> Result<Renderer> {
        check_settings(&settings)?;
        let frames = (0..FRAMES_IN_FLIGHT).map(|i| FrameResources::new(gpu, i, MAX_PASSES)).collect::<Result<_>>()?;
        let traces = settings.traces();
        let cone_set = ConeSet::new(settings.cones).map_err(Error::Invalid)?;
        // The baselines trace the same cones as one sector.
        let trace_sectors = if settings.method == Method::Multi { settings.sectors } else { 1 };
        let layout = SectorLayout::new(&cone_set, trace_sectors).map_err(Error::Invalid)?;
        if let Some(DebugView::Sector(i)) = settings.debug_view {
            if i as usize >= trace_sectors {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: the {} method traces {trace_sectors} sector(s)",
                    settings.method.name()
                )));
            }
        }
        // Only what a pass will read is built: voxels serve occlusion and the voxel view.
        let voxels = if traces || settings.debug_view == Some(DebugView::Voxels) {
            let grid = VoxelGrid::enclosing(scene.bounds(), settings.voxels).map_err(Error::Invalid)?;
            Some(Voxels {
                grid,
                image: VoxelizePass::create_volume(gpu, &grid)?,
                voxelize: VoxelizePass::new(gpu, shaders, settings.voxelizer)?,
                mips: VoxelMipsPass::new(gpu, shaders)?,
                debug: match settings.debug_view {
                    Some(DebugView::Voxels) => Some(VoxelDebugPass::new(gpu, shaders)?),
                    _ => None,
                },
                tracing: match traces {
                    true => Some(TracingPasses {
                        downsample: GBufferDownsamplePass::new(gpu, shaders)?,
                        trace: ConeTracePass::new(gpu, shaders)?,
                        upsample: UpsamplePass::new(gpu, shaders)?,
                    }),
                    false => None,
                },
                made: None,
            })
        } else {
            None
        };
        let unit_visibility = Image::new(
            gpu,
            "unit visibility",
            ImageDesc::d2(VISIBILITY_FORMAT, 1, 1, vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST),
        )?;
        // snorm16 ones.
        upload_image(gpu, &unit_visibility, bytemuck::cast_slice(&[0x7fffu16; 4]))?;
        let mut r = Renderer {
            gpu: gpu.clone(),
            gbuffer: GBufferPass::new(gpu, shaders)?,
            env_irradiance: EnvIrradiancePass::new(gpu, shaders)?,
            resolve: ResolvePass::new(gpu, shaders)?,
            tonemap: TonemapPass::new(gpu, shaders)?,
            scene: SceneGpu::upload(gpu, scene)?,
            env: EnvGpu::upload(gpu, env)?,
            irradiance: EnvIrradiancePass::create_map(gpu)?,
            env_version: 0,
            irradiance_made: None,
            states: ResourceStates::default(),
            frames,
            frame_index: 0,
            hdr_readback: None,
            display_readback: None,
            readback_size: None,
            voxels,
            sector_maps: match settings.method {
                Method::Multi => Some(SectorMaps {
                    cut: LightExtractPass::new(gpu, shaders)?,
                    prefilter: EnvSectorsPass::new(gpu, shaders)?,
                    image: EnvSectorsPass::create_maps(gpu, settings.sectors as u32, settings.sector_map)?,
                    in_use: false,
                    residual: None,
                    made: None,
                }),
                _ => None,
            },
            cone_table: ConeTable::upload(gpu, &cone_set, &layout)?,
            lights: Vec::new(),
            light_table: LightTable::upload(gpu, &[])?,
            light_reason: String::new(),
            unit_visibility,
            capture_buffers: Vec::new(),
            timings: Vec::new(),
            made_for: MadeFor::of(&settings),
            settings,
        };
        r.prepare_lighting(env)?;
        Ok(r)
    }

    /// Light extraction and the sector maps for `multi`; the baselines light
    /// with the classic map of the original environment.
    /// Called with no frame in flight (construction, `set_env`).
    fn prepare_lighting(&mut self, env: &EnvMap) -> Result<()> {
        let lighting = self.lighting_for(env)?;
        self.apply(lighting);
        Ok(())
    }

    fn lighting_for(&self, env: &EnvMap) -> Result<Lighting> {
        let s = &self.settings;
        if s.method != Method::Multi {
            return Ok(Lighting {
                reason: format!("{}: lit by the classic map of the original environment", s.method.name()),
                lights: Vec::new(),
                table: LightTable::upload(&self.gpu, &[])?,
                uses_maps: false,
                residual: None,
            });
        }
        let extraction = extract_up_to(env, s.max_lights);
        Ok(Lighting {
            table: LightTable::upload(&self.gpu, &extraction.lights)?,
            residual: Residual::new(&self.gpu, env, &extraction)?,
            // N = 1 without lights: the one sector map is the classic map.
            uses_maps: s.sectors > 1 || !extraction.lights.is_empty(),
            reason: extraction.reason,
            lights: extraction.lights,
        })
    }

    fn apply(&mut self, lighting: Lighting) {
        if let Some(m) = &mut self.sector_maps {
            if let Some(old) = m.residual.take() {
                // New buffers may take the old residual's names.
                for name in old.tables.resource_names() {
                    self.states.forget(&name);
                }
            }
            m.in_use = lighting.uses_maps;
            m.residual = lighting.residual;
            m.made = None;
        }
        self.light_reason = lighting.reason;
        self.lights = lighting.lights;
        self.light_table = lighting.table;
    }

    /// The extracted lights `multi` adds explicitly (empty for the baselines).
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    pub fn triangles(&self) -> usize {
        self.scene.triangles
    }

    /// The voxel grid and which conservative rasterization fills it, if the frame uses voxels.
    pub fn voxel_setup(&self) -> Option<(VoxelGrid, VoxelizerChoice)> {
        self.voxels.as_ref().map(|v| (v.grid, v.voxelize.kind))
    }

    /// Replaces the environment; the next frame prefilters it again.
    /// On error the renderer keeps the old environment.
    pub fn set_env(&mut self, env: &EnvMap) -> Result<()> {
        self.wait_all()?;
        let gpu_env = EnvGpu::upload(&self.gpu, env)?;
        let lighting = self.lighting_for(env)?;
        self.env = gpu_env;
        self.env_version += 1;
        self.apply(lighting);
        Ok(())
    }

    pub fn env_gpu(&self) -> &EnvGpu {
        &self.env
    }

    pub fn env_irradiance_pass(&self) -> &EnvIrradiancePass {
        &self.env_irradiance
    }

    /// The irradiance map as the resolve reads it, at world normals. Needs a
    /// rendered frame (the map is prefiltered in the first one).
    pub fn sample_irradiance_map(&mut self, shaders: &Shaders, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        if !matches!(self.irradiance_made, Some((v, _)) if v == self.env_version) {
            return Err(Error::Invalid("the irradiance map is made by the first frame; render one first".into()));
        }
        self.wait_all()?;
        crate::passes::probe::PrefilteredLookup::new(&self.gpu, shaders)?.sample(&self.gpu, &self.irradiance, normals)
    }

    /// The sector maps as the resolve reads them, E_1..E_N per normal; None
    /// where the resolve reads the classic map instead (the baselines, and
    /// multi with N = 1 and no light). Needs a rendered frame.
    pub fn sample_sector_maps(
        &mut self,
        shaders: &Shaders,
        normals: &[[f32; 3]],
    ) -> Result<Option<Vec<Vec<[f32; 3]>>>> {
        let Some(m) = self.sector_maps.as_ref().filter(|m| m.in_use) else { return Ok(None) };
        if !matches!(m.made, Some((v, _)) if v == self.env_version) {
            return Err(Error::Invalid("the sector maps are made by the first frame; render one first".into()));
        }
        self.wait_all()?;
        let lookup = crate::passes::probe::TilesLookup::new(&self.gpu, shaders)?;
        let m = self.sector_maps.as_ref().expect("checked above");
        lookup.sample(&self.gpu, &m.image, self.cone_table.sectors, normals).map(Some)
    }

    /// Builds this frame's graph. `readback` adds the copy of the HDR and
    /// display images for the CPU.
    fn build<'a>(&'a self, states: &ResourceStates, readback: bool) -> FrameGraph<'a> {
        let s = &self.settings;
        let mut g = FrameGraph::new();
        let env = g.import_image("env", &self.env.image, ImportState::Ready);
        let irradiance = g.import_image("irradiance_map", &self.irradiance, states.import("irradiance_map"));
        match self.irradiance_made {
            Some((version, frame)) if version == self.env_version => {
                g.skip("env_irradiance", format!("environment unchanged since frame {frame}"));
            }
            _ => self.env_irradiance.add(&mut g, &self.env.tables, states, irradiance),
        }
        let (maps, map_tiles) = self.add_sector_maps(&mut g, states, irradiance);
        let scene = self.scene.import(&mut g);
        let gb = self.gbuffer.add(&mut g, &self.scene, scene, &s.camera, s.size);
        let mut voxel_image = None;
        match &self.voxels {
            Some(v) => {
                let image = g.import_image("voxels", &v.image, states.import("voxels"));
                match v.made {
                    Some(frame) => g.skip("voxelize", format!("scene static since frame {frame}")),
                    None => {
                        v.voxelize.add(&mut g, &self.scene, scene, v.grid, image);
                        v.mips.add(&mut g, v.grid, image);
                    }
                }
                voxel_image = Some((v, image));
            }
            None => g.skip("voxelize", "no pass reads voxels (method none and no voxel view)"),
        }
        let mut captured: Vec<(CaptureItem, ResourceId, u32)> =
            vec![(CaptureItem::Position, gb.position, 0), (CaptureItem::Normal, gb.normal, 0)];
        let tracing = voxel_image.and_then(|(v, image)| v.tracing.as_ref().map(|t| (v, t, image)));
        let visibility = match tracing {
            Some((v, t, image)) => {
                let inputs = t.downsample.add(&mut g, gb, s.size, s.trace_factor);
                captured.push((CaptureItem::TracePosition, inputs.position, 0));
                captured.push((CaptureItem::TraceNormal, inputs.normal, 0));
                for k in 0..v.grid.mip_levels() {
                    captured.push((CaptureItem::VoxelLevel(k), image, k));
                }
                let job = TraceJob {
                    inputs,
                    voxels: image,
                    grid: v.grid,
                    cones: &self.cone_table,
                    lights: &self.light_table,
                    params: s.trace,
                };
                let low = t.trace.add(&mut g, job);
                let tiles = visibility_tiles(self.cone_table.sectors, self.light_table.count);
                let full = t.upsample.add(&mut g, gb, inputs, low, tiles, s.camera.eye, s.size);
                captured.push((CaptureItem::TraceVisibility, low, 0));
                captured.push((CaptureItem::Visibility, full, 0));
                full
            }
            None => {
                g.skip("cone_trace", "method none: nothing is occluded");
                g.import_image("unit visibility", &self.unit_visibility, ImportState::Ready)
            }
        };
        let view = match s.debug_view {
            Some(DebugView::Ao) => ResolveView::Ao,
            Some(DebugView::Sector(i)) => ResolveView::Sector(i),
            Some(DebugView::BentNormal) => ResolveView::BentNormal,
            Some(DebugView::Lights) => ResolveView::Lights,
            Some(DebugView::Voxels) | None => ResolveView::Shaded,
        };
        let job = ResolveJob {
            gb,
            maps,
            map_tiles,
            env,
            visibility,
            lights: &self.light_table,
            method: s.method,
            view,
            camera: &s.camera,
            size: s.size,
            quantity: s.quantity,
        };
        let mut hdr = self.resolve.add(&mut g, job);
        // Built only for the voxel view. The shaded image is then no longer
        // a sink: the graph culls the shading passes.
        if let Some((v, debug, image)) = voxel_image.and_then(|(v, image)| v.debug.as_ref().map(|d| (v, d, image))) {
            hdr = debug.add(&mut g, image, v.grid, s.debug_level, &s.camera, s.size);
        }
        let display = self.tonemap.add(&mut g, hdr, s.size, s.exposure);
        g.export(display);
        if readback {
            if let (Some(h), Some(d)) = (&self.hdr_readback, &self.display_readback) {
                let copy = |image, buffer, name: &str| readback::Copy { image, mip: 0, buffer, name: name.into() };
                let mut copies = vec![copy(hdr, h, "hdr readback"), copy(display, d, "display readback")];
                for (item, buffer) in &self.capture_buffers {
                    if let Some(&(_, image, mip)) = captured.iter().find(|c| c.0 == *item) {
                        copies.push(readback::Copy { image, mip, buffer, name: buffer.name.clone() });
                    }
                }
                readback::add(&mut g, states, copies);
            }
        }
        g
    }

    /// The irradiance maps the resolve reads and their tile count: the
    /// classic map for the baselines (and for multi with N = 1 and no
    /// lights), else the sector maps, prefiltered when the environment changed.
    fn add_sector_maps<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        states: &ResourceStates,
        irradiance: ResourceId,
    ) -> (ResourceId, u32) {
        let s = &self.settings;
        if s.method == Method::Multi && self.lights.is_empty() {
            g.skip("light_extract", self.light_reason.clone());
        }
        let Some(m) = self.sector_maps.as_ref().filter(|m| m.in_use) else {
            let reason = match s.method {
                Method::Multi => "N = 1 without lights: the one sector map is the classic map".to_string(),
                other => format!("method {}: the classic map only", Method::name(other)),
            };
            g.skip("env_sectors", reason);
            return (irradiance, 1);
        };
        let maps = g.import_image("sector_maps", &m.image, states.import("sector_maps"));
        match m.made {
            Some((version, frame)) if version == self.env_version => {
                if m.residual.is_some() {
                    g.skip("light_extract", format!("environment unchanged since frame {frame}"));
                }
                g.skip("env_sectors", format!("environment and layout unchanged since frame {frame}"));
            }
            _ => {
                // Both run in the frame that (re)makes the maps.
                let tables = match &m.residual {
                    Some(r) => {
                        m.cut.add(g, &self.env.tables, r, states);
                        &r.tables
                    }
                    None => &self.env.tables,
                };
                m.prefilter.add(g, tables, states, &self.cone_table, maps, s.sector_map);
            }
        }
        (maps, self.cone_table.sectors)
    }

    /// The compiled graph of the next frame, as Graphviz DOT.
    pub fn dot(&self) -> Result<String> {
        let g = self.build(&self.states, false);
        let compiled = g.compile()?;
        Ok(to_dot(&g.desc, &compiled, &g.skipped))
    }

    /// Records and submits one frame; returns without waiting for the GPU.
    pub fn render_frame(&mut self, readback: bool) -> Result<()> {
        if MadeFor::of(&self.settings) != self.made_for {
            return Err(Error::Invalid(format!(
                "settings changed after the renderer was made: it was made for {:?}, the frame asks for {:?}; \
                 make a new Renderer for these",
                self.made_for,
                MadeFor::of(&self.settings)
            )));
        }
        check_settings(&self.settings)?;
        if readback {
            let [w, h] = self.settings.size;
            let px = w as u64 * h as u64;
            if self.hdr_readback.as_ref().map(|b| b.size < px * 16).unwrap_or(false) {
                // The old buffers may still be written by a frame in flight.
                self.wait_all()?;
            }
            readback::ensure(&self.gpu, &mut self.hdr_readback, "hdr readback", px * 16)?;
            readback::ensure(&self.gpu, &mut self.display_readback, "display readback", px * 4)?;
            self.readback_size = Some(self.settings.size);
            if self.settings.capture && self.capture_buffers.is_empty() {
                self.capture_buffers = self.make_capture_buffers()?;
            }
        }
        let slot = (self.frame_index % FRAMES_IN_FLIGHT as u64) as usize;
        if let Some(done) = self.frames[slot].begin()? {
            self.timings.push(frame_timing(done));
        }
        let index = self.frame_index;
        // The graph borrows the renderer's passes and resources; the slot it
        // records into is moved out for the duration.
        let mut frames = std::mem::take(&mut self.frames);
        let result = self.build(&self.states, readback).execute(&self.gpu, &mut frames[slot], index);
        self.frames = frames;
        let (executed, states) = result?;
        self.frames[slot].slot.submit()?;
        // Only a submitted frame changes what the next one starts from.
        if executed.passes.iter().any(|p| p == "env_irradiance") {
            self.irradiance_made = Some((self.env_version, index));
        }
        if let Some(m) = self.sector_maps.as_mut().filter(|_| executed.passes.iter().any(|p| p == "env_sectors")) {
            m.made = Some((self.env_version, index));
        }
        if let Some(v) = self.voxels.as_mut().filter(|_| executed.passes.iter().any(|p| p == "voxelize")) {
            v.made = Some(index);
        }
        self.states.commit(states);
        self.frames[slot].pending = Some(executed);
        self.frame_index += 1;
        Ok(())
    }

    fn capture_sizes(&self) -> Vec<(CaptureItem, u64)> {
        let s = &self.settings;
        let f = s.size[0] as u64 * s.size[1] as u64;
        let mut sizes = vec![(CaptureItem::Position, f * 16), (CaptureItem::Normal, f * 8)];
        let Some(v) = self.voxels.as_ref().filter(|_| s.traces()) else { return sizes };
        let [tw, th] = crate::passes::gbuffer_downsample::trace_size(s.size, s.trace_factor);
        let tiles = visibility_tiles(self.cone_table.sectors, self.light_table.count) as u64;
        let t = tw as u64 * th as u64;
        sizes.extend(
            (0..v.grid.mip_levels())
                .map(|k| (CaptureItem::VoxelLevel(k), ((v.grid.resolution >> k).max(1) as u64).pow(3).max(4))),
        );
        // At trace-scale 1 the trace inputs are the G-buffer's own images (same formats).
        sizes.extend([
            (CaptureItem::TracePosition, t * 16),
            (CaptureItem::TraceNormal, t * 8),
            (CaptureItem::TraceVisibility, t * tiles * 8),
            (CaptureItem::Visibility, f * tiles * 8),
        ]);
        sizes
    }

    fn make_capture_buffers(&self) -> Result<Vec<(CaptureItem, Buffer)>> {
        self.capture_sizes()
            .into_iter()
            .map(|(item, bytes)| {
                let name = format!("capture {item:?}");
                Buffer::new(
                    &self.gpu,
                    &name,
                    bytes,
                    vk::BufferUsageFlags::TRANSFER_DST,
                    crate::gpu::MemoryLocation::GpuToCpu,
                )
                .map(|b| (item, b))
            })
            .collect()
    }

    /// The bytes of one captured item of the last captured frame.
    fn read_captured(&self, item: CaptureItem) -> Result<Vec<u8>> {
        let size = self.capture_sizes().iter().find(|(i, _)| *i == item).map(|(_, n)| *n);
        let buffer = self.capture_buffers.iter().find(|(i, _)| *i == item).map(|(_, b)| b);
        match (size, buffer) {
            (Some(size), Some(b)) => Ok(b.read()?[..size as usize].to_vec()),
            _ => Err(Error::Invalid(format!("{item:?} was not captured (settings.capture and readback)"))),
        }
    }

    /// The G-buffer of the last frame rendered with readback and `settings.capture`.
    pub fn read_gbuffer(&mut self) -> Result<GBufferCapture> {
        self.wait_all()?;
        Ok(GBufferCapture {
            size: self.readback_size.unwrap_or(self.settings.size),
            position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&self.read_captured(CaptureItem::Position)?),
            normal: halves_to_rgba(&self.read_captured(CaptureItem::Normal)?),
        })
    }

    /// The trace inputs and outputs of the last frame rendered with readback
    /// and `settings.capture`.
    pub fn read_capture(&mut self) -> Result<TraceCapture> {
        self.wait_all()?;
        let (Some(v), false) = (self.voxels.as_ref(), self.capture_buffers.is_empty()) else {
            return Err(Error::Invalid("no frame was captured (settings.capture, a tracing method, readback)".into()));
        };
        let s = &self.settings;
        let read = |item: CaptureItem| self.read_captured(item);
        let voxel_levels = (0..v.grid.mip_levels())
            .map(|k| {
                let r = (v.grid.resolution >> k).max(1) as usize;
                read(CaptureItem::VoxelLevel(k)).map(|d| d[..r * r * r].to_vec())
            })
            .collect::<Result<_>>()?;
        Ok(TraceCapture {
            grid: v.grid,
            voxel_levels,
            trace_size: crate::passes::gbuffer_downsample::trace_size(s.size, s.trace_factor),
            position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&read(CaptureItem::Position)?),
            trace_position: bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&read(CaptureItem::TracePosition)?),
            trace_normal: halves_to_rgba(&read(CaptureItem::TraceNormal)?),
            trace_visibility: snorm16_to_rgba(&read(CaptureItem::TraceVisibility)?),
            visibility: snorm16_to_rgba(&read(CaptureItem::Visibility)?),
        })
    }

    /// Waits for every frame in flight and collects its timings.
    pub fn wait_all(&mut self) -> Result<()> {
        for f in &mut self.frames {
            f.slot.wait()?;
        }
        let mut done: Vec<FrameTiming> = Vec::new();
        for f in &mut self.frames {
            if let Some(d) = f.collect()? {
                done.push(frame_timing(d));
            }
        }
        done.sort_by_key(|t| t.index);
        self.timings.extend(done);
        Ok(())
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

impl Drop for Renderer {
    fn drop(&mut self) {
        // Passes and resources are dropped before the frame slots (field
        // order); the GPU must be done with them first.
        let _ = self.wait_all();
    }
}

pub(crate) fn frame_timing((frame, ms): (ExecutedFrame, Vec<f64>)) -> FrameTiming {
    FrameTiming {
        index: frame.index,
        gpu_total_ms: frame.gpu_total_ms,
        cpu_record_ms: frame.cpu_record_ms,
        passes: frame.passes.into_iter().zip(ms).map(|(name, gpu_ms)| PassTiming { name, gpu_ms }).collect(),
        culled: frame.culled,
    }
}

impl RenderSettings {
    /// Whether the frame traces cones (a method or a debug view needs visibility).
    pub fn traces(&self) -> bool {
        self.method.traces()
            || matches!(
                self.debug_view,
                Some(DebugView::Ao | DebugView::Sector(_) | DebugView::BentNormal | DebugView::Lights)
            )
    }
}

/// The settings a renderer's passes and tables are made for at
/// construction; the others (size, camera, trace parameters, views that
/// read the visibility) may change between frames.
#[derive(Clone, Copy, Debug, PartialEq)]
struct MadeFor {
    method: Method,
    cones: usize,
    sectors: usize,
    sector_map: [u32; 2],
    max_lights: usize,
    voxels: u32,
    voxelizer: VoxelizerChoice,
    voxel_view: bool,
}

impl MadeFor {
    fn of(s: &RenderSettings) -> MadeFor {
        MadeFor {
            method: s.method,
            cones: s.cones,
            sectors: s.sectors,
            sector_map: s.sector_map,
            max_lights: s.max_lights,
            voxels: s.voxels,
            voxelizer: s.voxelizer,
            voxel_view: s.debug_view == Some(DebugView::Voxels),
        }
    }
}

fn check_settings(s: &RenderSettings) -> Result<()> {
    if s.max_lights > crate::env::lights::MAX_LIGHTS {
        return Err(Error::Invalid(format!(
            "max lights {}: the shaders take at most {}",
            s.max_lights,
            crate::env::lights::MAX_LIGHTS
        )));
    }
    let [w, h] = s.size;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::Invalid(format!("image size {w}x{h} is outside 1..=16384")));
    }
    s.camera.validate().map_err(Error::Invalid)?;
    if !(s.exposure.is_finite() && s.exposure > 0.0) {
        return Err(Error::Invalid(format!("exposure {} must be positive and finite", s.exposure)));
    }
    s.trace.validate().map_err(Error::Invalid)?;
    if !crate::passes::gbuffer_downsample::TRACE_SCALES.iter().any(|(_, f)| *f == s.trace_factor) {
        return Err(Error::Invalid(format!("trace factor {}: expected 1, 2 or 4", s.trace_factor)));
    }
    Ok(())
}
