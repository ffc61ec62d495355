//! Work done once and reused while what it depends on stays the same: the
//! classic irradiance map and the sector maps (the environment), the voxel
//! grid (the scene). Each entry knows the pass that makes it and the input
//! version it was made for; a frame that schedules the pass marks the entry
//! only once that pass really ran (it may still be culled) and the frame
//! was submitted.

use crate::graph::PassKey;

/// What a cached product depends on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Product {
    /// `env_irradiance`: the classic map of the environment.
    IrradianceMap,
    /// `env_sectors` (with `light_extract` before it): the sector maps.
    SectorMaps,
    /// `voxelize`: level 0 of the voxel pyramid for the scene's current
    /// pose (made whole, or brought up to date in the boxes that moved).
    Voxels,
    /// `voxel_mips`: the levels above 0, for the scene and the voxel
    /// opacity they were built with (the anisotropic pyramid's β).
    VoxelMips,
    /// `voxelize_static`: the layered strategy's voxels of the instances
    /// that never moved.
    StaticVoxels,
    /// `empty_distance` (with `occupied_box`): what the light cones read of
    /// the empty space, for the pyramid as it is.
    EmptySpace,
}

impl Product {
    /// The passes whose run makes the product (level 0 is finished by its
    /// draws, or by a clear where nothing is left to draw, or by the layered
    /// strategy's copy of its static voxels).
    pub(crate) fn made_by(self) -> &'static [PassKey] {
        match self {
            Product::IrradianceMap => &[PassKey::EnvIrradiance],
            Product::SectorMaps => &[PassKey::EnvSectors],
            Product::Voxels => &[PassKey::Voxelize, PassKey::VoxelClear, PassKey::VoxelCompose],
            Product::VoxelMips => &[PassKey::VoxelMips],
            Product::StaticVoxels => &[PassKey::VoxelizeStatic, PassKey::VoxelClearStatic],
            Product::EmptySpace => &[PassKey::EmptyDistance],
        }
    }

    const ALL: [Product; 6] = [
        Product::IrradianceMap,
        Product::SectorMaps,
        Product::Voxels,
        Product::VoxelMips,
        Product::StaticVoxels,
        Product::EmptySpace,
    ];
}

/// (input version, frame) per product, and the inputs' current versions.
#[derive(Clone, Debug, Default)]
pub(crate) struct Made {
    made: [Option<(u64, u64)>; Product::ALL.len()],
    /// Bumped by `set_environment`.
    pub env_version: u64,
    /// Bumped when a move changes what the voxel grid holds.
    pub scene_version: u64,
    /// Bumped when an instance moves for the first time (the layered
    /// strategy's static voxels leave it out from then on).
    pub static_version: u64,
    /// What the mips of the next frame are built with beyond the scene: the
    /// f32 bits of the anisotropic pyramid's voxel depth (0 for the
    /// isotropic pyramid, which has none).
    pub mips_key: u32,
}

impl Made {
    fn version(&self, p: Product) -> u64 {
        match p {
            Product::IrradianceMap | Product::SectorMaps => self.env_version,
            Product::Voxels => self.scene_version,
            Product::VoxelMips | Product::EmptySpace => self.scene_version << 32 | self.mips_key as u64,
            Product::StaticVoxels => self.static_version,
        }
    }

    /// Whether the mips were last built from the voxels as last made, with
    /// the current opacity: then only what changed in level 0 since needs
    /// filtering again.
    pub(crate) fn mips_follow_voxels(&self) -> bool {
        match (self.made[Product::Voxels as usize], self.made[Product::VoxelMips as usize]) {
            (Some((voxels, _)), Some((mips, _))) => mips == voxels << 32 | self.mips_key as u64,
            _ => false,
        }
    }

    /// Whether `p` was ever made (for whatever inputs).
    pub(crate) fn ever(&self, p: Product) -> bool {
        self.made[p as usize].is_some()
    }

    /// The frame that made `p` for the current inputs, if it is fresh.
    pub(crate) fn fresh(&self, p: Product) -> Option<u64> {
        match self.made[p as usize] {
            Some((version, frame)) if version == self.version(p) => Some(frame),
            _ => None,
        }
    }

    /// Marks every product whose pass ran in the submitted frame `index`.
    pub(crate) fn ran(&mut self, passes: &[crate::graph::ExecutedPass], index: u64) {
        for p in Product::ALL {
            if passes.iter().any(|pass| p.made_by().iter().any(|k| k.name() == pass.name)) {
                self.made_in(p, index);
            }
        }
    }

    /// Takes back what frame `index` made (it was discarded): each product
    /// it made is as it was `before` that frame.
    pub(crate) fn take_back(&mut self, index: u64, before: &Made) {
        for (now, was) in self.made.iter_mut().zip(&before.made) {
            if matches!(now, Some((_, frame)) if *frame == index) {
                *now = *was;
            }
        }
    }

    /// Marks `p` made for the current inputs in frame `index` (or, for
    /// products a host loads, before it).
    pub(crate) fn made_in(&mut self, p: Product, index: u64) {
        self.made[p as usize] = Some((self.version(p), index));
    }

    /// What `old` knew of the voxels and the scene's pose (a core taking
    /// over its voxels, `OcclusionCore::adopt_voxels`). Its frame numbers
    /// are the old core's.
    pub(crate) fn adopt_voxels(&mut self, old: &Made) {
        self.scene_version = old.scene_version;
        self.static_version = old.static_version;
        for p in [Product::Voxels, Product::VoxelMips, Product::StaticVoxels] {
            self.made[p as usize] = old.made[p as usize];
        }
    }

    /// Forgets `p` (its image was replaced).
    pub(crate) fn forget(&mut self, p: Product) {
        self.made[p as usize] = None;
    }
}
