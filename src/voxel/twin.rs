//! CPU reference voxelizer in f64: the exact set of voxels each triangle
//! touches (separating-axis triangle/box test, closed boxes), and the mip
//! average the GPU must reproduce bit for bit.

use super::VoxelGrid;
use crate::scene::Scene;
use glam::DVec3;

/// Triangles whose area is below this fraction of their longest edge squared
/// are zero-area for both voxelizers: skipped and counted.
pub const DEGENERATE_REL_AREA: f64 = 1e-7;

#[derive(Clone, Debug)]
pub struct Voxels {
    pub grid: VoxelGrid,
    /// Level 0, `[z][y][x]`, 1 = occupied.
    pub occupied: Vec<u8>,
    pub triangles: usize,
    pub skipped_degenerate: usize,
}

impl Voxels {
    pub fn count(&self) -> usize {
        self.occupied.iter().filter(|v| **v != 0).count()
    }
}

/// Twice the area over the longest edge squared: 0 for collinear vertices.
pub fn relative_area(t: &[DVec3; 3]) -> f64 {
    let l2 = (t[1] - t[0]).length_squared().max((t[2] - t[1]).length_squared()).max((t[0] - t[2]).length_squared());
    if l2 == 0.0 {
        return 0.0;
    }
    (t[1] - t[0]).cross(t[2] - t[0]).length() / l2
}

pub fn voxelize(scene: &Scene, grid: &VoxelGrid) -> Voxels {
    let r = grid.resolution;
    let mut occupied = vec![0u8; grid.voxel_count()];
    let (mut triangles, mut skipped) = (0, 0);
    for (t, _) in scene.world_triangles() {
        triangles += 1;
        let v = t.map(|p| grid.to_voxel(p.as_dvec3()));
        // A NaN area (a non-finite vertex) counts as degenerate.
        if relative_area(&v).partial_cmp(&DEGENERATE_REL_AREA) != Some(std::cmp::Ordering::Greater) {
            skipped += 1;
            continue;
        }
        let lo = v[0].min(v[1]).min(v[2]);
        let hi = v[0].max(v[1]).max(v[2]);
        // Closed boxes: a vertex on a voxel plane touches the voxel below it too.
        let range = |a: f64, b: f64| -> Option<(u32, u32)> {
            let i0 = (a.floor() - if a == a.floor() { 1.0 } else { 0.0 }).max(0.0);
            let i1 = b.floor().min(r as f64 - 1.0);
            (i1 >= i0).then_some((i0 as u32, i1 as u32))
        };
        let (Some(xs), Some(ys), Some(zs)) = (range(lo.x, hi.x), range(lo.y, hi.y), range(lo.z, hi.z)) else {
            continue;
        };
        for z in zs.0..=zs.1 {
            for y in ys.0..=ys.1 {
                for x in xs.0..=xs.1 {
                    let centre = DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5);
                    if triangle_box_overlap(&v, centre, 0.5) {
                        occupied[grid.index(x, y, z)] = 1;
                    }
                }
            }
        }
    }
    Voxels { grid: *grid, occupied, triangles, skipped_degenerate: skipped }
}

/// Separating-axis test of a triangle against the closed axis-aligned cube
/// `centre ± half` (Akenine-Möller's 13 axes): they overlap unless some axis
/// separates them strictly.
pub fn triangle_box_overlap(tri: &[DVec3; 3], centre: DVec3, half: f64) -> bool {
    let v = tri.map(|p| p - centre);
    let separated = |axis: DVec3| -> bool {
        let p = v.map(|x| x.dot(axis));
        let r = half * (axis.x.abs() + axis.y.abs() + axis.z.abs());
        p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
    };
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        if separated(axis) {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    if separated(e[0].cross(e[1])) {
        return false;
    }
    for edge in e {
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            let a = edge.cross(axis);
            if a != DVec3::ZERO && separated(a) {
                return false;
            }
        }
    }
    true
}

/// One mip level down: each voxel is the rounded average of its 2×2×2
/// children as unorm8 integers, `(Σ + 4) / 8` — what `voxel_mips.comp` does.
pub fn mip_down(level: &[u8], resolution: u32) -> Vec<u8> {
    let r = resolution as usize;
    let h = (r / 2).max(1);
    let mut out = vec![0u8; h * h * h];
    for z in 0..h {
        for y in 0..h {
            for x in 0..h {
                let mut sum = 0u32;
                for (dx, dy, dz) in (0..8).map(|i| (i & 1, (i >> 1) & 1, (i >> 2) & 1)) {
                    sum += level[((2 * z + dz) * r + 2 * y + dy) * r + 2 * x + dx] as u32;
                }
                out[(z * h + y) * h + x] = ((sum + 4) / 8) as u8;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [DVec3; 3] {
        [DVec3::from(a), DVec3::from(b), DVec3::from(c)]
    }

    #[test]
    fn sat_agrees_with_obvious_cases() {
        let c = DVec3::splat(0.5);
        assert!(triangle_box_overlap(&tri([0.2, 0.2, 0.5], [0.8, 0.2, 0.5], [0.5, 0.8, 0.5]), c, 0.5));
        assert!(!triangle_box_overlap(&tri([2.0, 0.0, 0.0], [3.0, 0.0, 0.0], [2.0, 1.0, 0.0]), c, 0.5));
        // Touching the face x = 1 counts (closed boxes).
        assert!(triangle_box_overlap(&tri([1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.0, 1.0]), c, 0.5));
        // A large triangle whose plane misses the box corner diagonal.
        assert!(!triangle_box_overlap(&tri([-5.0, -5.0, 2.5], [5.0, -5.0, 2.5], [0.0, 5.0, 2.5]), c, 0.5));
        // Big triangle slicing through the box without any vertex inside.
        assert!(triangle_box_overlap(&tri([-5.0, -5.0, 0.5], [5.0, -5.0, 0.5], [0.0, 5.0, 0.5]), c, 0.5));
        // A vertical triangle in the plane x + y = 1.6 cuts the box's corner
        // region (x + y reaches 2 there); in x + y = 2.2 it clears it.
        assert!(triangle_box_overlap(&tri([1.6, 0.0, -1.0], [0.0, 1.6, -1.0], [1.6, 0.0, 2.0]), c, 0.5));
        assert!(!triangle_box_overlap(&tri([2.2, 0.0, -1.0], [0.0, 2.2, -1.0], [2.2, 0.0, 2.0]), c, 0.5));
        // Beyond the box's (1, 1, z) edge.
        assert!(!triangle_box_overlap(&tri([1.3, 2.0, 0.5], [2.0, 1.3, 0.5], [5.0, 5.0, 5.0]), c, 0.5));
    }

    #[test]
    fn degenerate_triangles_are_recognised() {
        assert_eq!(relative_area(&tri([0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0])), 0.0);
        assert_eq!(relative_area(&tri([1.0; 3], [1.0; 3], [1.0; 3])), 0.0);
        assert!(relative_area(&tri([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])) > 0.4);
    }

    #[test]
    fn mip_rounds_like_the_shader() {
        let mut level = vec![0u8; 8];
        level[0] = 255;
        assert_eq!(mip_down(&level, 2), vec![32]); // (255 + 4) / 8 = 32
        assert_eq!(mip_down(&[255u8; 8], 2), vec![255]);
        assert_eq!(mip_down(&[3u8; 8], 2), vec![3]);
    }
}
