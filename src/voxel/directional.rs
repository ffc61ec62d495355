//! The anisotropic voxel pyramid (`--voxel-mips anisotropic`, design.md §3):
//! every level above 0 keeps an extinction per axis direction instead of
//! one isotropic coverage, so that a one-voxel wall stays opaque face-on at
//! every level while a thin pillar stays as open as the share of the cone
//! it blocks.
//!
//! Construction, per parent cell and axis: the 2×2×2 children form four
//! columns along the axis; each column composes its two children front to
//! back (transmittances multiply: T = e^−(τ_front + τ_back)), and the
//! parent's transmittance is the mean over the four columns, T̄; its
//! optical depth across the cell is τ = −ln T̄, capped at
//! `MAX_OPTICAL_DEPTH` (opaque). Multiplication commutes, so looking along
//! +X or −X gives the same number: the six face opacities are three pairs
//! and the pyramid stores three. Six would only differ for radiance
//! (emission seen from either side), which this renderer does not carry.
//!
//! What is stored is the extinction per level-0 voxel length, μ = τ / 2^k at
//! level k, as RGBA16F (RGB = x, y, z; A unused), not the opacity: the
//! tracer's trilinear filter (the texture unit's or the exact one) then
//! blends optical depth linearly — within a level and across levels — the
//! way the isotropic density model blends coverage, so a thin opaque layer
//! keeps its whole depth however the samples fall on it. Blending opacities
//! instead lets a cone through: a 1-opaque cell between open ones, sampled
//! at quarter offsets, transmits (0.75 · 0.25)² ≈ 19 %.
//!
//! Level 0 comes from the voxelizer's face coverage (src/voxel/coverage.rs:
//! along each axis, 1 − c·(1 − e^−σ) transmitted, inside corners closed): a
//! wholly covered voxel has depth σ across it (`--cone-density`); σ = 0
//! means opaque (`MAX_OPTICAL_DEPTH`). A cone weighs the axes by |d|.
//!
//! The GPU builds the levels in f32 and stores them as f16
//! (`voxel_mips_directional*.comp`); `directional_f64` and `next_level_f64`
//! are the f64 construction the tests hold each stored level to.

use crate::shader_constants::MAX_OPTICAL_DEPTH;

/// `--voxel-mips`: which pyramid the cone tracer samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum, serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "cli", serde(rename_all = "lowercase"))]
pub enum VoxelMips {
    /// One coverage fraction per voxel (the paper's): the mean of the 2×2×2
    /// children.
    Isotropic,
    /// Three directional extinctions per voxel (±X, ±Y, ±Z), level 0 from
    /// the face coverage, sampled by the cone's direction. The default:
    /// closed rooms stay closed and thin geometry stays as open as it is
    /// (docs/design.md §3).
    #[default]
    Anisotropic,
}

impl VoxelMips {
    /// The pyramid's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            VoxelMips::Isotropic => "isotropic",
            VoxelMips::Anisotropic => "anisotropic",
        }
    }
}

/// Optical depth of one occupied level-0 voxel along its edge for density
/// σ; the coverage model (σ = 0) makes voxels opaque.
pub fn voxel_depth(density: f32) -> f32 {
    if density > 0.0 {
        density.min(MAX_OPTICAL_DEPTH as f32)
    } else {
        MAX_OPTICAL_DEPTH as f32
    }
}

/// Child index within a 2×2×2 block: x + 2y + 4z.
fn child(x: usize, y: usize, z: usize) -> usize {
    x + 2 * y + 4 * z
}

/// For axis `axis`, the four (lower, upper) child index pairs of the columns along it.
pub fn columns(axis: usize) -> [(usize, usize); 4] {
    std::array::from_fn(|i| {
        let (u, v) = (i & 1, i >> 1);
        match axis {
            0 => (child(0, u, v), child(1, u, v)),
            1 => (child(u, 0, v), child(u, 1, v)),
            _ => (child(u, v, 0), child(u, v, 1)),
        }
    })
}

/// Optical depth across a parent cell from its four columns' transmittances.
fn depth_of_mean(transmittances: impl Iterator<Item = f64>) -> f64 {
    let mean = transmittances.sum::<f64>() / 4.0;
    let cap = MAX_OPTICAL_DEPTH as f64;
    (-mean.max((-cap).exp()).ln()).min(cap)
}

/// Applies `parent` to every 2×2×2 block of a level `r`³ (`[z][y][x]`).
fn blocks<T: Copy + Default>(r: usize, at: impl Fn(usize) -> T, parent: impl Fn(&[T; 8]) -> T) -> Vec<T> {
    let h = (r / 2).max(1);
    let mut out = vec![T::default(); h * h * h];
    for z in 0..h {
        for y in 0..h {
            for x in 0..h {
                let children: [T; 8] = std::array::from_fn(|k| {
                    let (dx, dy, dz) = (k & 1, (k >> 1) & 1, k >> 2);
                    at(((2 * z + dz) * r + 2 * y + dy) * r + 2 * x + dx)
                });
                out[(z * h + y) * h + x] = parent(&children);
            }
        }
    }
    out
}

/// The six face depths (+X, −X, +Y, −Y, +Z, −Z) across the cells of every
/// level above 0, in f64, each composed front to back in its own viewing
/// order from level-0 depths across a voxel along x, y, z (`[z][y][x]`).
pub fn directional_f64(level0: &[[f64; 3]], resolution: u32) -> Vec<Vec<[f64; 6]>> {
    let mut levels: Vec<Vec<[f64; 6]>> = Vec::new();
    let mut current: Vec<[f64; 6]> = level0.iter().map(|a| [a[0], a[0], a[1], a[1], a[2], a[2]]).collect();
    let mut r = resolution as usize;
    while r > 1 {
        let out = blocks(
            r,
            |i| current[i],
            |c| {
                std::array::from_fn(|face| {
                    let axis = face / 2;
                    let along = |(lo, hi): (usize, usize)| {
                        // Looking along +axis the lower child is in front.
                        let (front, back) =
                            if face % 2 == 0 { (c[lo][face], c[hi][face]) } else { (c[hi][face], c[lo][face]) };
                        (-front).exp() * (-back).exp()
                    };
                    depth_of_mean(columns(axis).into_iter().map(along))
                })
            },
        );
        levels.push(out.clone());
        current = out;
        r /= 2;
    }
    levels
}

/// The parent level, as stored (extinction per voxel), in f64 from a
/// stored level `k` of side `resolution` (k = 0: the occupancy, `depth0`
/// per occupied voxel; else the extinctions): what one GPU step must
/// reproduce to within the f16 rounding of its result.
pub fn next_level_f64(child_level: ChildLevel, resolution: u32) -> Vec<[f64; 3]> {
    let (cell, at): (f64, Box<dyn Fn(usize) -> [f64; 3]>) = match child_level {
        ChildLevel::Occupancy { occupancy, depth0 } => {
            (1.0, Box::new(move |i| if occupancy[i] != 0 { [depth0 as f64; 3] } else { [0.0; 3] }))
        }
        ChildLevel::Extinction { level, k } => {
            let cell = (1u64 << k) as f64;
            (cell, Box::new(move |i| level[i].map(|m| m as f64 * cell)))
        }
    };
    blocks(resolution as usize, at, |c| {
        std::array::from_fn(|axis| {
            let along = |(lo, hi): (usize, usize)| (-c[lo][axis] - c[hi][axis]).exp();
            depth_of_mean(columns(axis).into_iter().map(along)) / (2.0 * cell)
        })
    })
}

/// A level to build the next one from (`next_level_f64`).
pub enum ChildLevel<'a> {
    /// Level 0: non-zero = occupied, each with optical depth `depth0`.
    Occupancy { occupancy: &'a [u8], depth0: f32 },
    /// Level k ≥ 1 as stored: extinction per voxel along x, y, z.
    Extinction { level: &'a [[f32; 3]], k: u32 },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall one voxel thick in the plane `axis` = `at`, filling the grid sideways.
    fn wall(r: usize, axis: usize, at: usize) -> Vec<f64> {
        (0..r * r * r).map(|i| ([i % r, i / r % r, i / (r * r)][axis] == at) as u8 as f64).collect()
    }

    #[test]
    fn a_wall_keeps_its_depth_face_on_and_its_coverage_edge_on() {
        for axis in 0..3 {
            let levels = directional_f64(&wall(16, axis, 5).iter().map(|v| [v * 64.0; 3]).collect::<Vec<_>>(), 16);
            assert_eq!(levels.len(), 4);
            for (k, level) in levels.iter().enumerate() {
                let side = 16usize >> (k + 1);
                let holding: Vec<&[f64; 6]> = level.iter().filter(|p| p[2 * axis] > 0.0).collect();
                assert_eq!(holding.len(), side * side, "axis {axis} level {}", k + 1);
                assert!(holding.iter().all(|p| (p[2 * axis] - 64.0).abs() < 1e-9 && p[2 * axis + 1] == p[2 * axis]));
            }
            // Edge-on at level 1 the wall covers half the cross-section.
            let other = 2 * ((axis + 1) % 3);
            let edge = levels[0].iter().map(|p| p[other]).fold(0.0, f64::max);
            assert!((edge - 2f64.ln()).abs() < 1e-9, "edge-on depth {edge}");
        }
    }

    #[test]
    fn depths_are_capped() {
        assert_eq!(voxel_depth(0.0), 64.0);
        assert_eq!(voxel_depth(0.5), 0.5);
        assert_eq!(voxel_depth(1e9), 64.0);
        let solid = directional_f64(&[[64.0; 3]; 8], 2);
        assert_eq!(solid[0][0], [64.0; 6]);
    }
}
