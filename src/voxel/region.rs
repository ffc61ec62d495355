//! Boxes of voxels: what a moved object can have changed, so that only
//! they are cleared, voxelized again and filtered into the mips.
//!
//! A box holds every voxel an object's triangles can set: the voxels its
//! world bounds touch (closed boxes, like the voxelizer) and `MARGIN` more
//! on each side for what the conservative rasterizer and f32 rounding add
//! (the hard cases measure at most 2 voxels set beyond the exact ones; the
//! GPU transforms vertices where the CPU transforms box corners).

use super::VoxelGrid;
use crate::scene::Aabb;
use glam::Vec3;

/// Voxels of slack on each side of an object's bounds.
pub const MARGIN: i64 = 3;

/// Voxels `min..max` per axis (max exclusive), never empty.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VoxelBox {
    pub min: [u32; 3],
    pub max: [u32; 3],
}

impl VoxelBox {
    /// This box and `n` voxels more on each side, clipped to `grid`.
    pub fn grown(&self, n: u32, grid: &VoxelGrid) -> VoxelBox {
        VoxelBox { min: self.min.map(|v| v.saturating_sub(n)), max: self.max.map(|v| (v + n).min(grid.resolution)) }
    }

    /// The whole grid.
    pub fn all(grid: &VoxelGrid) -> VoxelBox {
        VoxelBox { min: [0; 3], max: [grid.resolution; 3] }
    }

    /// The voxels `bounds` (world space) can set, clipped to the grid;
    /// None when that leaves nothing (an object wholly outside).
    pub fn of_world(grid: &VoxelGrid, bounds: &Aabb) -> Option<VoxelBox> {
        if bounds.is_empty() {
            return None;
        }
        let lo = grid.to_voxel(bounds.min.as_dvec3());
        let hi = grid.to_voxel(bounds.max.as_dvec3());
        if !(lo.is_finite() && hi.is_finite()) {
            return Some(VoxelBox::all(grid));
        }
        let r = grid.resolution as i64;
        let mut b = VoxelBox { min: [0; 3], max: [0; 3] };
        for a in 0..3 {
            let min = (lo[a].floor() as i64 - MARGIN).clamp(0, r);
            let max = (hi[a].floor() as i64 + 1 + MARGIN).clamp(0, r);
            if min >= max {
                return None;
            }
            (b.min[a], b.max[a]) = (min as u32, max as u32);
        }
        Some(b)
    }

    pub fn extent(&self) -> [u32; 3] {
        [0, 1, 2].map(|a| self.max[a] - self.min[a])
    }

    pub fn voxels(&self) -> u64 {
        self.extent().iter().map(|&e| e as u64).product()
    }

    /// Whether the boxes share a voxel.
    pub fn overlaps(&self, other: &VoxelBox) -> bool {
        (0..3).all(|a| self.min[a] < other.max[a] && other.min[a] < self.max[a])
    }

    pub fn union(&self, other: &VoxelBox) -> VoxelBox {
        VoxelBox {
            min: [0, 1, 2].map(|a| self.min[a].min(other.min[a])),
            max: [0, 1, 2].map(|a| self.max[a].max(other.max[a])),
        }
    }

    /// The texels of pyramid level `k` whose cells hold any of these voxels.
    pub fn at_level(&self, k: u32) -> VoxelBox {
        let cell = 1u32 << k;
        VoxelBox { min: self.min.map(|v| v >> k), max: self.max.map(|v| v.div_ceil(cell)) }
    }
}

/// The same voxels as `boxes`, as boxes that share none: overlapping ones
/// are replaced by their union until none overlap (each box is then
/// cleared, filled and filtered once).
pub fn disjoint(mut boxes: Vec<VoxelBox>) -> Vec<VoxelBox> {
    loop {
        let pair = (0..boxes.len())
            .flat_map(|i| (i + 1..boxes.len()).map(move |j| (i, j)))
            .find(|&(i, j)| boxes[i].overlaps(&boxes[j]));
        match pair {
            Some((i, j)) => {
                let b = boxes.swap_remove(j);
                boxes[i] = boxes[i].union(&b);
            }
            None => return boxes,
        }
    }
}

/// World bounds of an object-space box under `transform` (its eight corners).
pub fn transformed_bounds(object: &Aabb, transform: glam::Mat4) -> Aabb {
    if object.is_empty() {
        return Aabb::empty();
    }
    Aabb::from_points((0..8).map(|i| {
        let pick = |bit: usize, a: usize| if i >> bit & 1 == 1 { object.max[a] } else { object.min[a] };
        transform.transform_point3(Vec3::new(pick(0, 0), pick(1, 1), pick(2, 2)))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> VoxelGrid {
        VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution: 64 }
    }

    #[test]
    fn a_box_covers_its_bounds_with_the_margin_and_is_clipped_to_the_grid() {
        let b = Aabb { min: Vec3::new(10.5, 20.0, 30.2), max: Vec3::new(12.0, 20.5, 31.9) };
        let v = VoxelBox::of_world(&grid(), &b).unwrap();
        let m = MARGIN as u32;
        // 20.0 lies on a voxel plane: voxel 19 touches it (closed boxes) only
        // through the margin, which covers it.
        assert_eq!(v, VoxelBox { min: [10 - m, 20 - m, 30 - m], max: [13 + m, 21 + m, 32 + m] });
        let edge = Aabb { min: Vec3::new(-5.0, 62.0, 0.0), max: Vec3::new(1.0, 70.0, 1.0) };
        assert_eq!(
            VoxelBox::of_world(&grid(), &edge).unwrap(),
            VoxelBox { min: [0, 62 - m, 0], max: [2 + m, 64, 2 + m] }
        );
        let outside = Aabb { min: Vec3::splat(80.0), max: Vec3::splat(90.0) };
        assert_eq!(VoxelBox::of_world(&grid(), &outside), None);
    }

    #[test]
    fn levels_round_outwards_and_disjoint_merges_only_what_overlaps() {
        let b = VoxelBox { min: [3, 4, 5], max: [9, 8, 6] };
        assert_eq!(b.at_level(1), VoxelBox { min: [1, 2, 2], max: [5, 4, 3] });
        assert_eq!(b.at_level(6), VoxelBox { min: [0; 3], max: [1; 3] });
        let far = VoxelBox { min: [40; 3], max: [50; 3] };
        let touching = VoxelBox { min: [9, 4, 5], max: [12, 8, 6] };
        let inside = VoxelBox { min: [4, 5, 5], max: [5, 6, 6] };
        let merged = disjoint(vec![b, far, touching, inside]);
        assert_eq!(merged.len(), 3, "{merged:?}");
        let after = disjoint(vec![b, inside, far]);
        assert_eq!(after, vec![b, far]);
        let chain = disjoint(vec![b, VoxelBox { min: [8, 4, 5], max: [45, 45, 45] }, far]);
        assert_eq!(chain, vec![VoxelBox { min: [3, 4, 5], max: [50, 50, 50] }]);
    }

    #[test]
    fn transformed_bounds_hold_every_transformed_corner() {
        let object = Aabb { min: Vec3::new(-1.0, 0.0, -2.0), max: Vec3::new(1.0, 3.0, 2.0) };
        let m = glam::Mat4::from_rotation_y(0.7) * glam::Mat4::from_translation(Vec3::new(5.0, 1.0, 0.0));
        let w = transformed_bounds(&object, m);
        for p in [object.min, object.max, Vec3::new(1.0, 0.0, -2.0)] {
            let q = m.transform_point3(p);
            assert!(q.cmpge(w.min - 1e-5).all() && q.cmple(w.max + 1e-5).all());
        }
    }
}
