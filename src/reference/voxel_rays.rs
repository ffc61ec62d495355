//! Rays against the level-0 voxel grid (the voxel oracle): what the cone
//! tracer would see with exact rays instead of cones through a mip pyramid.
//! A voxel occludes if it is occupied at all (level 0 is the conservative
//! occupancy, 0 or 1). Amanatides–Woo traversal in voxel coordinates.

use crate::voxel::VoxelGrid;
use glam::DVec3;

pub struct VoxelRays {
    pub grid: VoxelGrid,
    /// Level 0, `[z][y][x]`, nonzero = occupied.
    occupied: Vec<u8>,
}

impl VoxelRays {
    pub fn new(grid: VoxelGrid, level0: Vec<u8>) -> VoxelRays {
        let r = grid.resolution as usize;
        assert_eq!(level0.len(), r * r * r, "level 0 of a {r}³ grid");
        VoxelRays { grid, occupied: level0 }
    }

    fn at(&self, i: [i64; 3]) -> bool {
        let r = self.grid.resolution as usize;
        self.occupied[(i[2] as usize * r + i[1] as usize) * r + i[0] as usize] != 0
    }

    /// Whether the ray from `origin` (voxel coordinates) along unit `dir`
    /// meets an occupied voxel before it leaves the grid. Outside the grid
    /// is empty, as for the cone tracer.
    pub fn occluded(&self, origin: DVec3, dir: DVec3) -> bool {
        let res = self.grid.resolution as f64;
        // Clip the ray to the grid box.
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..3 {
            if dir[a].abs() < 1e-300 {
                if origin[a] < 0.0 || origin[a] > res {
                    return false;
                }
                continue;
            }
            let (ta, tb) = ((0.0 - origin[a]) / dir[a], (res - origin[a]) / dir[a]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if t0 > t1 {
            return false;
        }
        let p = origin + dir * t0;
        let last = self.grid.resolution as i64 - 1;
        let mut cell = [0i64; 3];
        let (mut step, mut t_max, mut t_delta) = ([0i64; 3], [f64::INFINITY; 3], [f64::INFINITY; 3]);
        for a in 0..3 {
            cell[a] = (p[a].floor() as i64).clamp(0, last);
            if dir[a] > 0.0 {
                step[a] = 1;
                t_delta[a] = 1.0 / dir[a];
                t_max[a] = t0 + ((cell[a] + 1) as f64 - p[a]) / dir[a];
            } else if dir[a] < 0.0 {
                step[a] = -1;
                t_delta[a] = -1.0 / dir[a];
                t_max[a] = t0 + (cell[a] as f64 - p[a]) / dir[a];
            }
        }
        loop {
            if self.at(cell) {
                return true;
            }
            let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            if t_max[a] > t1 {
                return false;
            }
            cell[a] += step[a];
            if cell[a] < 0 || cell[a] > last {
                return false;
            }
            t_max[a] += t_delta[a];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(r: u32) -> VoxelGrid {
        VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution: r }
    }

    #[test]
    fn a_wall_of_voxels_blocks_rays_through_it_and_not_past_it() {
        let r = 16usize;
        let mut occ = vec![0u8; r * r * r];
        // The plane x = 10 (voxel column 10), all y and z.
        for z in 0..r {
            for y in 0..r {
                occ[(z * r + y) * r + 10] = 255;
            }
        }
        let v = VoxelRays::new(grid(16), occ);
        let o = DVec3::new(2.5, 8.0, 8.0);
        assert!(v.occluded(o, DVec3::X));
        assert!(v.occluded(o, DVec3::new(1.0, 0.3, -0.2).normalize()));
        assert!(!v.occluded(o, DVec3::NEG_X));
        assert!(!v.occluded(o, DVec3::Y));
        // Leaves through the top (y = 16) before reaching x = 10.
        assert!(!v.occluded(o, DVec3::new(0.5, 1.0, 0.0).normalize()));
        // Starting outside the grid and entering it through the wall.
        assert!(v.occluded(DVec3::new(30.0, 8.0, 8.0), DVec3::NEG_X));
        assert!(!v.occluded(DVec3::new(30.0, 8.0, 8.0), DVec3::X));
    }
}
