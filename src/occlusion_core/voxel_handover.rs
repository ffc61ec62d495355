//! A core made for new settings takes over an old core's voxels when the
//! settings they depend on did not change (the viewer's method and N
//! keys): the scene as it now stands, the voxel pyramid made for it and
//! what is known of both, so the new core's first frame does not voxelize.

use super::{OcclusionCore, Product};
use crate::graph::ResourceKey;

/// The resources a frame graph tracks across frames for the voxels and
/// the scene's instance table.
const CARRIED: [ResourceKey; 6] = [
    ResourceKey::Voxels,
    ResourceKey::VoxelCoverage,
    ResourceKey::VoxelDirectional,
    ResourceKey::VoxelsStatic,
    ResourceKey::VoxelCoverageStatic,
    ResourceKey::Instances,
];

impl OcclusionCore {
    /// Takes `old`'s scene and voxels if both cores have voxels on the same
    /// grid, built the same way (`voxels`, `voxelizer`, `voxel_mips`,
    /// `revoxelize`, `voxel_bounds`) and `old`'s are up to date; then this
    /// core's first frame leaves `voxelize` and `voxel_mips` out. No frame
    /// of either core may be in flight. Returns whether it took them; `old`
    /// is left with this core's fresh ones and must be dropped.
    pub fn adopt_voxels(&mut self, old: &mut OcclusionCore) -> bool {
        let (a, b) = (&self.settings, &old.settings);
        let same_build = (a.voxels, a.voxelizer, a.voxel_mips, a.revoxelize, a.voxel_bounds)
            == (b.voxels, b.voxelizer, b.voxel_mips, b.revoxelize, b.voxel_bounds);
        let up_to_date = old.made.fresh(Product::Voxels).is_some();
        let (Some(mine), Some(theirs)) = (&mut self.geometry.voxels, &mut old.geometry.voxels) else { return false };
        if !same_build || !up_to_date || mine.grid != theirs.grid {
            return false;
        }
        std::mem::swap(&mut mine.image, &mut theirs.image);
        std::mem::swap(&mut mine.coverage, &mut theirs.coverage);
        std::mem::swap(&mut mine.directional, &mut theirs.directional);
        std::mem::swap(&mut mine.static_layer, &mut theirs.static_layer);
        std::mem::swap(&mut self.geometry.scene, &mut old.geometry.scene);
        std::mem::swap(&mut self.geometry.voxel_dirty, &mut old.geometry.voxel_dirty);
        std::mem::swap(&mut self.geometry.moved_once, &mut old.geometry.moved_once);
        for key in CARRIED {
            self.slots.states.take_over(&old.slots.states, key);
        }
        self.made.adopt_voxels(&old.made);
        true
    }
}
