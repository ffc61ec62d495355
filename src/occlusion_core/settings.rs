//! Every setting of the core, stated once. A field here is the setting's
//! name, its doc comment its description (the `--help` text too), its
//! default is in the `Default` impl, and the struct it sits in says when it
//! may change:
//!
//! - [`CoreSettings`]: fixed when the core is made (its passes, tables and
//!   images follow from them). A host that wants others makes a new core.
//! - [`FrameSettings`]: any frame may ask for other values.
//!
//! With the `cli` feature the same structs are the command line's flags
//! (`clap::Args`, flattened into the commands) and the profile's record of
//! a run (`serde::Serialize`, design.md §6): neither restates a field.

use crate::error::{Error, Result};
use crate::occlusion::{Method, TraceParams, VoxelFilter};
use crate::passes::resolve::{OutputFormat, OutputQuantity};
use crate::passes::voxelize::VoxelizerChoice;
use crate::scene::Aabb;
use crate::voxel::VoxelMips;

use super::Revoxelize;

/// `--sectors` default: see the README (what the measurements justify).
pub const DEFAULT_SECTORS: usize = 5;

/// What a core is made for: its passes, tables and images follow from these
/// and do not change after construction (per-frame settings are in
/// [`FrameSettings`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args, serde::Serialize))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Occlusion core (fixed when the core is made)"))]
pub struct CoreSettings {
    /// Occlusion method: none, ao (E(n)·AO), bent-normal (E(bent)·AO) or
    /// multi (Σ V_i E_i(n) + extracted lights). All trace the same cones.
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = CoreSettings::default().method))]
    pub method: Method,
    /// Cone count K: 6, 9, 15 or 24.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = CoreSettings::default().cones))]
    pub cones: usize,
    /// Sector count N for multi (must divide --cones).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = CoreSettings::default().sectors))]
    pub sectors: usize,
    /// Size of each sector map (lat-long, pole-aligned rows).
    #[cfg_attr(feature = "cli", arg(long, value_name = "WxH", allow_hyphen_values = true,
        default_value_t = CoreSettings::default().sector_map))]
    pub sector_map: MapSize,
    /// Most lights extracted from a map that calls for it (0..=8, 0 = off);
    /// each adds one cone per trace pixel.
    #[cfg_attr(feature = "cli", arg(long, value_name = "L", value_parser = max_lights,
        default_value_t = CoreSettings::default().max_lights))]
    pub max_lights: usize,
    /// Voxel grid resolution per axis (used by passes that need voxels).
    #[cfg_attr(feature = "cli", arg(long, value_parser = resolution, default_value_t = CoreSettings::default().voxels))]
    pub voxels: u32,
    /// Conservative rasterization for voxelization: hardware when available.
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = CoreSettings::default().voxelizer))]
    pub voxelizer: VoxelizerChoice,
    /// Voxel pyramid above level 0: isotropic (one coverage per voxel) or
    /// anisotropic (an opacity per axis, sampled by the cone's direction).
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = CoreSettings::default().voxel_mips))]
    pub voxel_mips: VoxelMips,
    /// How the voxels follow what moved: full (voxelize everything again),
    /// layered (a static volume made once plus the moving instances), or
    /// region (clear and refill only the voxels they covered and cover).
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = CoreSettings::default().revoxelize))]
    pub revoxelize: Revoxelize,
    /// What the voxel grid encloses (None: the geometry as it is made):
    /// an animated scene's bounds over its motion.
    #[cfg_attr(feature = "cli", arg(skip))]
    #[cfg_attr(feature = "cli", serde(serialize_with = "serialize_bounds"))]
    pub voxel_bounds: Option<Aabb>,
    /// Whether frames may show the voxel view (builds its pass; see `with_view`).
    #[cfg_attr(feature = "cli", arg(skip))]
    pub voxel_view: bool,
    /// Whether frames may show a visibility view with method none (builds the tracer).
    #[cfg_attr(feature = "cli", arg(skip))]
    pub visibility_view: bool,
    /// Frames the host keeps in flight (slots of `record`'s `frame`).
    #[cfg_attr(feature = "cli", arg(skip = CoreSettings::default().frames_in_flight))]
    pub frames_in_flight: usize,
    /// The format of `FrameInputs::output` (the CLI reads RGBA32F back).
    #[cfg_attr(feature = "cli", arg(skip))]
    pub output_format: OutputFormat,
    /// Dynamic resolution: the largest `FrameInputs::render_size` a frame
    /// may ask for. The core's per-slot images are then allocated once at
    /// this size and every smaller frame uses their top-left corner (a
    /// changed trace factor still reallocates the trace images). `None`:
    /// they follow the render size, reallocated when it changes.
    #[cfg_attr(feature = "cli", arg(skip))]
    pub max_render_size: Option<[u32; 2]>,
}

impl Default for CoreSettings {
    fn default() -> Self {
        CoreSettings {
            method: Method::default(),
            cones: 15,
            sectors: DEFAULT_SECTORS,
            sector_map: MapSize(crate::passes::env_sectors::SECTOR_MAP_SIZE),
            max_lights: crate::env::lights::MAX_LIGHTS,
            voxels: 256,
            voxelizer: VoxelizerChoice::Auto,
            voxel_mips: VoxelMips::default(),
            revoxelize: Revoxelize::default(),
            voxel_bounds: None,
            voxel_view: false,
            visibility_view: false,
            frames_in_flight: 2,
            output_format: OutputFormat::default(),
            max_render_size: None,
        }
    }
}

impl CoreSettings {
    /// Whether frames trace cones (the method, or a view of the visibility).
    pub fn traces(&self) -> bool {
        self.method.traces() || self.visibility_view
    }

    /// These settings, also building what a frame showing `view` needs: the
    /// voxel view's pass, or the tracer where the method has none (so
    /// switching views under a tracing method rebuilds nothing).
    pub fn with_view(mut self, view: Option<DebugView>) -> Self {
        self.voxel_view |= view == Some(DebugView::Voxels);
        self.visibility_view |= !self.method.traces() && view.is_some_and(DebugView::reads_visibility);
        self
    }

    pub(super) fn check(&self) -> Result<()> {
        check_max_lights(self.max_lights).map_err(Error::Invalid)?;
        if !(1..=8).contains(&self.frames_in_flight) {
            return Err(Error::Invalid(format!("{} frames in flight: expected 1..=8", self.frames_in_flight)));
        }
        Ok(())
    }
}

/// What each frame may choose: the output, the tracer's parameters and
/// resolution, and the debug views.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args, serde::Serialize))]
#[cfg_attr(feature = "cli", command(next_help_heading = "Per frame (any frame may change these)"))]
pub struct FrameSettings {
    /// What the frame's image holds: radiance (albedo/π · E) or irradiance (E/π).
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = FrameSettings::default().output_quantity))]
    pub output_quantity: OutputQuantity,
    /// Cone-tracing resolution per axis: 1, 0.5 (a quarter of the pixels, as
    /// in the paper) or 0.25. Below 1 a depth-aware upsample follows.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FrameSettings::default().trace_scale))]
    pub trace_scale: f32,
    /// Cone step as a fraction of the cone footprint (diameter).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FrameSettings::default().cone_step))]
    pub cone_step: f32,
    /// Step of the samples the self-occlusion guard holds to half their
    /// cone's footprint or less (cones near the horizon), as a fraction of
    /// their footprint; equal to --cone-step to step them like the others.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FrameSettings::default().guard_step))]
    pub guard_step: f32,
    /// Cone opacity model: 0 = coverage (classic; opaque voxels in the
    /// anisotropic pyramid), σ > 0 = density with optical depth σ per
    /// voxel of surface. Default: the pyramid's (`TraceParams::default_for`).
    #[cfg_attr(feature = "cli", arg(long))]
    pub cone_density: Option<f32>,
    /// Voxel lookups: hardware trilinear, or exact float weights from texel fetches.
    #[cfg_attr(feature = "cli", arg(long, value_enum, default_value_t = FrameSettings::default().voxel_filter))]
    pub voxel_filter: VoxelFilter,
    /// Show an intermediate image instead of the shaded frame: voxels, ao,
    /// sector:I, bent-normal, lights.
    #[cfg_attr(feature = "cli", arg(long, value_name = "VIEW"))]
    #[cfg_attr(feature = "cli", serde(serialize_with = "serialize_display"))]
    pub debug_view: Option<DebugView>,
    /// Mip level for `--debug-view voxels` (0 = full resolution).
    #[cfg_attr(feature = "cli", arg(long, default_value_t = FrameSettings::default().debug_level))]
    pub debug_level: u32,
}

impl Default for FrameSettings {
    fn default() -> Self {
        let trace = TraceParams::default();
        FrameSettings {
            output_quantity: OutputQuantity::default(),
            trace_scale: 0.5,
            cone_step: trace.step,
            guard_step: trace.guard_step,
            cone_density: None,
            voxel_filter: trace.filter,
            debug_view: None,
            debug_level: 0,
        }
    }
}

impl FrameSettings {
    /// `cone_density`, or the pyramid's default.
    pub fn density(&self, mips: VoxelMips) -> f32 {
        self.cone_density.unwrap_or(TraceParams::default_for(mips).density)
    }

    /// The tracer's parameters on the pyramid `mips` (the rest at its defaults).
    pub fn trace_params(&self, mips: VoxelMips) -> TraceParams {
        TraceParams {
            step: self.cone_step,
            guard_step: self.guard_step,
            density: self.density(mips),
            filter: self.voxel_filter,
            ..TraceParams::default_for(mips)
        }
    }

    /// Full-resolution pixels per traced pixel per axis (`trace_scale` 0.5 → 2).
    pub fn trace_factor(&self) -> Result<u32> {
        crate::passes::gbuffer_downsample::trace_factor(self.trace_scale).map_err(Error::Invalid)
    }
}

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

impl DebugView {
    /// Whether the view shows traced visibility.
    pub fn reads_visibility(self) -> bool {
        !matches!(self, DebugView::Voxels)
    }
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

/// An image size W×H, written `64x32`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
#[cfg_attr(feature = "cli", serde(transparent))]
pub struct MapSize(pub [u32; 2]);

impl std::str::FromStr for MapSize {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let parts: Vec<&str> = s.split(['x', 'X']).collect();
        let side = |p: &str| p.trim().parse::<u32>().map_err(|e| format!("{s:?}: {e}"));
        match parts.as_slice() {
            [w, h] => Ok(MapSize([side(w)?, side(h)?])),
            _ => Err(format!("expected WxH, got {s:?}")),
        }
    }
}

impl std::fmt::Display for MapSize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.0[0], self.0[1])
    }
}

/// Settings only `multi` reads, and settings only a tracing method reads.
const MULTI_ONLY: [&str; 3] = ["sectors", "max_lights", "sector_map"];
const TRACING_ONLY: [&str; 7] =
    ["cones", "voxel_mips", "trace_scale", "cone_step", "guard_step", "cone_density", "voxel_filter"];

/// Whether `method` reads the setting named `name` (a field of
/// [`CoreSettings`] or [`FrameSettings`]; any other name applies): what a
/// record of a run writes as null.
pub fn applies(method: Method, name: &str) -> bool {
    !(MULTI_ONLY.contains(&name) && method != Method::Multi || TRACING_ONLY.contains(&name) && !method.traces())
}

/// `max_lights`, refused above what the shaders take.
pub fn max_lights(s: &str) -> std::result::Result<usize, String> {
    s.parse::<usize>().ok().and_then(|n| check_max_lights(n).ok()).ok_or_else(|| max_lights_refusal(s))
}

/// `n` if the shaders take that many lights.
pub fn check_max_lights(n: usize) -> std::result::Result<usize, String> {
    (n <= crate::env::lights::MAX_LIGHTS).then_some(n).ok_or_else(|| max_lights_refusal(&n.to_string()))
}

fn max_lights_refusal(s: &str) -> String {
    let max = crate::env::lights::MAX_LIGHTS;
    format!("{s:?}: expected 0 to {max} (the shaders take at most {max} lights)")
}

/// `voxels`, one of the grid resolutions the passes take.
pub fn resolution(s: &str) -> std::result::Result<u32, String> {
    check_resolution(s.parse().map_err(|e| format!("{s:?}: {e}"))?)
}

/// `r` if it is one of the grid resolutions the passes take.
pub fn check_resolution(r: u32) -> std::result::Result<u32, String> {
    if crate::voxel::RESOLUTIONS.contains(&r) {
        Ok(r)
    } else {
        Err(format!("{r}: expected one of {:?}", crate::voxel::RESOLUTIONS))
    }
}

#[cfg(feature = "cli")]
fn serialize_bounds<S: serde::Serializer>(b: &Option<Aabb>, s: S) -> std::result::Result<S::Ok, S::Error> {
    use serde::Serialize;
    b.map(|b| [b.min.to_array(), b.max.to_array()]).serialize(s)
}

#[cfg(feature = "cli")]
fn serialize_display<S: serde::Serializer>(v: &Option<DebugView>, s: S) -> std::result::Result<S::Ok, S::Error> {
    use serde::Serialize;
    v.map(|v| v.to_string()).serialize(s)
}

#[cfg(all(test, feature = "cli"))]
mod tests {
    use super::*;

    /// The method-specific lists name real fields: a renamed field fails here.
    #[test]
    fn method_specific_settings_are_fields() {
        let core = serde_json::to_value(CoreSettings::default()).unwrap();
        let frame = serde_json::to_value(FrameSettings::default()).unwrap();
        for name in MULTI_ONLY.iter().chain(&TRACING_ONLY) {
            assert!(core.get(name).is_some() || frame.get(name).is_some(), "{name} is no setting");
        }
        assert!(!applies(Method::Ao, "sectors") && applies(Method::Ao, "cones") && !applies(Method::None, "cones"));
        assert!(applies(Method::None, "voxels") && applies(Method::Multi, "sector_map"));
    }

    /// Each flag's default is the struct's `Default`: parsing no flags gives it.
    #[test]
    fn flags_default_to_the_defaults() {
        use clap::Parser;
        #[derive(Parser)]
        struct Flags {
            #[command(flatten)]
            core: CoreSettings,
            #[command(flatten)]
            frame: FrameSettings,
        }
        let f = Flags::parse_from(["dirocc"]);
        assert_eq!((f.core, f.frame), (CoreSettings::default(), FrameSettings::default()));
        let f = Flags::parse_from(["dirocc", "--sector-map", "32x16", "--method", "ao", "--debug-view", "sector:2"]);
        assert_eq!((f.core.sector_map, f.core.method), (MapSize([32, 16]), Method::Ao));
        assert_eq!(f.frame.debug_view, Some(DebugView::Sector(2)));
        // A negative size reaches the parser (it was "unexpected argument '-6'").
        let err = Flags::try_parse_from(["dirocc", "--sector-map", "-64x32"]).err().unwrap().to_string();
        assert!(err.contains("invalid value '-64x32' for '--sector-map <WxH>'"), "{err}");
    }
}
