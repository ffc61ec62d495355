//! The voxel grid and its CPU reference voxelizer.
//!
//! Mapping (the one definition; GPU shaders and the CPU reference both use
//! the `origin` and `voxel_size` stored here, as f32):
//!
//!   voxel coordinates  v = (p − origin) / voxel_size
//!   voxel (i, j, k)    covers origin + [i, i+1] × [j, j+1] × [k, k+1] · voxel_size
//!
//! Boxes are closed for overlap: a surface lying exactly on the plane
//! between two voxels occupies both (conservative: never a missed voxel).
//! Image texel (x, y, z) of the 3D image is voxel (i, j, k) = (x, y, z);
//! `.npy` exports are indexed `[z][y][x]`.

pub mod compare;
pub mod coverage;
pub mod directional;
pub mod region;
pub mod twin;

pub use directional::VoxelMips;

use crate::scene::Aabb;
use glam::{DVec3, Vec3};

/// Resolutions `--voxels` accepts: powers of two, so every mip halves exactly.
pub const RESOLUTIONS: [u32; 5] = [32, 64, 128, 256, 512];

/// Mip levels of a grid of `resolution`³ (a power of two) down to 1³.
pub fn mip_levels(resolution: u32) -> u32 {
    resolution.trailing_zeros() + 1
}

/// The voxel grid: a cube of `resolution`³ voxels from `origin`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub struct VoxelGrid {
    /// The world position of voxel (0, 0, 0)'s lowest corner.
    pub origin: [f32; 3],
    /// A voxel's side, world units.
    pub voxel_size: f32,
    /// Voxels per axis (a power of two).
    pub resolution: u32,
}

impl VoxelGrid {
    /// The cube enclosing `bounds` with a one-voxel margin on every side.
    /// Flat, single-triangle and empty scenes still get a valid cube: the
    /// side never falls below a small fraction of the scene's magnitude.
    pub fn enclosing(bounds: Aabb, resolution: u32) -> Result<VoxelGrid, String> {
        if !RESOLUTIONS.contains(&resolution) {
            return Err(format!("--voxels {resolution}: expected one of {RESOLUTIONS:?}"));
        }
        let (min, max) =
            if bounds.is_empty() { (Vec3::splat(-0.5), Vec3::splat(0.5)) } else { (bounds.min, bounds.max) };
        if !(min.is_finite() && max.is_finite()) {
            return Err("scene bounds are not finite".into());
        }
        let (min, max) = (min.as_dvec3(), max.as_dvec3());
        let centre = (min + max) * 0.5;
        let magnitude = min.abs().max(max.abs()).max_element().max(1e-30);
        let extent = (max - min).max_element().max(magnitude * 1e-4);
        // R − 2 voxels hold the bounds, one voxel of margin on each side.
        let size = extent / (resolution - 2) as f64;
        let origin = centre - DVec3::splat(size * resolution as f64 * 0.5);
        Ok(VoxelGrid { origin: origin.as_vec3().to_array(), voxel_size: size as f32, resolution })
    }

    /// A world point in voxel units from the origin.
    pub fn to_voxel(&self, p: DVec3) -> DVec3 {
        (p - Vec3::from(self.origin).as_dvec3()) / self.voxel_size as f64
    }

    /// Levels of the pyramid, down to one voxel.
    pub fn mip_levels(&self) -> u32 {
        mip_levels(self.resolution)
    }

    /// Voxels in level 0.
    pub fn voxel_count(&self) -> usize {
        (self.resolution as usize).pow(3)
    }

    /// Index of voxel (x, y, z) in `[z][y][x]` order (image and .npy layout).
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        let r = self.resolution as usize;
        (z as usize * r + y as usize) * r + x as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_sit_inside_with_a_voxel_of_margin() {
        let b = Aabb { min: Vec3::new(-1.0, 0.0, 2.0), max: Vec3::new(3.0, 1.0, 2.5) };
        let g = VoxelGrid::enclosing(b, 64).unwrap();
        for p in [b.min, b.max] {
            let v = g.to_voxel(p.as_dvec3());
            assert!(v.min_element() >= 1.0 - 1e-4 && v.max_element() <= 63.0 + 1e-4, "{v}");
        }
        assert!((g.to_voxel(b.max.as_dvec3()).x - 63.0).abs() < 1e-3);
    }

    #[test]
    fn degenerate_scenes_get_a_valid_cube() {
        let flat = Aabb { min: Vec3::new(0.0, 1.0, 0.0), max: Vec3::new(0.0, 1.0, 0.0) };
        let g = VoxelGrid::enclosing(flat, 128).unwrap();
        assert!(g.voxel_size > 0.0 && g.voxel_size.is_finite());
        let e = VoxelGrid::enclosing(Aabb::empty(), 64).unwrap();
        assert!(e.voxel_size > 0.0);
        assert!(VoxelGrid::enclosing(flat, 100).is_err());
        let tiny = Aabb { min: Vec3::splat(1e-3), max: Vec3::splat(2e-3) };
        let huge = Aabb { min: Vec3::splat(-1e4), max: Vec3::splat(1e4) };
        for b in [tiny, huge] {
            let g = VoxelGrid::enclosing(b, 256).unwrap();
            let v = g.to_voxel(b.max.as_dvec3());
            assert!((v.x - 255.0).abs() < 1e-2, "{v}");
        }
    }
}
