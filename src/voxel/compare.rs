//! A GPU voxelization against the exact CPU set, counted both ways: voxels
//! the GPU missed (must be none: the voxelizer is conservative) and voxels
//! it set beyond the exact set, by how far they lie from it. Shared by
//! tests/voxelize.rs and the hard-case suite: "nothing missed" alone would
//! pass a voxelizer that fills the grid.

use super::twin::Voxels;

/// How a GPU occupancy (`[z][y][x]`, non-zero = set) differs from the exact set.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub exact: usize,
    pub gpu: usize,
    /// Exact voxels the GPU left empty, first few as (x, y, z).
    pub missed: usize,
    pub first_missed: Vec<[usize; 3]>,
    /// Degenerate triangles the reference skipped.
    pub skipped: usize,
    /// GPU voxels with no exact voxel among their 26 neighbours, and those
    /// with none within two voxels (Chebyshev).
    pub beyond_one: usize,
    pub far: usize,
    pub first_far: Vec<[usize; 3]>,
}

impl Comparison {
    /// GPU voxels beyond the exact set, over the exact set's size.
    pub fn extra_share(&self) -> f64 {
        (self.gpu - (self.exact - self.missed)) as f64 / self.exact.max(1) as f64
    }

    /// GPU voxels more than one voxel out, over the GPU's count.
    pub fn beyond_one_share(&self) -> f64 {
        self.beyond_one as f64 / self.gpu.max(1) as f64
    }
}

pub fn compare(exact: &Voxels, gpu: &[u8]) -> Comparison {
    let r = exact.grid.resolution as usize;
    let xyz = |i: usize| [i % r, (i / r) % r, i / (r * r)];
    let missed: Vec<usize> = (0..gpu.len()).filter(|&i| exact.occupied[i] != 0 && gpu[i] == 0).collect();
    let far = beyond(&exact.occupied, gpu, r, 2);
    Comparison {
        exact: exact.count(),
        gpu: gpu.iter().filter(|v| **v != 0).count(),
        missed: missed.len(),
        first_missed: missed.iter().take(5).map(|&i| xyz(i)).collect(),
        skipped: exact.skipped_degenerate,
        beyond_one: beyond(&exact.occupied, gpu, r, 1).len(),
        far: far.len(),
        first_far: far.iter().take(5).map(|&i| xyz(i)).collect(),
    }
}

/// Indices of voxels set in `gpu` with no voxel of `exact` within `radius`
/// voxels on every axis (`[z][y][x]` grids of side `r`).
pub fn beyond(exact: &[u8], gpu: &[u8], r: usize, radius: i64) -> Vec<usize> {
    let near = |i: usize| {
        let (x, y, z) = ((i % r) as i64, ((i / r) % r) as i64, (i / (r * r)) as i64);
        let inside = |v: i64| (0..r as i64).contains(&v);
        let span = || -radius..=radius;
        span().any(|dz| {
            span().any(|dy| {
                span().any(|dx| {
                    let (a, b, c) = (x + dx, y + dy, z + dz);
                    inside(a) && inside(b) && inside(c) && exact[((c * r as i64 + b) * r as i64 + a) as usize] != 0
                })
            })
        })
    };
    (0..gpu.len()).filter(|&i| gpu[i] != 0 && exact[i] == 0 && !near(i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxel::VoxelGrid;

    fn one_voxel() -> Voxels {
        let grid = VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution: 8 };
        let mut occupied = vec![0u8; 512];
        occupied[grid.index(4, 4, 4)] = 1;
        Voxels { grid, occupied, triangles: 1, skipped_degenerate: 0 }
    }

    /// The two failures the comparison exists to catch: a full grid (no
    /// miss, everything extra) and an empty one (every voxel missed).
    #[test]
    fn a_full_grid_and_an_empty_grid_are_both_caught() {
        let exact = one_voxel();
        let full = compare(&exact, &[255u8; 512]);
        assert_eq!(full.missed, 0);
        assert_eq!(full.beyond_one, 512 - 27, "all but the 3³ block around the voxel");
        assert_eq!(full.far, 512 - 125);
        let empty = compare(&exact, &[0u8; 512]);
        assert_eq!((empty.missed, empty.first_missed.clone(), empty.gpu), (1, vec![[4, 4, 4]], 0));
        let same = compare(&exact, &exact.occupied);
        assert_eq!((same.missed, same.beyond_one, same.extra_share()), (0, 0, 0.0));
    }
}
