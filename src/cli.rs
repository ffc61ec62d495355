//! Command line: `dirocc render|info|graph`. With no arguments, renders the
//! embedded default scene under the default HDRI to `out/default.png`.

use crate::camera::Camera;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{Context, Gpu, GpuOptions};
use crate::occlusion::{Method, TraceParams, VoxelFilter};
use crate::occlusion_core::Revoxelize;
use crate::output::Staged;
use crate::passes::gbuffer_downsample::trace_factor;
use crate::passes::resolve::OutputQuantity;
use crate::passes::voxelize::VoxelizerChoice;
use crate::profile::{profile_json, table, CameraSettings, MotionSettings, ProfileSettings, ShaderSource};
use crate::renderer::{DebugView, RenderSettings, Renderer, DEFAULT_SECTORS};
use crate::scene::motion::{AnimateSpec, Motion};
use crate::scene::Scene;
use crate::sector_cache::SectorCache;
use crate::shaders::Shaders;
use crate::voxel::VoxelMips;
use clap::{Args, Parser, Subcommand};
use glam::Vec3;
use std::path::{Path, PathBuf};

pub use crate::output::write_json;

pub use crate::env::DEFAULT_ENV;
pub const DEFAULT_OUT: &str = "out/default.png";

#[derive(Parser, Debug)]
#[command(name = "dirocc", version, about = "Directional occlusion via multi-irradiance mapping (Vulkan)")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene (the default when no subcommand is given).
    Render(RenderArgs),
    /// Print the Vulkan devices, the chosen one's driver, limits and the
    /// optional features later passes use.
    Info(DeviceArgs),
    /// Voxelize a scene and write level 0 as a NumPy uint8 array `[z][y][x]`
    /// (1 = occupied) with a JSON sidecar `{origin, voxel_size, resolution}`.
    Voxelize(VoxelizeArgs),
    /// Prefilter an environment into N multi-irradiance maps and write them,
    /// with the cone and sector tables, as a NumPy .npz.
    Prefilter(PrefilterArgs),
    /// Ray-traced ground truth (E/π with exact visibility) at the G-buffer
    /// a `render` with the same flags shades; EXR plus per-pixel standard error.
    Reference(crate::reference_cmd::ReferenceArgs),
    /// The error of a multi frame split by stage (lighting, sectors, cones,
    /// voxels, tracing, upsample) against the ray-traced reference.
    Decompose(crate::accuracy::decompose_cmd::DecomposeArgs),
    /// Scenes × environments × methods × settings: GPU time and error
    /// against cached references, as CSV, JSON, plots and a markdown report.
    Sweep(crate::accuracy::sweep::SweepArgs),
    /// Per-pass median ratios of profiles against the first (B/A), with
    /// the passes only one has and the settings and provenance that differ.
    ProfileDiff(crate::profile_diff::ProfileDiffArgs),
    /// Run the hard-case suite (docs/hard_cases.md: the voxelizer, the
    /// tangent frame, the prefilters, the tracer, the upsample and the
    /// lights at their hardest inputs, each against an analytic value or
    /// its CPU twin) and print the table; exits 1 if any case fails.
    Selftest(SelftestArgs),
    /// Show the scene in a window, with orbit and fly cameras and keys
    /// that switch method, N, trace scale, debug view and environment
    /// (docs/viewer.md); `--screenshot PATH` writes the last presented frame.
    View(crate::viewer::ViewArgs),
    /// Print the compiled frame graph.
    Graph {
        /// Graphviz DOT on stdout (`dirocc graph --dot | dot -Tsvg > graph.svg`).
        #[arg(long)]
        dot: bool,
        #[command(flatten)]
        render: RenderArgs,
    },
}

#[derive(Args, Debug, Clone)]
pub struct VoxelizeArgs {
    /// glTF scene or `generated:N`; default: the embedded procedural scene.
    #[arg(long, value_name = "PATH|generated:N")]
    pub scene: Option<String>,
    /// Grid resolution per axis.
    #[arg(long, default_value_t = 256, value_parser = parse_resolution)]
    pub voxels: u32,
    #[arg(long, value_enum, default_value_t = VoxelizerChoice::Auto)]
    pub voxelizer: VoxelizerChoice,
    /// Output .npy; the sidecar is the same path with .json.
    #[arg(long, value_name = "FILE.npy")]
    pub out: PathBuf,
    /// Write the exact CPU reference (f64 triangle/box overlap) instead.
    #[arg(long)]
    pub reference: bool,
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

#[derive(Args, Debug, Clone)]
pub struct SelftestArgs {
    /// Only the cases whose "area: name" contains this text.
    #[arg(long, value_name = "TEXT")]
    pub only: Option<String>,
    /// With --validate, a validation message fails the case it came in.
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

#[derive(Args, Debug, Clone)]
pub struct PrefilterArgs {
    /// Lat-long OpenEXR environment.
    #[arg(long, value_name = "PATH")]
    pub env: PathBuf,
    #[arg(long, default_value_t = 5)]
    pub sectors: usize,
    #[arg(long, default_value_t = 15)]
    pub cones: usize,
    /// Output .npz: `maps` (N×H×W×3), `cone_axes` (K×3, local frame z = n),
    /// `cone_half_angles`, `cone_weights`, `sector_of_cone` (K).
    #[arg(long, value_name = "FILE.npz")]
    pub out: PathBuf,
    /// Write the f64 CPU maps instead of the GPU ones.
    #[arg(long)]
    pub reference: bool,
    /// M×3 float32 world normals: also write `values` (M×(N+1)×3: E of the
    /// original map, then E_1..E_N) and `light_irradiance` (M×3), sampled
    /// from the GPU maps the way the resolve samples them.
    #[arg(long, value_name = "NORMALS.npy")]
    pub at: Option<PathBuf>,
    /// Write the extracted lights as JSON (an empty list, with the reason, if none).
    #[arg(long, value_name = "FILE.json")]
    pub lights: Option<PathBuf>,
    /// Most lights extracted from a map that calls for it (0..=8, 0 = off);
    /// each adds one cone per trace pixel.
    #[arg(long = "max-lights", value_name = "L", default_value_t = crate::env::lights::MAX_LIGHTS, value_parser = parse_max_lights)]
    pub max_lights: usize,
    /// Size of each sector map (lat-long, pole-aligned rows).
    #[arg(long = "sector-map", value_name = "WxH", default_value = "64x32", value_parser = parse_size)]
    pub map_size: [u32; 2],
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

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

fn parse_max_lights(s: &str) -> std::result::Result<usize, String> {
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

fn parse_resolution(s: &str) -> std::result::Result<u32, String> {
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
        crate::output::ImageFormat::from_path(&self.out)?;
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

pub fn run(cli: Cli) -> Result<()> {
    match cli.command.unwrap_or_else(|| Command::Render(RenderArgs::default())) {
        Command::Render(mut args) => {
            args.default_cache = true;
            render(&args).map(|_| ())
        }
        Command::View(mut args) => {
            args.render.default_cache = true;
            crate::viewer::run(&args)
        }
        Command::Info(args) => info(&args),
        Command::Voxelize(args) => voxelize(&args),
        Command::Prefilter(args) => crate::prefilter_cmd::run(&args),
        Command::Reference(args) => crate::reference_cmd::run(&args),
        Command::Decompose(args) => crate::accuracy::decompose_cmd::run(&args),
        Command::Sweep(args) => crate::accuracy::sweep::run(&args),
        Command::ProfileDiff(args) => print_stdout(&crate::profile_diff::run(&args)?),
        Command::Selftest(args) => selftest(&args),
        Command::Graph { dot, render } => {
            let loaded = Loaded::new(&render)?;
            let renderer = loaded.renderer(&render)?;
            let text = renderer.dot()?;
            if dot {
                print_stdout(&text)
            } else {
                let boxes: Vec<&str> =
                    text.lines().filter(|l| l.contains("label=\"") && l.contains("shape=box")).collect();
                print_stdout(&(boxes.join("\n") + "\n"))
            }
        }
    }
}

/// Writes `text` to stdout. A reader that has gone away (`dirocc graph --dot
/// | head -1`) ends the output quietly; `print!` would panic.
fn print_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::file("stdout", e)),
        _ => Ok(()),
    }
}

/// Scene, environment, device and shaders, loaded before any GPU work.
/// Poses over one cycle of a scene's motion that the voxel grid encloses.
const MOTION_SAMPLES: u32 = 64;

pub struct Loaded {
    pub gpu: Gpu,
    pub shaders: Shaders,
    pub scene: Scene,
    pub scene_name: String,
    pub env: EnvMap,
    /// The scene's animations and the --animate motions.
    pub motion: Motion,
}

impl Loaded {
    pub fn new(args: &RenderArgs) -> Result<Loaded> {
        Self::with_gpu(args, Context::new)
    }

    /// As `new`, with the device opened by `open` (the viewer's, for a window).
    pub fn with_gpu(args: &RenderArgs, open: impl FnOnce(&GpuOptions) -> Result<Gpu>) -> Result<Loaded> {
        args.check()?;
        let (scene, scene_name) = match &args.scene {
            Some(p) => (Scene::from_spec(p)?, p.clone()),
            None => (Scene::default_scene(), "default".to_string()),
        };
        let env_path = args.env_path();
        let env = EnvMap::load_exr(&env_path)?;
        let shaders = match &args.shader_dir {
            Some(d) => Shaders::from_dir(d.clone())?,
            None => Shaders::embedded(),
        };
        let motion = Motion::new(&scene, &args.animate).map_err(Error::Invalid)?;
        let gpu = open(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
        Ok(Loaded { gpu, shaders, scene, scene_name, env, motion })
    }

    /// A still scene on a device already open (the sweep, tests): nothing
    /// moves, whatever animations the scene holds.
    pub fn still(gpu: Gpu, shaders: Shaders, scene: Scene, scene_name: String, env: EnvMap) -> Loaded {
        Loaded { gpu, shaders, scene, scene_name, env, motion: Motion::none() }
    }

    pub fn camera(&self, args: &RenderArgs) -> Camera {
        let b = self.scene.bounds();
        let (min, max) = if b.is_empty() { (Vec3::splat(-1.0), Vec3::splat(1.0)) } else { (b.min, b.max) };
        let mut cam = Camera::framing(min, max);
        if let Some(v) = self.scene.view {
            // The file's own camera; the target only sets the look-at and the
            // depth range, so it sits at the scene centre's distance.
            let distance = (b.center() - v.eye).dot(v.forward).abs().max((max - min).length() * 0.1).max(1e-3);
            cam = Camera { eye: v.eye, target: v.eye + v.forward * distance, up: v.up, fov_y_deg: v.fov_y_deg };
        } else if args.scene.is_none() {
            // The default scene's objects sit in the middle of an 8 m ground
            // plane; framing the whole plane would leave them small.
            cam.eye = Vec3::new(2.8, 2.3, 4.4);
            cam.target = Vec3::new(0.0, 0.45, 0.2);
        }
        if let Some(fov) = args.fov_y {
            cam.fov_y_deg = fov;
        }
        if let Some(up) = args.up {
            cam.up = up;
        }
        if let Some(t) = args.target {
            cam.target = t;
        }
        if let Some(e) = args.eye {
            cam.eye = e;
        }
        cam
    }

    pub fn renderer(&self, args: &RenderArgs) -> Result<Renderer> {
        let mut settings = RenderSettings::new([args.width, args.height], self.camera(args), args.output_quantity);
        settings.exposure = args.exposure;
        settings.voxels = args.voxels;
        settings.voxelizer = args.voxelizer;
        settings.voxel_mips = args.voxel_mips;
        settings.debug_view = args.debug_view;
        settings.debug_level = args.debug_level;
        settings.method = args.method;
        settings.sectors = args.sectors;
        settings.sector_map = args.sector_map;
        settings.max_lights = args.max_lights;
        settings.cones = args.cones;
        settings.trace_factor = trace_factor(args.trace_scale).map_err(Error::Invalid)?;
        settings.trace = args.trace_params();
        settings.revoxelize = args.revoxelize;
        if !self.motion.is_static() {
            // The grid holds the scene wherever it is in the frames rendered
            // and over one cycle of its motion (what `view` loops), so the
            // two commands voxelize alike.
            let period = self.motion.period(&self.scene);
            let cycle = (0..=MOTION_SAMPLES).map(|k| period * k as f32 / MOTION_SAMPLES as f32);
            let times = (0..args.warmup + args.frames).map(|i| args.time_of(i)).chain(cycle);
            settings.voxel_bounds = Some(self.motion.bounds_over(&self.scene, times));
        }
        Renderer::new(&self.gpu, &self.shaders, &self.scene, &self.env, settings)
    }
}

/// Creates the folder of a default output path (`out/`, which a fresh
/// clone lacks) when `out` is that default; a folder the user named must
/// exist ([`crate::output::check_outputs`]).
pub fn create_default_folder(out: &Path, default: &str) -> Result<()> {
    match Path::new(default).parent().filter(|_| out == Path::new(default)) {
        Some(folder) => std::fs::create_dir_all(folder).map_err(|e| Error::file(folder, format!("cannot create: {e}"))),
        None => Ok(()),
    }
}

impl RenderArgs {
    /// The sector-map cache's folder, if this run uses one.
    pub fn sector_cache(&self) -> Option<PathBuf> {
        match (self.no_cache, &self.cache_dir) {
            (true, _) => None,
            (false, Some(dir)) => Some(dir.clone()),
            (false, None) => self.default_cache.then(SectorCache::default_dir).flatten(),
        }
    }
}

/// Loads the sector maps from `cache` when it holds this run's; an entry
/// that cannot be used is reported and prefiltered anew.
pub(crate) fn load_cached_maps(cache: &SectorCache, key: &str, r: &mut Renderer) -> Result<bool> {
    let Some(texels) = r.sector_maps_texels() else { return Ok(false) };
    match cache.load(key, texels) {
        Ok(Some(maps)) => {
            let path = cache.path(key).display().to_string();
            r.load_sector_maps(&maps, &path)?;
            eprintln!("sector maps loaded from cache {path}");
            Ok(true)
        }
        Ok(None) => {
            // Progress for a one-off step of seconds on a software device.
            eprintln!("sector maps not cached yet: the first frame that reads them prefilters them (once per environment and settings)");
            Ok(false)
        }
        Err(e) => {
            log::warn!("{e}; prefiltering instead");
            Ok(false)
        }
    }
}

/// Stores the maps the first frame prefiltered. A cache that cannot be
/// written costs the next run a prefilter, not this run its image.
pub(crate) fn store_cached_maps(cache: &SectorCache, key: &str, r: &mut Renderer) -> Result<()> {
    let Some(maps) = r.read_sector_maps()? else { return Ok(()) };
    match cache.store(key, &maps) {
        Ok(path) => eprintln!("sector maps cached as {}", path.display()),
        Err(e) => log::warn!("{e}; the next run prefilters again"),
    }
    Ok(())
}

/// Renders `args.frames` frames, writes the image and the requested reports.
/// Returns the renderer so callers (tests) can inspect timings and images.
pub fn render(args: &RenderArgs) -> Result<Renderer> {
    args.check()?;
    create_default_folder(&args.out, DEFAULT_OUT)?;
    let mut outputs = vec![("--out", args.out.as_path())];
    outputs.extend(args.profile.as_deref().map(|p| ("--profile", p)));
    outputs.extend(args.trace.as_deref().map(|p| ("--trace", p)));
    crate::output::check_outputs(&outputs)?;
    let loaded = Loaded::new(args)?;
    let mut r = loaded.renderer(args)?;
    log::info!(
        "rendering {} ({} triangles) under {} at {}x{}, {} frame(s)",
        loaded.scene_name,
        r.triangles(),
        loaded.env.name,
        args.width,
        args.height,
        args.frames
    );
    // The cache and this run's key (digested once), where the run reads sector maps.
    let cache = args.sector_cache().and_then(|dir| Some((SectorCache::new(dir), r.sector_maps_key()?)));
    let cached = match &cache {
        Some((c, key)) => load_cached_maps(c, key, &mut r)?,
        None => false,
    };
    let total = args.warmup + args.frames;
    for i in 0..total {
        if !loaded.motion.is_static() {
            r.set_instance_transforms(&loaded.motion.transforms_at(&loaded.scene, args.time_of(i)))?;
        }
        r.render_frame(i + 1 == total)?;
    }
    if let (Some((c, key)), false) = (&cache, cached) {
        store_cached_maps(c, key, &mut r)?;
    }
    let images = r.read_images()?;
    for t in &mut r.timings {
        t.warmup = t.index < args.warmup as u64;
    }
    let mut staged = Staged::new();
    staged.image(&args.out, &images)?;
    let settings = ProfileSettings {
        method: args.method.name().into(),
        sectors: (args.method == Method::Multi).then_some(args.sectors as u32),
        lights: (args.method == Method::Multi).then_some(r.lights().len() as u32),
        max_lights: (args.method == Method::Multi).then_some(args.max_lights as u32),
        cones: args.method.traces().then_some(args.cones as u32),
        voxels: r.voxel_setup().map(|(g, _)| g.resolution),
        trace_scale: args.method.traces().then_some(args.trace_scale),
        width: args.width,
        height: args.height,
        scene: loaded.scene_name.clone(),
        env: loaded.env.name.clone(),
        triangles: r.triangles(),
        voxelizer: r.voxel_setup().map(|(_, k)| format!("{k:?}").to_lowercase()),
        voxel_mips: args.method.traces().then(|| args.voxel_mips.name().into()),
        cone_density: args.method.traces().then_some(args.density()),
        cone_step: args.method.traces().then_some(args.cone_step),
        guard_step: args.method.traces().then_some(args.guard_step),
        voxel_filter: args.method.traces().then(|| flag_name(&args.voxel_filter)),
        sector_map: (args.method == Method::Multi).then_some(args.sector_map),
        camera: {
            let c = r.settings.camera;
            CameraSettings { eye: c.eye.into(), target: c.target.into(), up: c.up.into(), fov_y_deg: c.fov_y_deg }
        },
        debug_view: args.debug_view.map(|v| v.to_string()),
        output_quantity: format!("{:?}", args.output_quantity).to_lowercase(),
        frames: args.frames,
        warmup: args.warmup,
        validation: r.gpu.validation_enabled,
        shaders: ShaderSource {
            origin: args.shader_dir.as_ref().map(|d| d.display().to_string()).unwrap_or_else(|| "embedded".into()),
            source_hash: loaded.shaders.source_hash().to_string(),
        },
        motion: (!loaded.motion.is_static()).then(|| MotionSettings {
            animations: loaded.scene.rig.animates(),
            animate: args.animate.iter().map(|a| format!("{}:{}", a.target, a.motion.name())).collect(),
            time_step: args.time_step,
            revoxelize: args.revoxelize.name().into(),
        }),
    };
    if let Some(p) = &args.profile {
        let device = crate::provenance::device_json(&r.gpu.info);
        staged.json(p, &profile_json(device, &settings, &r.timings))?;
    }
    if let Some(p) = &args.trace {
        staged.json(p, &crate::trace::trace_json(&r.timings))?;
    }
    staged.commit()?;
    // Through print_stdout: `dirocc render | head` must not panic after
    // the image is written.
    let mut report = format!("{}\n", table(&r.timings));
    for c in r.timings.last().map(|f| f.culled.clone()).unwrap_or_default() {
        report += &format!("left out: {} ({})\n", c.name, c.reason);
    }
    report += &format!("wrote {}\n", args.out.display());
    print_stdout(&report)?;
    if r.gpu.validation_enabled {
        let n = r.gpu.validation_messages();
        println!("validation: {n} message(s)");
        if n > 0 {
            return Err(Error::Invalid(format!("validation reported {n} message(s)")));
        }
    }
    Ok(r)
}

fn voxelize(args: &VoxelizeArgs) -> Result<()> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("npy") {
        return Err(Error::file(&args.out, "voxel output must end in .npy"));
    }
    let sidecar_path = args.out.with_extension("json");
    crate::output::check_outputs(&[("--out", &args.out), ("the --out sidecar", &sidecar_path)])?;
    let scene = match &args.scene {
        Some(p) => Scene::from_spec(p)?,
        None => Scene::default_scene(),
    };
    let grid = crate::voxel::VoxelGrid::enclosing(scene.bounds(), args.voxels).map_err(Error::Invalid)?;
    let t0 = std::time::Instant::now();
    let (occupancy, source) = if args.reference {
        let v = crate::voxel::reference::voxelize(&scene, &grid);
        println!("reference: {} triangles, {} zero-area skipped", v.triangles, v.skipped_degenerate);
        (v.occupied, "reference".to_string())
    } else {
        let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
        let v = crate::voxel::run::voxelize_on_gpu(&gpu, &Shaders::embedded(), &scene, grid, args.voxelizer)?;
        println!("{}", table(std::slice::from_ref(&v.timing)));
        if gpu.validation_enabled && gpu.validation_messages() > 0 {
            return Err(Error::Invalid(format!("validation reported {} message(s)", gpu.validation_messages())));
        }
        (v.occupancy(), format!("{:?}", v.voxelizer).to_lowercase())
    };
    let occupied = occupancy.iter().filter(|v| **v != 0).count();
    let r = grid.resolution as usize;
    let mut staged = Staged::new();
    staged.write(&args.out, |tmp| crate::npy::write_u8(tmp, [r, r, r], &occupancy).map_err(|e| e.to_string()))?;
    let sidecar = serde_json::json!({
        "origin": grid.origin, "voxel_size": grid.voxel_size, "resolution": grid.resolution,
        "voxelizer": source, "occupied": occupied, "index_order": "[z][y][x]",
    });
    staged.json(&sidecar_path, &sidecar)?;
    staged.commit()?;
    println!(
        "wrote {} ({occupied} of {} voxels occupied, {source}, {:.2} s)",
        args.out.display(),
        grid.voxel_count(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn selftest(args: &SelftestArgs) -> Result<()> {
    use crate::hard_cases::{all, run, table, Ctx};
    let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
    println!(
        "device: {} ({}); validation {}",
        gpu.info.name,
        gpu.info.driver_info,
        if args.gpu.validate { "on" } else { "off" }
    );
    let ctx = Ctx::new(gpu, Shaders::embedded());
    let t0 = std::time::Instant::now();
    let cases: Vec<_> = all()
        .into_iter()
        .filter(|c| args.only.as_ref().map_or(true, |o| format!("{}: {}", c.area, c.name).contains(o.as_str())))
        .collect();
    if cases.is_empty() {
        return Err(Error::Invalid(format!("--only {:?}: no hard case matches", args.only.as_deref().unwrap_or(""))));
    }
    let results: Vec<_> = cases.iter().map(|c| run(&ctx, c)).collect();
    print_stdout(&table(&results))?;
    let failed: Vec<String> =
        results.iter().filter(|r| !r.passed()).map(|r| format!("{}: {}", r.area, r.name)).collect();
    println!("{} cases, {} failed, {:.1} s", results.len(), failed.len(), t0.elapsed().as_secs_f64());
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::Invalid(format!("{} of {} hard cases failed: {}", failed.len(), results.len(), failed.join("; "))))
    }
}

fn info(args: &DeviceArgs) -> Result<()> {
    let gpu = Context::new(&GpuOptions { device: args.device.clone(), validate: args.validate })?;
    println!("devices:");
    for (i, (_, name, kind)) in crate::gpu::list_devices(&gpu.instance)?.iter().enumerate() {
        let mark = if i == gpu.info.index { "*" } else { " " };
        println!(" {mark} {i}: {name} ({kind:?})");
    }
    let d = &gpu.info;
    println!("device:            {} ({})", d.name, d.device_type);
    println!("driver:            {} {}", d.driver_name, d.driver_info);
    println!("api:               {}", d.api_version);
    println!("timestamps:        period {} ns, {} valid bits", d.timestamp_period_ns, d.timestamp_valid_bits);
    println!("max 3D image:      {}", d.max_image_dimension_3d);
    println!("max workgroup:     {} invocations", d.max_compute_workgroup_invocations);
    println!("shared memory:     {} bytes per workgroup", d.max_compute_shared_memory_size);
    println!("push constants:    {} bytes", d.max_push_constants_size);
    println!("geometry shaders:  {}", yes(d.geometry_shader));
    println!("fragment stores:   {}", yes(d.fragment_stores_and_atomics));
    println!(
        "conservative rasterization: {} (voxelizer auto = {})",
        yes(d.conservative_rasterization),
        if d.conservative_rasterization { "hardware" } else { "emulated" }
    );
    Ok(())
}

/// The spelling a clap value enum takes on the command line.
fn flag_name<T: clap::ValueEnum>(v: &T) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn render_args(args: &[&str]) -> std::result::Result<RenderArgs, clap::Error> {
        let argv = ["dirocc", "render"].iter().chain(args).copied();
        match Cli::try_parse_from(argv)?.command {
            Some(Command::Render(a)) => Ok(a),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn vector_flags_take_negative_components() {
        let a = render_args(&["--eye", "-1,-2,-3e-1", "--target", "-0.3,0.5,-0.5", "--up", "-0,-1,0"]).unwrap();
        assert_eq!(a.eye, Some(Vec3::new(-1.0, -2.0, -0.3)));
        assert_eq!(a.target, Some(Vec3::new(-0.3, 0.5, -0.5)));
        assert_eq!(a.up, Some(Vec3::new(-0.0, -1.0, 0.0)));
        // The flags after a vector are still flags.
        let a = render_args(&["--target", "-1,0,0", "--width", "64"]).unwrap();
        assert_eq!((a.target, a.width), (Some(Vec3::new(-1.0, 0.0, 0.0)), 64));
        // A flag where the vector should be is taken as the value, and refused.
        let err = render_args(&["--eye", "--validate"]).unwrap_err().to_string();
        assert!(err.contains("--eye") && err.contains("\"--validate\""), "{err}");
        let err = render_args(&["--up", "-x,0,0"]).unwrap_err().to_string();
        assert!(err.contains("--up") && err.contains("\"-x\""), "{err}");
    }
}
