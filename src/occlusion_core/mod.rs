//! The occlusion core: everything between a G-buffer and the irradiance it
//! is lit by — the voxel pyramid, the prefiltered maps and extracted lights,
//! cone tracing, the upsample and the resolve — as a library. A host engine
//! records it into its own command buffer (`OcclusionCore::record`, see
//! docs/integration.md); the CLI renderer is another host, which wires it
//! into its own frame graph beside its G-buffer pass (`wiring`).
//!
//! Work done once per scene or environment is cached (`made`) and left out
//! of later frames with its reason.

mod frame_passes;
mod host;
mod instance_moves;
mod maps_io;
mod products;
pub mod settings;
mod slots;
mod voxel_handover;

pub use crate::gpu::HostDevice;
pub use crate::scene_gpu::{DrawBuffers, HostDraw, HostGeometry, IndexWidth, PositionFormat};
pub(crate) use frame_passes::{CaptureItem, FrameRequest};
pub use host::{FrameInputs, HostImage, SpecularOutput};
pub use instance_moves::Revoxelize;
pub(crate) use products::{Made, Product};
pub use settings::{CoreSettings, DebugView, FrameSettings, MapSize, DEFAULT_SECTORS};
use slots::FrameSlots;

use crate::env::lights::{extract_up_to, Light};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{upload_image, vk, Gpu, Image, ImageDesc};
use crate::graph::FrameResources;
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::occlusion::{Method, TraceParams};
use crate::passes::cone_trace::{ConeTracePass, VISIBILITY_FORMAT};
use crate::passes::env_irradiance::EnvIrradiancePass;
use crate::passes::env_sectors::EnvSectorsPass;
use crate::passes::env_tables::EnvGpu;
use crate::passes::gbuffer_downsample::GBufferDownsamplePass;
use crate::passes::light_extract::{LightExtractPass, Residual};
use crate::passes::position_from_depth::PositionFromDepthPass;
use crate::passes::resolve::ResolvePass;
use crate::passes::specular_occlusion::SpecularOcclusionPass;
use crate::passes::tables::{ConeTable, LightTable};
use crate::passes::upsample::UpsamplePass;
use crate::passes::voxel_debug::VoxelDebugPass;
use crate::passes::voxel_mips::VoxelMipsPass;
use crate::passes::voxelize::{VoxelizePass, VoxelizerChoice};
use crate::scene::Scene;
use crate::scene_gpu::SceneGpu;
use crate::shaders::Shaders;
use crate::voxel::{VoxelGrid, VoxelMips};

/// Timestamp pool capacity, in passes per frame.
const MAX_PASSES: u32 = 40;

/// The voxel grid of the scene and the passes that fill, show and trace it.
struct Voxels {
    grid: VoxelGrid,
    /// Level 0 (isotropic: every level).
    image: Image,
    /// Anisotropic: levels 0.. (`VoxelMipsPass::create_directional`).
    directional: Option<Image>,
    /// The voxelizer's face coverage of level 0.
    coverage: Image,
    /// `Revoxelize::Layered`: the voxels of the instances that never moved,
    /// made when an instance first moves.
    static_layer: Option<(Image, Image)>,
    voxelize: VoxelizePass,
    mips: VoxelMipsPass,
    /// The voxel view only.
    debug: Option<VoxelDebugPass>,
    /// Methods and views that trace only.
    tracing: Option<TracingPasses>,
}

/// Downsample, trace and upsample: what an occlusion method adds.
struct TracingPasses {
    downsample: GBufferDownsamplePass,
    trace: ConeTracePass,
    upsample: UpsamplePass,
}

impl Voxels {
    /// The grid, its images and passes where a pass will read voxels
    /// (occlusion and the voxel view); None otherwise.
    fn made_for(gpu: &Gpu, shaders: &Shaders, settings: &CoreSettings, scene: &SceneGpu) -> Result<Option<Voxels>> {
        let traces = settings.traces();
        if !(traces || settings.voxel_view) {
            return Ok(None);
        }
        let bounds = settings.voxel_bounds.unwrap_or(scene.bounds);
        let grid = VoxelGrid::enclosing(bounds, settings.voxels).map_err(Error::Invalid)?;
        let kind = settings.voxel_mips;
        Ok(Some(Voxels {
            grid,
            image: VoxelizePass::create_volume(gpu, &grid, VoxelMipsPass::voxel_image_levels(kind, &grid))?,
            directional: match kind {
                VoxelMips::Isotropic => None,
                VoxelMips::Anisotropic => Some(VoxelMipsPass::create_directional(gpu, &grid)?),
            },
            coverage: VoxelizePass::create_coverage(gpu, &grid)?,
            static_layer: None,
            voxelize: VoxelizePass::new(
                gpu,
                shaders,
                settings.voxelizer,
                scene.vertex_stride,
                (scene.position_offset, scene.position_format),
            )?,
            mips: VoxelMipsPass::new(gpu, shaders, kind)?,
            debug: match settings.voxel_view {
                true => Some(VoxelDebugPass::new(gpu, shaders)?),
                false => None,
            },
            tracing: match traces {
                true => Some(TracingPasses {
                    downsample: GBufferDownsamplePass::new(gpu, shaders)?,
                    trace: ConeTracePass::new(gpu, shaders, kind, &grid)?,
                    upsample: UpsamplePass::new(gpu, shaders)?,
                }),
                false => None,
            },
        }))
    }
}

/// The multi-irradiance maps of `multi` and the passes that make them.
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
    /// Where the current maps came from when a host loaded them
    /// (`load_sector_maps`) instead of the prefilter making them.
    loaded_from: Option<String>,
}

impl SectorMaps {
    /// `multi`'s maps and passes (None for the other methods); not in use
    /// until an environment's lighting says so.
    fn made_for(gpu: &Gpu, shaders: &Shaders, settings: &CoreSettings) -> Result<Option<SectorMaps>> {
        if settings.method != Method::Multi {
            return Ok(None);
        }
        Ok(Some(SectorMaps {
            cut: LightExtractPass::new(gpu, shaders)?,
            prefilter: EnvSectorsPass::new(gpu, shaders)?,
            image: EnvSectorsPass::create_maps(gpu, settings.sectors as u32, settings.sector_map.0)?,
            in_use: false,
            residual: None,
            loaded_from: None,
        }))
    }
}

/// A 1×1 image of `texel`: what a pass reads where nothing was made.
fn stand_in(gpu: &Gpu, name: &str, format: vk::Format, texel: &[u8]) -> Result<Image> {
    let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    let image = Image::new(gpu, name, ImageDesc::d2(format, 1, 1, usage))?;
    upload_image(gpu, &image, texel)?;
    Ok(image)
}

/// What `lighting_for` derives from an environment, applied only once all
/// of it was made (a failed `set_environment` leaves the old lighting whole).
struct Lighting {
    reason: String,
    /// As extracted: directions in the map.
    map_lights: Vec<Light>,
    /// In the world (`set_environment_rotation`).
    lights: Vec<Light>,
    table: LightTable,
    uses_maps: bool,
    residual: Option<Residual>,
}

/// The environment and what is made of it: its tables, the classic
/// irradiance map, the lights cut out of it and the sector maps (`multi`).
/// `set_environment` replaces what it holds.
struct EnvironmentProducts {
    env: EnvGpu,
    irradiance: Image,
    /// `multi` only.
    sector_maps: Option<SectorMaps>,
    env_digest: u64,
    /// The lights as extracted, directions in the map.
    map_lights: Vec<Light>,
    /// The same in the world: what the tracer and the resolve read.
    lights: Vec<Light>,
    light_table: LightTable,
    /// Why lights were (not) extracted.
    light_reason: String,
}

/// The scene's geometry on the GPU and the voxels made of it, with what
/// level 0 needs since it was last made; a new core may take it over
/// (`voxel_handover.rs`).
struct VoxelProducts {
    scene: SceneGpu,
    voxels: Option<Voxels>,
    /// What level 0 of the voxels needs since it was last made.
    voxel_dirty: instance_moves::Dirty,
    /// Per instance: whether it ever moved (the layered strategy draws it
    /// each frame instead of into the static voxels).
    moved_once: Vec<bool>,
}

/// Where the voxelized geometry comes from.
pub enum Geometry<'a> {
    /// Uploaded by the core (the upload helper).
    Scene(&'a Scene),
    /// The host's own vertex and index buffers and transforms.
    Host(HostGeometry),
}

/// Directional occlusion for a host engine's frames: made once on the
/// host's device (`new`), it voxelizes the scene, prefilters the
/// environment into sector maps and extracted lights, and each frame
/// (`record`) cone-traces the host's G-buffer and resolves the irradiance
/// into the host's output image, inside the host's command buffer. Work
/// that depends only on the scene or the environment is cached and left out
/// of later frames with its reason (`FrameTiming::culled`). See
/// docs/integration.md for the layouts, the synchronization and the frame
/// contract (`discard`, `take_timings`).
pub struct OcclusionCore {
    pub(crate) gpu: Gpu,
    settings: CoreSettings,
    env_irradiance: EnvIrradiancePass,
    resolve: ResolvePass,
    /// Hosts whose G-buffer has no position image.
    position_from_depth: PositionFromDepthPass,
    /// For hosts that ask for specular occlusion (`FrameInputs::specular`).
    specular: SpecularOcclusionPass,
    made: Made,
    /// The cones and the sector layout traced (N = 1 for the baselines) and prefiltered.
    cone_table: ConeTable,
    sector_layout: SectorLayout,
    /// What the sector-map key (`sector_maps_key`) is made of beyond the
    /// settings: the shader sources and the environment's content.
    shader_hash: String,
    /// 1×1 visibility of ones: what the resolve reads when nothing is traced.
    unit_visibility: Image,
    /// 1×1 white: the albedo of a host that has none (irradiance output).
    unit_albedo: Image,
    /// The environment and what is made of it.
    environment: EnvironmentProducts,
    /// The scene on the GPU and its voxels.
    geometry: VoxelProducts,
    /// The frames in flight and the states resources carry between them.
    slots: FrameSlots,
}

impl OcclusionCore {
    /// A core on a host engine's device (the library's entry point).
    /// `scene` is uploaded (the upload helper); `env` is a lat-long map
    /// (`EnvMap::load` reads an EXR path).
    pub fn new(host: HostDevice, geometry: Geometry, env: &EnvMap, settings: CoreSettings) -> Result<OcclusionCore> {
        let gpu = crate::gpu::Context::from_host(host)?;
        OcclusionCore::on(&gpu, &Shaders::embedded(), geometry, env, settings)
    }

    /// A core on a dirocc context (the CLI renderer's path).
    pub(crate) fn on(
        gpu: &Gpu,
        shaders: &Shaders,
        geometry: Geometry,
        env: &EnvMap,
        settings: CoreSettings,
    ) -> Result<Self> {
        settings.check()?;
        let scene = match &geometry {
            Geometry::Scene(scene) => SceneGpu::upload(gpu, scene)?,
            Geometry::Host(host) => SceneGpu::from_host(gpu, host)?,
        };
        let frames =
            (0..settings.frames_in_flight).map(|_| FrameResources::new(gpu, MAX_PASSES)).collect::<Result<_>>()?;
        let cone_set = ConeSet::new(settings.cones).map_err(Error::Invalid)?;
        // The baselines trace the same cones as one sector.
        let trace_sectors = if settings.method == Method::Multi { settings.sectors } else { 1 };
        let layout = SectorLayout::new(&cone_set, trace_sectors).map_err(Error::Invalid)?;
        let voxels = Voxels::made_for(gpu, shaders, &settings, &scene)?;
        // One instance per draw.
        let instance_count = scene.draws.len();
        // Made in this order (the literal below groups them by owner).
        let env_irradiance = EnvIrradiancePass::new(gpu, shaders)?;
        let resolve = ResolvePass::new(gpu, shaders, settings.output_format)?;
        let position_from_depth = PositionFromDepthPass::new(gpu, shaders)?;
        let specular = SpecularOcclusionPass::new(gpu, shaders)?;
        let env_gpu = EnvGpu::upload(gpu, env)?;
        let irradiance = EnvIrradiancePass::create_map(gpu)?;
        let sector_maps = SectorMaps::made_for(gpu, shaders, &settings)?;
        let cone_table = ConeTable::upload(gpu, &cone_set, &layout)?;
        let light_table = LightTable::upload(gpu, &[])?;
        let mut core = OcclusionCore {
            gpu: gpu.clone(),
            settings,
            env_irradiance,
            resolve,
            position_from_depth,
            specular,
            made: Made::default(),
            cone_table,
            sector_layout: layout,
            shader_hash: shaders.source_hash().to_string(),
            environment: EnvironmentProducts {
                env: env_gpu,
                irradiance,
                sector_maps,
                env_digest: maps_io::env_digest(env),
                map_lights: Vec::new(),
                lights: Vec::new(),
                light_table,
                light_reason: String::new(),
            },
            geometry: VoxelProducts {
                scene,
                voxels,
                voxel_dirty: instance_moves::Dirty::All,
                moved_once: vec![false; instance_count],
            },
            slots: FrameSlots::new(frames),
            // snorm16 ones.
            unit_visibility: stand_in(
                gpu,
                "unit visibility",
                VISIBILITY_FORMAT,
                bytemuck::cast_slice(&[0x7fffu16; 4]),
            )?,
            unit_albedo: stand_in(gpu, "unit albedo", crate::passes::gbuffer::ALBEDO_FORMAT, &[255; 4])?,
        };
        let lighting = core.lighting_for(env)?;
        core.apply(lighting);
        Ok(core)
    }

    /// The settings the core was made with (fixed for its life).
    pub fn settings(&self) -> &CoreSettings {
        &self.settings
    }

    fn lighting_for(&self, env: &EnvMap) -> Result<Lighting> {
        let s = &self.settings;
        if s.method != Method::Multi {
            return Ok(Lighting {
                reason: format!("{}: lit by the classic map of the original environment", s.method.name()),
                map_lights: Vec::new(),
                lights: Vec::new(),
                table: LightTable::upload(&self.gpu, &[])?,
                uses_maps: false,
                residual: None,
            });
        }
        let extraction = extract_up_to(env, s.max_lights);
        let lights = rotate_lights(&extraction.lights, self.environment_rotation());
        Ok(Lighting {
            table: LightTable::upload(&self.gpu, &lights)?,
            residual: Residual::new(&self.gpu, env, &extraction)?,
            // N = 1 without lights: the one sector map is the classic map.
            uses_maps: s.sectors > 1 || !extraction.lights.is_empty(),
            reason: extraction.reason,
            map_lights: extraction.lights,
            lights,
        })
    }

    fn apply(&mut self, lighting: Lighting) {
        if let Some(m) = &mut self.environment.sector_maps {
            if let Some(old) = m.residual.take() {
                // New buffers may take the old residual's names.
                for name in old.tables.resource_names() {
                    self.slots.states.forget(&name);
                }
            }
            m.in_use = lighting.uses_maps;
            m.residual = lighting.residual;
            if let Some(r) = &mut m.residual {
                r.tables.world_from_map = self.environment.env.tables.world_from_map;
            }
            m.loaded_from = None;
        }
        self.made.forget(Product::SectorMaps);
        self.environment.light_reason = lighting.reason;
        self.environment.map_lights = lighting.map_lights;
        self.environment.lights = lighting.lights;
        self.environment.light_table = lighting.table;
    }

    /// Replaces the environment (placed by the current
    /// `set_environment_rotation`); the next frame prefilters it again. No
    /// frame of this core may be in flight (the host waited for them). On
    /// error the core keeps the old environment.
    pub fn set_environment(&mut self, env: &EnvMap) -> Result<()> {
        let mut gpu_env = EnvGpu::upload(&self.gpu, env)?;
        gpu_env.tables.world_from_map = self.environment_rotation();
        let lighting = self.lighting_for(env)?;
        self.environment.env = gpu_env;
        self.environment.env_digest = maps_io::env_digest(env);
        self.made.env_version += 1;
        self.apply(lighting);
        Ok(())
    }

    /// Turns the environment in the world: the map's direction d (its +Y
    /// up, its centre along −Z, docs/design.md §3) is seen along
    /// `world_from_map · d`, for every later frame and environment (the
    /// identity when the core is made). The prefilters integrate in the
    /// world's frames and the lights turn with the map, so this is the
    /// image of a map resampled by the rotation, without resampling it.
    /// The next frame prefilters again, as after `set_environment` (without
    /// its uploads but the light table's); no frame of this core may be in
    /// flight. A matrix that is not a rotation is refused, the old kept.
    pub fn set_environment_rotation(&mut self, world_from_map: glam::Mat3) -> Result<()> {
        check_rotation(world_from_map)?;
        let lights = rotate_lights(&self.environment.map_lights, world_from_map);
        let table = LightTable::upload(&self.gpu, &lights)?;
        let e = &mut self.environment;
        e.env.tables.world_from_map = world_from_map;
        if let Some(m) = &mut e.sector_maps {
            if let Some(r) = &mut m.residual {
                r.tables.world_from_map = world_from_map;
            }
            m.loaded_from = None;
        }
        e.lights = lights;
        e.light_table = table;
        self.made.env_version += 1;
        self.made.forget(Product::SectorMaps);
        Ok(())
    }

    /// The environment's rotation (`set_environment_rotation`).
    pub fn environment_rotation(&self) -> glam::Mat3 {
        self.environment.env.tables.world_from_map
    }

    /// The extracted lights `multi` adds explicitly (empty for the baselines),
    /// their directions in the world.
    pub fn lights(&self) -> &[Light] {
        &self.environment.lights
    }

    /// Why lights were (not) extracted.
    pub fn light_reason(&self) -> &str {
        &self.environment.light_reason
    }

    /// Triangles of the geometry the core voxelizes.
    pub fn triangles(&self) -> usize {
        self.geometry.scene.triangles
    }

    /// The voxel grid and which conservative rasterization fills it, if frames use voxels.
    pub fn voxel_setup(&self) -> Option<(VoxelGrid, VoxelizerChoice)> {
        self.geometry.voxels.as_ref().map(|v| (v.grid, v.voxelize.kind))
    }

    /// The anisotropic pyramid's voxel depth for a frame's density (None: isotropic).
    pub(crate) fn voxel_depth(&self, trace: &TraceParams) -> Option<f32> {
        (self.settings.voxel_mips == VoxelMips::Anisotropic)
            .then(|| crate::voxel::directional::voxel_depth(trace.density))
    }

    pub(crate) fn scene(&self) -> &SceneGpu {
        &self.geometry.scene
    }

    pub(crate) fn env_gpu(&self) -> &EnvGpu {
        &self.environment.env
    }

    pub(crate) fn env_irradiance_pass(&self) -> &EnvIrradiancePass {
        &self.env_irradiance
    }

    /// Sector count of the traced layout (1 for the baselines).
    pub fn traced_sectors(&self) -> u32 {
        self.cone_table.sectors
    }

    /// The irradiance map as the resolve reads it, at world normals. Needs a
    /// completed frame (the map is prefiltered in the first one).
    pub(crate) fn sample_irradiance_map(&self, shaders: &Shaders, normals: &[[f32; 3]]) -> Result<Vec<[f32; 3]>> {
        if self.made.fresh(Product::IrradianceMap).is_none() {
            return Err(Error::Invalid("the irradiance map is made by the first frame; render one first".into()));
        }
        crate::passes::probe::PrefilteredLookup::new(&self.gpu, shaders)?.sample(
            &self.gpu,
            &self.environment.irradiance,
            normals,
        )
    }

    /// The sector maps as the resolve reads them, E_1..E_N per normal; None
    /// where the resolve reads the classic map instead (the baselines, and
    /// multi with N = 1 and no light). Needs a completed frame.
    pub(crate) fn sample_sector_maps(
        &self,
        shaders: &Shaders,
        normals: &[[f32; 3]],
    ) -> Result<Option<Vec<Vec<[f32; 3]>>>> {
        let Some(m) = self.environment.sector_maps.as_ref().filter(|m| m.in_use) else { return Ok(None) };
        if self.made.fresh(Product::SectorMaps).is_none() {
            return Err(Error::Invalid("the sector maps are made by the first frame; render one first".into()));
        }
        let lookup = crate::passes::probe::TilesLookup::new(&self.gpu, shaders)?;
        lookup.sample(&self.gpu, &m.image, self.cone_table.sectors, normals).map(Some)
    }
}

/// `lights` with their directions turned by `world_from_map`.
fn rotate_lights(lights: &[Light], world_from_map: glam::Mat3) -> Vec<Light> {
    let r = world_from_map.as_dmat3();
    let turn = |l: &Light| Light { direction: (r * glam::DVec3::from(l.direction)).normalize().to_array(), ..*l };
    lights.iter().map(turn).collect()
}

/// A rotation to f32 precision: finite, orthonormal, determinant +1.
fn check_rotation(m: glam::Mat3) -> Result<()> {
    let off = (m.transpose() * m - glam::Mat3::IDENTITY).to_cols_array().iter().fold(0.0f32, |a, v| a.max(v.abs()));
    if !m.is_finite() || off > 1e-5 || m.determinant() < 0.0 {
        return Err(Error::Invalid(format!(
            "set_environment_rotation: {m:?} is not a rotation (|MᵀM − I| = {off:.1e}, det {:.4})",
            m.determinant()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::check_rotation;
    use glam::{Mat3, Vec3};

    #[test]
    fn only_rotations_place_the_environment() {
        check_rotation(Mat3::IDENTITY).unwrap();
        check_rotation(Mat3::from_axis_angle(Vec3::new(1.0, -2.0, 0.5).normalize(), 2.3)).unwrap();
        let mirror = Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0));
        let sheared = Mat3::from_cols(Vec3::X, Vec3::new(0.1, 1.0, 0.0), Vec3::Z);
        let scaled = Mat3::from_diagonal(Vec3::splat(2.0));
        let nan = Mat3::from_cols(Vec3::NAN, Vec3::Y, Vec3::Z);
        for m in [mirror, sheared, scaled, nan] {
            let e = check_rotation(m).expect_err("refused").to_string();
            assert!(e.contains("set_environment_rotation") && e.contains("is not a rotation"), "{e}");
        }
    }
}
