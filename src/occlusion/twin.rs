//! The CPU twin of `shaders/cone_trace.glsl`, in f64, over the same voxel
//! mip data read back from the GPU: the same start lift, footprints, guard,
//! step, opacity correction and termination, and trilinear filtering as the
//! Vulkan spec defines it for a LINEAR/LINEAR, clamp-to-edge sampler — of
//! the isotropic pyramid or of the anisotropic one, weighted by direction.

use super::TraceParams;
use crate::hemisphere::{tangent_frame, ConeSet, SectorLayout};
use crate::voxel::VoxelGrid;
use glam::DVec3;

/// The GPU tracer's step bound (`src/shader_constants.rs`).
pub const MAX_STEPS: usize = crate::shader_constants::MAX_STEPS as usize;

/// The voxel pyramid as the sampler sees it, `[z][y][x]` per level.
pub struct VoxelPyramid {
    pub resolution: u32,
    /// Isotropic: level k holds (R >> k)³ coverages in [0, 1]. Anisotropic:
    /// empty (the tracer reads `directional` alone).
    pub levels: Vec<Vec<f32>>,
    /// Anisotropic: every level, 0.., as extinctions per voxel along x, y,
    /// z (src/voxel/directional.rs).
    pub directional: Option<Vec<Vec<[f32; 3]>>>,
    /// [`VoxelPyramid::occupied_box`], found once.
    occupied: std::sync::OnceLock<[DVec3; 2]>,
    /// [`VoxelPyramid::empty_distance`], found once.
    distance: std::sync::OnceLock<Vec<u8>>,
}

impl VoxelPyramid {
    /// From unorm8 levels (as read back).
    pub fn from_unorm(resolution: u32, levels: &[Vec<u8>]) -> VoxelPyramid {
        VoxelPyramid {
            resolution,
            levels: levels.iter().map(|l| l.iter().map(|&b| b as f32 / 255.0).collect()).collect(),
            directional: None,
            occupied: Default::default(),
            distance: Default::default(),
        }
    }

    /// The anisotropic pyramid from its levels 0.. (as read back).
    pub fn anisotropic(resolution: u32, directional: &[Vec<[f32; 3]>]) -> VoxelPyramid {
        VoxelPyramid {
            resolution,
            levels: Vec::new(),
            directional: Some(directional.to_vec()),
            occupied: Default::default(),
            distance: Default::default(),
        }
    }

    /// This pyramid with the jump structures (`occupied_box`,
    /// `empty_distance`) of `other`: perturbed values (a filter's error
    /// bounds) traced along the very samples `other`'s tracer takes.
    pub fn with_jumps_of(self, other: &VoxelPyramid) -> VoxelPyramid {
        let _ = self.occupied.set(other.occupied_box());
        let _ = self.distance.set(other.empty_distance().to_vec());
        self
    }

    /// The highest level (1³).
    fn top(&self) -> usize {
        self.resolution.trailing_zeros() as usize
    }

    /// Texel `i` of level `level` (clamped to the edge), as the tracer reads it
    /// for weights `w` (|direction|; unused by isotropic levels).
    fn texel(&self, level: usize, i: [i64; 3], w: DVec3) -> f64 {
        let r = (self.resolution as i64 >> level).max(1);
        let c = |v: i64| v.clamp(0, r - 1);
        let at = ((c(i[2]) * r + c(i[1])) * r + c(i[0])) as usize;
        match &self.directional {
            Some(levels) => {
                let t = levels[level][at];
                w.x * t[0] as f64 + w.y * t[1] as f64 + w.z * t[2] as f64
            }
            None => self.levels[level][at] as f64,
        }
    }

    fn bilinear_level(&self, level: usize, x: DVec3, dir_w: DVec3) -> f64 {
        let scale = (1u64 << level) as f64;
        let u = x / scale - DVec3::splat(0.5);
        let i0 = u.floor();
        let a = u - i0;
        let base = [i0.x as i64, i0.y as i64, i0.z as i64];
        let mut sum = 0.0;
        for k in 0..8 {
            let o = [k & 1, (k >> 1) & 1, (k >> 2) & 1];
            let w = (0..3).map(|d| if o[d] == 1 { a[d] } else { 1.0 - a[d] }).product::<f64>();
            sum += w * self.texel(level, [base[0] + o[0] as i64, base[1] + o[1] as i64, base[2] + o[2] as i64], dir_w);
        }
        sum
    }

    /// `textureLod(voxels, x / R, lod)` with x in level-0 voxel units; for
    /// the anisotropic pyramid, the extinction seen along a direction whose
    /// absolute components are `w`.
    pub fn sample(&self, x: DVec3, lod: f64, w: DVec3) -> f64 {
        let q = self.top() as f64;
        let lod = lod.clamp(0.0, q);
        let lo = lod.floor();
        let hi = (lo + 1.0).min(q);
        let d = lod - lo;
        let a = self.bilinear_level(lo as usize, x, w);
        if d == 0.0 {
            return a;
        }
        (1.0 - d) * a + d * self.bilinear_level(hi as usize, x, w)
    }
}

/// Everything one trace pixel yields.
#[derive(Clone, Debug)]
pub struct PixelVisibility {
    pub cones: Vec<f64>,
    pub ao: f64,
    pub bent: DVec3,
    pub sectors: Vec<f64>,
    pub lights: Vec<f64>,
}

/// Where a pixel's cones start and how high above the tangent plane.
struct Start {
    origin: DVec3,
    lift: f64,
    margin: f64,
    l1: f64,
}

/// Where a pixel's cones start, in voxel coordinates: lifted off the
/// surface by the self-occlusion guard (the voxel oracle starts its rays here too).
pub fn cone_origin(grid: &VoxelGrid, params: &TraceParams, world: DVec3, n: DVec3) -> DVec3 {
    start(grid, params, world, n).origin
}

fn start(grid: &VoxelGrid, params: &TraceParams, world: DVec3, n: DVec3) -> Start {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let margin = params.guard_margin as f64;
    let lift = 1.5 * l1 + margin;
    Start { origin: grid.to_voxel(world) + n * lift, lift, margin, l1 }
}

/// Where one cone's samples went: counted by the twin for
/// `examples/cone_costs.rs` (the GPU tracer takes the same steps).
#[derive(Clone, Debug, Default)]
pub struct ConeSamples {
    /// Loop iterations that sampled the pyramid.
    pub samples: u32,
    /// Samples by the finer mip level they read (the floor of the lod).
    pub by_level: [u32; LEVEL_SLOTS],
    /// Empty-space jumps (light cones: `distance_exit`).
    pub jumps: u32,
    /// Light cones ended on leaving the occupied box (`leaves_occupied`).
    pub stops: u32,
    /// Samples after the cone's last nonzero one: what any exact early stop
    /// could save at most.
    pub idle_tail: u32,
}

/// Mip levels a sample can read: 512³ has levels 0..=9.
pub const LEVEL_SLOTS: usize = 10;

/// The level whose cells' distances the empty-space jump reads, and the
/// largest distance kept (`src/shader_constants.rs`).
const DISTANCE_LEVEL: usize = crate::shader_constants::DISTANCE_LEVEL as usize;
pub const DISTANCE_CAP: u8 = crate::shader_constants::DISTANCE_CAP as u8;
/// The level whose occupied cells bound the light cones' early stop (`src/shader_constants.rs`).
const OCCUPIED_LEVEL: usize = crate::shader_constants::OCCUPIED_LEVEL as usize;
/// A sample of footprint c reads level-0 voxels within this many times
/// 2^⌈log2 c⌉ of x: 1.5 cells of the coarser of its two trilinear levels
/// (their 2×2×2 texels), plus 1/128 for the texture unit's fixed-point
/// coordinates (cone_trace.glsl: `READ_REACH`). The jump and the stop rest on it.
const READ_REACH: f64 = 1.5 * (1.0 + 1.0 / 128.0);
/// Light cone samples between two box tests (`src/shader_constants.rs`).
const JUMP_EVERY: u32 = crate::shader_constants::JUMP_EVERY;

impl VoxelPyramid {
    /// Whether cell `i` (row-major) of `level` (≥ 1) holds an occupied voxel.
    fn occupied_cell(&self, level: usize, i: usize) -> bool {
        match &self.directional {
            Some(levels) => levels[level][i].iter().any(|&m| m != 0.0),
            None => self.levels[level][i] != 0.0,
        }
    }

    /// The box (voxel units, lo and hi) of the occupied cells of level
    /// [`OCCUPIED_LEVEL`], which holds every occupied level-0 voxel, as
    /// occupied_box.glsl finds it; inverted (lo +∞, hi −∞) when none is.
    pub fn occupied_box(&self) -> [DVec3; 2] {
        *self.occupied.get_or_init(|| {
            let r = (self.resolution as usize >> OCCUPIED_LEVEL).max(1);
            let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            for i in (0..r * r * r).filter(|&i| self.occupied_cell(OCCUPIED_LEVEL, i)) {
                let c = DVec3::new((i % r) as f64, (i / r % r) as f64, (i / (r * r)) as f64);
                lo = lo.min(c);
                hi = hi.max(c);
            }
            let cell = (1u64 << OCCUPIED_LEVEL) as f64;
            [lo * cell, (hi + DVec3::ONE) * cell]
        })
    }

    /// Cells per side of [`VoxelPyramid::empty_distance`].
    fn distance_cells(&self) -> usize {
        (self.resolution as usize >> DISTANCE_LEVEL).max(1)
    }

    /// Per cell of level [`DISTANCE_LEVEL`] (`[z][y][x]`), the Chebyshev
    /// distance in cells to the nearest occupied cell, capped at
    /// [`DISTANCE_CAP`]; cells past the grid's edge count as empty. As
    /// empty_distance.glsl finds it (the unit test below holds it to the
    /// definition).
    pub fn empty_distance(&self) -> &[u8] {
        self.distance.get_or_init(|| {
            let r = self.distance_cells();
            let occupied = (0..r * r * r).map(|i| self.occupied_cell(DISTANCE_LEVEL, i)).collect::<Vec<_>>();
            chebyshev_distance(r, &occupied, DISTANCE_CAP)
        })
    }
}

/// The L∞ distance in cells from each cell of an r³ grid (`[z][y][x]`) to
/// the nearest `occupied` one, capped at `cap`, one axis after the other:
/// min over (y, z) of max(|Δy|, |Δz|, min over x of |Δx|). Each axis
/// searches outward until the offset reaches the best found, which keeps
/// the capped result exact: min(cap, distance).
fn chebyshev_distance(r: usize, occupied: &[bool], cap: u8) -> Vec<u8> {
    let mut d: Vec<u8> = occupied.iter().map(|&o| if o { 0 } else { cap }).collect();
    for axis in 0..3 {
        let stride = [1, r, r * r][axis];
        let before = d.clone();
        for (i, out) in d.iter_mut().enumerate() {
            let at = i / stride % r;
            let mut best = before[i];
            for k in 1..cap {
                if k >= best {
                    break;
                }
                let k_u = k as usize;
                let lo = if at >= k_u { before[i - k_u * stride] } else { cap };
                let hi = if at + k_u < r { before[i + k_u * stride] } else { cap };
                best = best.min(k.max(lo.min(hi)));
            }
            *out = best;
        }
    }
    d
}

/// A light cone's empty-space jump (cone_trace.glsl, `distance_exit`),
/// tested after every [`JUMP_EVERY`] samples: the sample at `x` with
/// footprint `c` reads level-0 voxels within `reach` =
/// [`READ_REACH`]·2^⌈log2 c⌉ of x. Every cell of level [`DISTANCE_LEVEL`]
/// within D − 1 cells of x's cell is empty (D: its
/// [`VoxelPyramid::empty_distance`]); if x lies in that cube shrunk by
/// `reach`, every later sample whose reach stays inside reads zero, so the
/// cone may move to where x leaves the shrunk cube — no further than where
/// c outgrows 2^⌈log2 c⌉ (the caller's cap). Returns that distance along
/// the cone (0: no jump).
fn distance_exit(voxels: &VoxelPyramid, x: DVec3, dir: DVec3, c: f64) -> f64 {
    let cell = (1u64 << DISTANCE_LEVEL) as f64;
    let r = voxels.distance_cells() as i64;
    let reach = READ_REACH * c.log2().ceil().exp2();
    let k = (x / cell).floor();
    let k = [k.x, k.y, k.z].map(|v| (v as i64).clamp(0, r - 1));
    let d = voxels.empty_distance()[((k[2] * r + k[1]) * r + k[0]) as usize] as f64;
    let k = DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64);
    let lo = (k - DVec3::splat(d - 1.0)) * cell + DVec3::splat(reach);
    let hi = (k + DVec3::splat(d)) * cell - DVec3::splat(reach);
    if d == 0.0 || (0..3).any(|i| x[i] < lo[i] || x[i] > hi[i]) {
        return 0.0;
    }
    let face = |i: usize| {
        let d = dir[i].abs().max(1e-12);
        if dir[i] >= 0.0 {
            (hi[i] - x[i]) / d
        } else {
            (x[i] - lo[i]) / d
        }
    };
    face(0).min(face(1)).min(face(2)).max(0.0)
}

/// Whether every later sample of a light cone at `t` (place `x`) reads only
/// voxels outside the occupied box (cone_trace.glsl, `leaves_occupied`): a
/// sample of footprint c reads voxels within [`READ_REACH`]·2^⌈log2 c⌉ ≤
/// 3.03c of x, and c ≤ 1 + 2t tan α; past the box on an axis by more than
/// that, moving away along it at ≥ 2·3.03 tan α, the gap outgrows the reach.
fn leaves_occupied(occupied: [DVec3; 2], x: DVec3, dir: DVec3, t: f64, tan_half: f64) -> bool {
    const REACH: f64 = 2.0 * READ_REACH;
    let [lo, hi] = occupied;
    let reach = REACH * (1.0 + 2.0 * t * tan_half);
    (0..3).any(|k| {
        let gap = if dir[k] >= 0.0 { x[k] - hi[k] } else { lo[k] - x[k] };
        gap > reach && dir[k].abs() >= 2.0 * REACH * tan_half
    })
}

// The f64 twin takes what cone_trace.glsl's function takes, one for one.
#[allow(clippy::too_many_arguments)]
fn trace_cone(
    voxels: &VoxelPyramid,
    params: &TraceParams,
    s: &Start,
    dir: DVec3,
    tan_half: f64,
    dn: f64,
    jump: bool,
    count: &mut ConeSamples,
) -> f64 {
    let res = voxels.resolution as f64;
    let step = params.step as f64;
    let mut occ = 0.0;
    let mut t = 1.0;
    let mut count_in_group = 0;
    for _ in 0..MAX_STEPS {
        let x = s.origin + dir * t;
        if x.min_element() < 0.0 || x.max_element() > res {
            break;
        }
        let h = s.lift + t * dn;
        let own = 2.0 * t * tan_half;
        let c = own.min((h - s.margin) / (3.0 * s.l1)).max(1.0);
        // Held to half its cone's footprint or less: the guard step; a blend
        // up to all of it (cone_trace.glsl).
        let blend = (2.0 * c / own - 1.0).clamp(0.0, 1.0);
        let step = params.guard_step as f64 + (step - params.guard_step as f64) * blend;
        count.samples += 1;
        count.by_level[(c.log2().floor() as usize).min(voxels.top()).min(LEVEL_SLOTS - 1)] += 1;
        let a = if voxels.directional.is_some() {
            let mu = voxels.sample(x, c.log2(), dir.abs()).max(0.0);
            1.0 - (-mu * step * c).exp()
        } else {
            let a = voxels.sample(x, c.log2(), DVec3::ZERO).clamp(0.0, 1.0);
            let density = params.density as f64;
            if density > 0.0 {
                1.0 - (-density * a * step * c).exp()
            } else {
                1.0 - (1.0 - a).powf(step)
            }
        };
        occ += (1.0 - occ) * a;
        count.idle_tail = if a > 0.0 { 0 } else { count.idle_tail + 1 };
        if occ >= params.opaque as f64 {
            break;
        }
        t += step * c;
        count_in_group += 1;
        if jump && count_in_group == JUMP_EVERY {
            // After every JUMP_EVERY samples, from the next sample's place:
            // no further than where c outgrows 2^⌈log2 c⌉ (the reach would
            // grow), the larger t at which either term of its min reaches it.
            count_in_group = 0;
            let x = s.origin + dir * t;
            if leaves_occupied(voxels.occupied_box(), x, dir, t, tan_half) {
                count.stops += 1;
                break;
            }
            let c = (2.0 * t * tan_half).min((s.lift + t * dn - s.margin) / (3.0 * s.l1)).max(1.0);
            let cap = c.log2().ceil().exp2();
            let t_cap = (cap / (2.0 * tan_half)).max((3.0 * s.l1 * cap + s.margin - s.lift) / dn);
            let to = distance_exit(voxels, x, dir, c).min(t_cap - t).max(0.0);
            if to > 0.0 {
                t += to;
                count.jumps += 1;
            }
        }
    }
    1.0 - occ
}

/// Cone-traced visibility at a surface point (world position, unit normal),
/// and toward each light (unit direction, half-angle).
// As the shader's entry point reads them: one argument per input.
#[allow(clippy::too_many_arguments)]
pub fn trace_pixel(
    voxels: &VoxelPyramid,
    grid: &VoxelGrid,
    cones: &ConeSet,
    layout: &SectorLayout,
    params: &TraceParams,
    world: DVec3,
    n: DVec3,
    lights: &[(DVec3, f64)],
) -> PixelVisibility {
    let setup = TraceSetup { voxels, grid, cones, layout, params };
    trace_pixel_counted(&setup, world, n, lights, true).0
}

/// What every pixel of a frame is traced through.
pub struct TraceSetup<'a> {
    pub voxels: &'a VoxelPyramid,
    pub grid: &'a VoxelGrid,
    pub cones: &'a ConeSet,
    pub layout: &'a SectorLayout,
    pub params: &'a TraceParams,
}

/// Samples per hemisphere cone and per light cone (below the horizon: none).
#[derive(Clone, Debug, Default)]
pub struct PixelSamples {
    pub cones: Vec<ConeSamples>,
    pub lights: Vec<ConeSamples>,
}

/// [`trace_pixel`], counting each cone's samples; `light_jumps: false`
/// traces the light cones without the empty-space jump and the early stop
/// (what the GPU tracer did before them: the before/after columns of
/// `cone_costs`).
pub fn trace_pixel_counted(
    setup: &TraceSetup,
    world: DVec3,
    n: DVec3,
    lights: &[(DVec3, f64)],
    light_jumps: bool,
) -> (PixelVisibility, PixelSamples) {
    let &TraceSetup { voxels, grid, cones, layout, params } = setup;
    let n = n.normalize();
    let s = start(grid, params, world, n);
    let frame = tangent_frame(n);
    let mut v = Vec::with_capacity(cones.len());
    let mut counts = PixelSamples::default();
    let mut bent = DVec3::ZERO;
    for j in 0..cones.len() {
        let d = frame.to_world(cones.axes[j]).normalize();
        let mut count = ConeSamples::default();
        let vj = trace_cone(voxels, params, &s, d, cones.half_angles[j].tan(), d.dot(n), false, &mut count);
        counts.cones.push(count);
        bent += cones.weights[j] * vj * d;
        v.push(vj);
    }
    let total: f64 = cones.weights.iter().sum();
    let ao = cones.weights.iter().zip(&v).map(|(w, x)| w * x).sum::<f64>() / total;
    let bent = if bent.length() > 1e-6 { bent.normalize() } else { n };
    let lights = lights
        .iter()
        .map(|&(d, alpha)| {
            let dn = d.dot(n);
            let mut count = ConeSamples::default();
            let v = if dn > 0.0 {
                trace_cone(voxels, params, &s, d, alpha.tan(), dn, light_jumps, &mut count)
            } else {
                0.0
            };
            counts.lights.push(count);
            v
        })
        .collect();
    (PixelVisibility { sectors: layout.sector_visibility(cones, &v), cones: v, ao, bent, lights }, counts)
}

#[cfg(test)]
mod tests {
    use super::chebyshev_distance;

    /// The axis-by-axis distance against its definition, the least
    /// max(|Δx|, |Δy|, |Δz|) to an occupied cell, on random grids.
    #[test]
    fn chebyshev_distance_is_the_nearest_occupied_cell() {
        let r = 12usize;
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for (fill, cap) in [(0.002, 6u8), (0.01, 16), (0.05, 3), (0.0, 5)] {
            let occupied: Vec<bool> = (0..r * r * r)
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    (seed >> 11) as f64 / (1u64 << 53) as f64 <= fill
                })
                .collect();
            let got = chebyshev_distance(r, &occupied, cap);
            let cell = |i: usize| [i % r, i / r % r, i / (r * r)].map(|v| v as i64);
            for (i, &g) in got.iter().enumerate() {
                let p = cell(i);
                let nearest = (0..r * r * r)
                    .filter(|&j| occupied[j])
                    .map(|j| (0..3).map(|k| (cell(j)[k] - p[k]).abs()).max().unwrap())
                    .min()
                    .map_or(cap, |d| d.min(cap as i64) as u8);
                assert_eq!(g, nearest, "cell {p:?}, fill {fill}, cap {cap}");
            }
        }
    }
}
