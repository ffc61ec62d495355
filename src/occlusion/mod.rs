//! Directional occlusion: the methods the resolve offers, the cone-tracing
//! parameters shared by the GPU tracer (`shaders/cone_trace.glsl`) and its
//! CPU f64 twin (`reference`).

pub mod specular;
pub mod twin;
pub mod upsample_twin;

/// `--method`: how the resolve turns visibility into irradiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "kebab-case"))]
pub enum Method {
    /// No occlusion: E(n) from the classic irradiance map.
    None,
    /// Ambient occlusion: E(n) · AO (classic map of the original environment).
    Ao,
    /// Bent normal: E(bent) · AO (classic map of the original environment).
    BentNormal,
    /// Multi-irradiance mapping: Σ V_i E_i(n) + Σ V_l E_l(n).
    #[default]
    Multi,
}

impl Method {
    /// The resolve's method code (`src/shader_constants.rs`).
    pub fn code(self) -> u32 {
        use crate::shader_constants::*;
        match self {
            Method::None => METHOD_NONE,
            Method::Ao => METHOD_AO,
            Method::BentNormal => METHOD_BENT,
            Method::Multi => METHOD_MULTI,
        }
    }

    /// The name `--method` takes.
    pub fn name(self) -> &'static str {
        match self {
            Method::None => "none",
            Method::Ao => "ao",
            Method::BentNormal => "bent-normal",
            Method::Multi => "multi",
        }
    }

    /// Whether the method traces cones (all but `none`).
    pub fn traces(self) -> bool {
        self != Method::None
    }
}

/// How cones march (design.md §3 and the header of `cone_trace.glsl`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub struct TraceParams {
    /// Step length as a fraction of the sample footprint (its diameter).
    pub step: f32,
    /// The step, as a fraction of the footprint, of samples whose footprint
    /// the self-occlusion guard holds below the cone's own (cones near the
    /// horizon, close to their surface): such a sample is narrower than its
    /// cone, so a longer step still leaves no gap between samples along the
    /// axis. `guard_step = step` steps them like the others.
    pub guard_step: f32,
    /// Accumulated opacity at which a cone stops (counts as that opaque).
    pub opaque: f32,
    /// Extra height, in voxels, that the self-occlusion guard adds to the
    /// slab holding a surface's own voxel centres (½‖n‖₁ voxels from its
    /// tangent plane), for interpolated normals.
    pub guard_margin: f32,
    /// Opacity model: 0 = coverage (1 − (1 − a)^step); σ > 0 = density
    /// (1 − exp(−σ a Δ), Δ the step in voxels): see `cone_trace.glsl`.
    /// The default depends on the pyramid (`default_for`): 0.5 for the
    /// isotropic one (a voxel a plane passes through stops about a third of
    /// the random lines crossing it, Cauchy–Crofton: σ ≈ 0.6 per voxel; the
    /// wall-foot case of tests/occlusion.rs lands on AO = 0.497), 4 for the
    /// anisotropic one (the accuracy sweep's choice, README "Voxel pyramids").
    pub density: f32,
    /// How the voxel pyramid is filtered.
    pub filter: VoxelFilter,
}

/// `--voxel-filter`: trilinear voxel lookups by the texture unit, or
/// computed from texel fetches with float weights (the reference's numbers;
/// hardware filters quantize the weights, see `cone_trace.glsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "lowercase"))]
pub enum VoxelFilter {
    /// The sampler's trilinear filter (fast; its fixed-point weights round).
    #[default]
    Hardware,
    /// The same filter in f32 from texel fetches (the reference).
    Exact,
}

/// `--guard-step` default: see docs/cone_costs.md (what it saves and costs).
pub const DEFAULT_GUARD_STEP: f32 = 1.0;

impl Default for TraceParams {
    /// The defaults for the default pyramid.
    fn default() -> Self {
        TraceParams::default_for(crate::voxel::VoxelMips::default())
    }
}

impl TraceParams {
    /// The defaults for a pyramid: the density each is best at on the
    /// accuracy sweep (README, "Voxel pyramids").
    pub fn default_for(mips: crate::voxel::VoxelMips) -> TraceParams {
        let density = match mips {
            crate::voxel::VoxelMips::Isotropic => 0.5,
            crate::voxel::VoxelMips::Anisotropic => 4.0,
        };
        TraceParams {
            step: 0.5,
            guard_step: DEFAULT_GUARD_STEP,
            opaque: 0.995,
            guard_margin: 0.5,
            density,
            filter: VoxelFilter::Hardware,
        }
    }

    /// What is out of range in the parameters, if anything.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.step.is_finite() && self.step >= 0.05 && self.step <= 4.0) {
            return Err(format!("--cone-step {}: expected 0.05..=4 (a fraction of the cone footprint)", self.step));
        }
        if !(self.guard_step.is_finite() && self.guard_step >= 0.05 && self.guard_step <= 4.0) {
            return Err(format!("--guard-step {}: expected 0.05..=4 (a fraction of the footprint)", self.guard_step));
        }
        if !(self.opaque > 0.0 && self.opaque <= 1.0) {
            return Err(format!("opaque threshold {} outside (0, 1]", self.opaque));
        }
        if !(self.guard_margin.is_finite() && self.guard_margin >= 0.0) {
            return Err(format!("guard margin {} must be ≥ 0", self.guard_margin));
        }
        if !(self.density.is_finite() && self.density >= 0.0) {
            return Err(format!("--cone-density {}: expected ≥ 0 (0 = coverage model)", self.density));
        }
        Ok(())
    }
}

/// Layout of the visibility tiles (`trace_common.glsl`): tile 0 holds AO and
/// the bent normal, then the values, 4 per texel: the N sector
/// visibilities (value i), then the L light visibilities (value N + l).
/// The lights fill the sectors' last texel first: N = 5 with up to 3
/// lights takes 3 tiles, where a tile of their own made 4 (one more for
/// the upsample to blend and for every pass after it to carry).
pub fn visibility_tiles(sectors: u32, lights: u32) -> u32 {
    1 + (sectors + lights).div_ceil(4)
}

/// Tile and channel of value `j` of the visibility tiles (see
/// [`visibility_tiles`]).
pub fn value_slot(j: u32) -> (u32, usize) {
    (1 + j / 4, (j % 4) as usize)
}
