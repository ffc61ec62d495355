//! The command-line arguments several commands share: the device, and the
//! render flags (`render`, `graph`, `reference`, `decompose`, `view`, the
//! sweep's rows), with their parsers and the checks that need no file and
//! no device.

use crate::env::DEFAULT_ENV;
use crate::error::{Error, Result};
use crate::occlusion::{Method, TraceParams, VoxelFilter};
use crate::occlusion_core::Revoxelize;
use crate::passes::gbuffer_downsample::trace_factor;
use crate::passes::resolve::OutputQuantity;
use crate::passes::voxelize::VoxelizerChoice;
use crate::renderer::{DebugView, DEFAULT_SECTORS};
use crate::scene::motion::AnimateSpec;
use crate::voxel::VoxelMips;
use clap::{Args, Parser};
use glam::Vec3;
use std::path::PathBuf;

/// Where `render` writes when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/default.png";

pub fn parse_size(s: &str) -> std::result::Result<[u32; 2], String> {
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    match parts.as_slice() {
        [w, h] => Ok([
            w.trim().parse().map_err(|e| format!("{s:?}: {e}"))?,
            h.trim().parse().map_err(|e| format!("{s:?}: {e}"))?,
        ]),
        _ => Err(format!("expected WxH, got {s:?}")),
    }
}

pub fn parse_max_lights(s: &str) -> std::result::Result<usize, String> {
    let max = crate::env::lights::MAX_LIGHTS;
    match s.parse::<usize>() {
        Ok(n) if n <= max => Ok(n),
        _ => Err(format!("{s:?}: expected 0 to {max} (the shaders take at most {max} lights)")),
    }
}

/// Refused while parsing, so the message names the flag (the renderer's
/// own check can only say "image size").
fn image_side(s: &str) -> std::result::Result<u32, String> {
    let max = crate::renderer::MAX_IMAGE_SIDE;
    match s.trim().parse::<i64>() {
        Ok(v) if (1..=max as i64).contains(&v) => Ok(v as u32),
        Ok(v) => Err(format!("{v} pixels: expected 1 to {max}")),
        Err(e) => Err(format!("{s:?}: {e}")),
    }
}

pub fn parse_resolution(s: &str) -> std::result::Result<u32, String> {
    let r: u32 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if crate::voxel::RESOLUTIONS.contains(&r) {
        Ok(r)
    } else {
        Err(format!("{r}: expected one of {:?}", crate::voxel::RESOLUTIONS))
    }
}

#[derive(Args, Debug, Clone, Default)]
pub struct DeviceArgs {
    /// Vulkan device by index or by (case-insensitive) part of its name.
    /// Default: the first discrete GPU, else the first device.
    #[arg(long, value_name = "NAME|INDEX")]
    pub device: Option<String>,
    /// Enable the Khronos validation layer with synchronization validation.
    #[arg(long)]
    pub validate: bool,
}

#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// glTF 2.0 scene (.glb/.gltf), or `generated:N` (a field of spheres of
    /// about N triangles). Default: the embedded procedural scene.
    #[arg(long, value_name = "PATH|generated:N")]
    pub scene: Option<String>,
    /// Lat-long OpenEXR environment. Default: assets/env/sky.exr.
    #[arg(long, value_name = "PATH")]
    pub env: Option<PathBuf>,
    /// Image width in pixels (1 to 16384).
    #[arg(long, default_value_t = 1280, value_parser = image_side, allow_hyphen_values = true)]
    pub width: u32,
    /// Image height in pixels (1 to 16384).
    #[arg(long, default_value_t = 720, value_parser = image_side, allow_hyphen_values = true)]
    pub height: u32,
    /// Camera position (default: framing the scene bounds; for the default
    /// scene 2.8,2.3,4.4 looking at 0,0.45,0.2).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// Point looked at (default: the centre of the scene bounds).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// Camera up vector (default: the glTF camera's, else 0,1,0).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees (default: the glTF camera's, else 45).
    #[arg(long, value_name = "DEG")]
    pub fov_y: Option<f32>,
    /// Frames to render (timings are medians over them).
    #[arg(long, default_value_t = 1)]
    pub frames: u32,
    /// Frames rendered before the --frames measured ones: listed in the
    /// profile as warmup, left out of its summary.
    #[arg(long, value_name = "W", default_value_t = 0)]
    pub warmup: u32,
    /// Seconds of scene time between frames: frame i shows the scene's
    /// glTF animations and the --animate motions at i × S.
    #[arg(long, value_name = "S", default_value_t = 1.0 / 30.0, allow_hyphen_values = true)]
    pub time_step: f32,
    /// Moves a glTF node (and what lies below it) or an instance by name:
    /// `spin` turns it about its own vertical axis, `orbit` circles the
    /// scene's centre. Repeatable.
    #[arg(long, value_name = "NODE:spin|orbit")]
    pub animate: Vec<AnimateSpec>,
    /// How the voxels follow what moved: full (voxelize everything again),
    /// layered (a static volume made once plus the moving instances), or
    /// region (clear and refill only the voxels they covered and cover).
    #[arg(long, value_enum, default_value_t = Revoxelize::default())]
    pub revoxelize: Revoxelize,
    /// Output image: .png (tonemapped) or .exr (linear RGBA, A = 1 on geometry).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_OUT)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value_t = OutputQuantity::Radiance)]
    pub output_quantity: OutputQuantity,
    /// Exposure multiplier applied before tonemapping (PNG only).
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
    /// Per-frame, per-pass GPU timings as JSON (design.md §6).
    #[arg(long, value_name = "PATH")]
    pub profile: Option<PathBuf>,
    /// Chrome trace-event JSON of the same timestamps (opens in Perfetto).
    #[arg(long, value_name = "PATH")]
    pub trace: Option<PathBuf>,
    /// Folder of the sector-map cache (multi): maps prefiltered once for an
    /// environment and settings are loaded in later runs. Default:
    /// $DIROCC_CACHE_DIR, else $XDG_CACHE_HOME/dirocc, else ~/.cache/dirocc.
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Prefilter the sector maps even when the cache holds them, and store
    /// nothing (to time the prefilter).
    #[arg(long)]
    pub no_cache: bool,
    /// Whether the cache's default folder applies: set by the command line;
    /// a library caller caches only in a `cache_dir` it names.
    #[arg(skip)]
    pub default_cache: bool,
    /// Voxel grid resolution per axis (used by passes that need voxels).
    #[arg(long, default_value_t = 256, value_parser = parse_resolution)]
    pub voxels: u32,
    /// Conservative rasterization for voxelization: hardware when available.
    #[arg(long, value_enum, default_value_t = VoxelizerChoice::Auto)]
    pub voxelizer: VoxelizerChoice,
    /// Occlusion method: none, ao (E(n)·AO), bent-normal (E(bent)·AO) or
    /// multi (Σ V_i E_i(n) + extracted lights). All trace the same cones.
    #[arg(long, value_enum, default_value_t = Method::Multi)]
    pub method: Method,
    /// Size of each sector map (lat-long, pole-aligned rows).
    #[arg(long = "sector-map", value_name = "WxH", default_value = "64x32", value_parser = parse_size)]
    pub sector_map: [u32; 2],
    /// Sector count N for multi (must divide --cones).
    #[arg(long, default_value_t = DEFAULT_SECTORS)]
    pub sectors: usize,
    /// Most lights extracted from a map that calls for it (0..=8, 0 = off);
    /// each adds one cone per trace pixel.
    #[arg(long = "max-lights", value_name = "L", default_value_t = crate::env::lights::MAX_LIGHTS, value_parser = parse_max_lights)]
    pub max_lights: usize,
    /// Cone count K: 6, 9, 15 or 24.
    #[arg(long, default_value_t = 15)]
    pub cones: usize,
    /// Cone-tracing resolution per axis: 1, 0.5 (a quarter of the pixels, as
    /// in the paper) or 0.25. Below 1 a depth-aware upsample follows.
    #[arg(long, default_value_t = 0.5)]
    pub trace_scale: f32,
    /// Cone step as a fraction of the cone footprint (diameter).
    #[arg(long, default_value_t = TraceParams::default().step)]
    pub cone_step: f32,
    /// Step of the samples the self-occlusion guard holds to half their
    /// cone's footprint or less (cones near the horizon), as a fraction of
    /// their footprint; equal to --cone-step to step them like the others.
    #[arg(long, default_value_t = crate::occlusion::DEFAULT_GUARD_STEP)]
    pub guard_step: f32,
    /// Cone opacity model: 0 = coverage (classic; opaque voxels in the
    /// anisotropic pyramid), σ > 0 = density with optical depth σ per
    /// voxel of surface. Default: the pyramid's (`TraceParams::default_for`).
    #[arg(long)]
    pub cone_density: Option<f32>,
    /// Voxel lookups: hardware trilinear, or exact float weights from texel fetches.
    #[arg(long, value_enum, default_value_t = VoxelFilter::Hardware)]
    pub voxel_filter: VoxelFilter,
    /// Voxel pyramid above level 0: isotropic (one coverage per voxel) or
    /// anisotropic (an opacity per axis, sampled by the cone's direction).
    #[arg(long, value_enum, default_value_t = VoxelMips::default())]
    pub voxel_mips: VoxelMips,
    /// Show an intermediate image instead of the shaded frame: voxels, ao,
    /// sector:I, bent-normal, lights.
    #[arg(long, value_name = "VIEW")]
    pub debug_view: Option<DebugView>,
    /// Mip level for `--debug-view voxels` (0 = full resolution).
    #[arg(long, default_value_t = 0)]
    pub debug_level: u32,
    /// Compile GLSL from this directory at start-up instead of the embedded SPIR-V.
    #[arg(long, value_name = "DIR")]
    pub shader_dir: Option<PathBuf>,
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

impl RenderArgs {
    /// The checks of the render flags that need no file and no device,
    /// shared by every command that takes them (render, graph, reference,
    /// decompose, through [`Loaded::new`]): a flag that cannot work is
    /// refused, saying why, before anything is loaded. `graph` used to
    /// accept what `render` refused.
    /// `--cone-density`, or the chosen pyramid's default.
    pub fn density(&self) -> f32 {
        self.cone_density.unwrap_or(TraceParams::default_for(self.voxel_mips).density)
    }

    /// `--env`, or the committed sky.
    pub fn env_path(&self) -> PathBuf {
        self.env.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_ENV))
    }

    /// Scene time of frame `i` (warmup frames count).
    pub fn time_of(&self, i: u32) -> f32 {
        i as f32 * self.time_step
    }

    /// The cone-tracing parameters the flags ask for (the rest at their defaults).
    pub fn trace_params(&self) -> TraceParams {
        TraceParams {
            step: self.cone_step,
            guard_step: self.guard_step,
            density: self.density(),
            filter: self.voxel_filter,
            ..TraceParams::default_for(self.voxel_mips)
        }
    }

    pub fn check(&self) -> Result<()> {
        if self.frames == 0 {
            return Err(Error::Invalid("--frames must be at least 1".into()));
        }
        if !(self.time_step.is_finite() && self.time_step >= 0.0) {
            return Err(Error::Invalid(format!(
                "--time-step {}: expected a finite number of seconds ≥ 0",
                self.time_step
            )));
        }
        crate::app::output::ImageFormat::from_path(&self.out)?;
        trace_factor(self.trace_scale).map_err(Error::Invalid)?;
        self.check_debug_view()
    }

    fn check_debug_view(&self) -> Result<()> {
        let multi = self.method == Method::Multi;
        match self.debug_view {
            Some(DebugView::Lights) if !multi => {
                return Err(Error::Invalid(format!(
                    "--debug-view lights: lights are extracted only for --method multi, not {}",
                    self.method.name()
                )))
            }
            Some(DebugView::Sector(i)) if !multi => {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: sectors exist only for --method multi, not {}",
                    self.method.name()
                )))
            }
            Some(DebugView::Sector(i)) if i as usize >= self.sectors => {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: --sectors {} has sectors 0 to {}",
                    self.sectors,
                    self.sectors.saturating_sub(1)
                )))
            }
            _ => {}
        }
        let levels = crate::voxel::mip_levels(self.voxels);
        if self.debug_level >= levels {
            return Err(Error::Invalid(format!(
                "--debug-level {}: --voxels {} has mip levels 0 to {}",
                self.debug_level,
                self.voxels,
                levels - 1
            )));
        }
        Ok(())
    }
}

impl Default for RenderArgs {
    fn default() -> Self {
        #[derive(Parser)]
        struct Wrapper {
            #[command(flatten)]
            args: RenderArgs,
        }
        Wrapper::parse_from(["dirocc"]).args
    }
}

fn parse_vec3(s: &str) -> std::result::Result<Vec3, String> {
    let parts: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<std::result::Result<_, _>>()?;
    match parts.as_slice() {
        [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(format!("expected three finite numbers X,Y,Z, got {s:?}")),
    }
}

/// The spelling a clap value enum takes on the command line.
pub fn flag_name<T: clap::ValueEnum>(v: &T) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}
