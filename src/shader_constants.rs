//! Limits and codes that the Rust side and the shaders share, stated once.
//! The shaders receive every entry of `DEFINES` as a preprocessor macro
//! (`shader_compile` adds them to each compilation, the build script's and
//! `--shader-dir`'s alike), so no GLSL file restates a number and a change
//! here reaches both sides. Plain constants only: `build.rs` includes this
//! file on its own.

/// Most cones in a set (the largest built-in set, K = 24): the size of the
/// cone uniform table.
pub const MAX_CONES: u32 = 24;
/// Most sectors N (one cone each at most).
pub const MAX_SECTORS: u32 = 24;
/// Most borders between sectors (`hemisphere::sector_borders`): a
/// spherical Voronoi diagram of MAX_CONES sites has at most 3K − 6 edges.
pub const MAX_SECTOR_BORDERS: u32 = 3 * MAX_CONES - 6;
// sectors.glsl keeps one bit per border in a uvec3.
const _: () = assert!(MAX_SECTOR_BORDERS <= 96);
/// Most lights extracted and traced (`--max-lights`): the light table's size.
pub const MAX_LIGHTS: u32 = 8;
/// Marching steps per cone: loops run to constant bounds.
pub const MAX_STEPS: u32 = 4096;
/// Block sides (texels) of the environment's two-level acceleration table.
pub const ENV_COARSE_BLOCK: u32 = 16;
pub const ENV_FINE_BLOCK: u32 = 4;
/// Floats per entry of the environment's row prefix sums (`env_tables.glsl`):
/// Σ L dω, Σ L dω sin φ and Σ L dω cos φ per channel, in each of the two
/// tables (high parts, low parts).
pub const ENV_ROW_ENTRY: u32 = 9;
/// A row of the environment whose texels span more than this factor in
/// some channel (a sun, a black patch) has the low parts of its prefix sums
/// read: a run's sum is then a small difference of large sums. Smoother
/// rows skip those loads (`env_tables.glsl`).
pub const ENV_ROW_SPAN: u32 = 8;
/// Cells per side of the sector lookup table (`hemisphere::sector_cells`):
/// 128² cells of about 1° over the upper hemisphere.
pub const SECTOR_CELLS: u32 = 128;
/// Directions of the GGX lobe that specular occlusion integrates over
/// (`occlusion::specular`): a fixed lattice, so each pixel's value is
/// deterministic.
pub const LOBE_SAMPLES: u32 = 64;

/// The level whose cells the light cones' empty-space jump reads
/// (`empty_distance.glsl`, `cone_trace.glsl`): per cell, the Chebyshev
/// distance in cells to the nearest occupied one. Level 1 (2³-voxel cells)
/// lets a cone jump within a few voxels of a surface; level 2 cut the light
/// samples half as much (docs/cone_costs.md, "Distance jumps"). Its zeros
/// are exact in both pyramids: binary level-0 voxels round to
/// (Σ + 4) / 8 ≥ 32 at level 1.
pub const DISTANCE_LEVEL: u32 = 1;
/// The largest distance kept (cells; `empty_distance` saturates there, at
/// most 255 for its 8-bit texels). A jump cannot outrun where a light
/// cone's footprint doubles, so a cap of 16 saved only 4 % more samples on
/// the default scene (none on generated:267000) for twice the pass's time.
pub const DISTANCE_CAP: u32 = 8;
const _: () = assert!(DISTANCE_CAP <= 255 && DISTANCE_LEVEL >= 1);
/// The level whose occupied cells bound the light cones' early stop
/// (`occupied_box.glsl`): a finer box than the jump's level stops cones
/// sooner above low objects, and level 2 keeps a single occupied voxel
/// nonzero too (4 in the isotropic rounding above).
pub const OCCUPIED_LEVEL: u32 = 2;
/// Light cone samples between two empty-space tests. The test is one
/// texel of the distance image and some arithmetic, cheap beside a
/// trilinear sample, and testing after every sample cut the light samples
/// most (docs/cone_costs.md, "Distance jumps").
pub const JUMP_EVERY: u32 = 1;

/// Optical depth at which a voxel cell of the anisotropic pyramid counts as
/// opaque (transmittance e^−64): the cap of every level, and the depth of
/// an occupied level-0 voxel under the coverage model (σ = 0).
pub const MAX_OPTICAL_DEPTH: u32 = 64;

/// Coverage units per unit of a voxel face in the voxelizer's packed
/// 8-bit sums (src/passes/voxelize.rs): a face covered once is 64, and a
/// field holds up to 3.98 faces' worth (four sheets through one voxel
/// would overflow into the next field). One triangle's share rounds to
/// 1/128 of a face.
pub const COVERAGE_SCALE: u32 = 64;

/// The resolve's method codes (`Method::code`).
pub const METHOD_NONE: u32 = 0;
pub const METHOD_AO: u32 = 1;
pub const METHOD_BENT: u32 = 2;
pub const METHOD_MULTI: u32 = 3;

/// The resolve's views (`ResolveView`).
pub const VIEW_SHADED: u32 = 0;
pub const VIEW_AO: u32 = 1;
pub const VIEW_SECTOR: u32 = 2;
pub const VIEW_BENT: u32 = 3;
pub const VIEW_LIGHTS: u32 = 4;

/// Every shared constant as the shaders see it: `NAME` → `<value>u`.
pub const DEFINES: &[(&str, u32)] = &[
    ("MAX_CONES", MAX_CONES),
    ("MAX_SECTORS", MAX_SECTORS),
    ("MAX_SECTOR_BORDERS", MAX_SECTOR_BORDERS),
    ("MAX_LIGHTS", MAX_LIGHTS),
    ("LOBE_SAMPLES", LOBE_SAMPLES),
    ("MAX_STEPS", MAX_STEPS),
    ("COARSE", ENV_COARSE_BLOCK),
    ("FINE", ENV_FINE_BLOCK),
    ("ROW_ENTRY", ENV_ROW_ENTRY),
    ("ROW_SPAN", ENV_ROW_SPAN),
    ("SECTOR_CELLS", SECTOR_CELLS),
    ("MAX_OPTICAL_DEPTH", MAX_OPTICAL_DEPTH),
    ("DISTANCE_LEVEL", DISTANCE_LEVEL),
    ("DISTANCE_CAP", DISTANCE_CAP),
    ("OCCUPIED_LEVEL", OCCUPIED_LEVEL),
    ("JUMP_EVERY", JUMP_EVERY),
    ("COVERAGE_SCALE", COVERAGE_SCALE),
    ("METHOD_NONE", METHOD_NONE),
    ("METHOD_AO", METHOD_AO),
    ("METHOD_BENT", METHOD_BENT),
    ("METHOD_MULTI", METHOD_MULTI),
    ("VIEW_SHADED", VIEW_SHADED),
    ("VIEW_AO", VIEW_AO),
    ("VIEW_SECTOR", VIEW_SECTOR),
    ("VIEW_BENT", VIEW_BENT),
    ("VIEW_LIGHTS", VIEW_LIGHTS),
];
