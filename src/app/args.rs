//! The command-line arguments several commands share: the device, and the
//! render flags (`render`, `graph`, `reference`, `decompose`, `view`, the
//! sweep's rows), with their parsers and the checks that need no file and
//! no device.

use crate::env::DEFAULT_ENV;
use crate::error::{Error, Result};
use crate::occlusion::{Method, TraceParams};
use crate::occlusion_core::{CoreSettings, DebugView, FrameSettings, MapSize};
use crate::scene::motion::AnimateSpec;
use clap::{Args, Parser};
use glam::Vec3;
use std::path::PathBuf;

/// Where `render` writes when `--out` is not given.
pub const DEFAULT_OUT: &str = "out/default.png";

pub fn parse_size(s: &str) -> std::result::Result<[u32; 2], String> {
    s.parse::<MapSize>().map(|m| m.0)
}

pub use crate::occlusion_core::settings::{max_lights as parse_max_lights, resolution as parse_resolution};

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
    /// Output image: .png (tonemapped) or .exr (linear RGBA, A = 1 on geometry).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_OUT)]
    pub out: PathBuf,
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
    #[command(flatten)]
    pub core: CoreSettings,
    #[command(flatten)]
    pub frame: FrameSettings,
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
        self.frame.density(self.core.voxel_mips)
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
        self.frame.trace_params(self.core.voxel_mips)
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
        self.frame.trace_factor()?;
        self.check_debug_view()
    }

    fn check_debug_view(&self) -> Result<()> {
        let (core, frame) = (&self.core, &self.frame);
        let multi = core.method == Method::Multi;
        match frame.debug_view {
            Some(DebugView::Lights) if !multi => {
                return Err(Error::Invalid(format!(
                    "--debug-view lights: lights are extracted only for --method multi, not {}",
                    core.method.name()
                )))
            }
            Some(DebugView::Sector(i)) if !multi => {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: sectors exist only for --method multi, not {}",
                    core.method.name()
                )))
            }
            Some(DebugView::Sector(i)) if i as usize >= core.sectors => {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: --sectors {} has sectors 0 to {}",
                    core.sectors,
                    core.sectors.saturating_sub(1)
                )))
            }
            _ => {}
        }
        let levels = crate::voxel::mip_levels(core.voxels);
        if frame.debug_level >= levels {
            return Err(Error::Invalid(format!(
                "--debug-level {}: --voxels {} has mip levels 0 to {}",
                frame.debug_level,
                core.voxels,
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
