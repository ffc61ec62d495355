//! Typed keys for what the frame graph names: every pass dirocc declares,
//! and the resources whose state is carried from frame to frame by name.
//! Each name is stated once, here; code names passes and carried
//! resources by these keys, so a rename is a compile error instead of a
//! cache that quietly never hits. The strings (`name()`) are what profiles,
//! traces, `dirocc graph` and tests see.

macro_rules! keys {
    (
        $(#[$meta:meta])*
        pub enum $key:ident {
            $($(#[$vmeta:meta])* $variant:ident = $name:literal,)*
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum $key {
            $($(#[$vmeta])* $variant,)*
        }

        impl $key {
            /// Every key, in declaration order.
            pub const ALL: &'static [$key] = &[$($key::$variant,)*];

            /// The name profiles, traces and the graph's output show.
            pub const fn name(self) -> &'static str {
                match self {
                    $($key::$variant => $name,)*
                }
            }

            /// The key named `name`, if any.
            pub fn from_name(name: &str) -> Option<$key> {
                Self::ALL.iter().copied().find(|k| k.name() == name)
            }
        }

        impl std::fmt::Display for $key {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

keys! {
    /// A pass of dirocc's frame graphs.
    pub enum PassKey {
        InstancesUpdate = "instances_update",
        VoxelClear = "voxel_clear",
        Voxelize = "voxelize",
        VoxelClearStatic = "voxel_clear_static",
        VoxelizeStatic = "voxelize_static",
        VoxelCompose = "voxel_compose",
        VoxelMips = "voxel_mips",
        Gbuffer = "gbuffer",
        GbufferDownsample = "gbuffer_downsample",
        PositionFromDepth = "position_from_depth",
        EnvIrradiance = "env_irradiance",
        LightExtract = "light_extract",
        EnvSectors = "env_sectors",
        OccupiedBox = "occupied_box",
        EmptyDistance = "empty_distance",
        ConeTrace = "cone_trace",
        Upsample = "upsample",
        Resolve = "resolve",
        /// A GGX lobe's visibility per pixel for a host (`FrameInputs::specular`).
        SpecularOcclusion = "specular_occlusion",
        VoxelDebug = "voxel_debug",
        Tonemap = "tonemap",
        Readback = "readback",
        PresentBlit = "present_blit",
        PresentReadback = "present_readback",
        /// Copies the visibility tiles into a host's image (`FrameInputs::visibility`).
        VisibilityExport = "visibility_export",
        /// Copies AO and the bent normal into a host's image (`FrameInputs::ao_bent`).
        AoBentExport = "ao_bent_export",
        /// Hands images back to a host engine (`FrameGraph::hand_back`).
        HandBack = "hand_back",
    }
}

keys! {
    /// A resource imported under a fixed name whose state a frame carries to
    /// the next (`ResourceStates`). Resources named after their buffer or
    /// image (prefilter tables, readback copies) keep those names.
    pub enum ResourceKey {
        /// The scene's instance table.
        Instances = "instances",
        /// Level 0 and the mips of the voxel pyramid.
        Voxels = "voxels",
        /// The anisotropic pyramid's directional levels.
        VoxelDirectional = "voxel_directional",
        /// The voxelizer's per-axis face coverage of level 0.
        VoxelCoverage = "voxel_coverage",
        /// The layered strategy's voxels of the instances that never moved.
        VoxelsStatic = "voxels_static",
        /// The layered strategy's coverage of the instances that never moved.
        VoxelCoverageStatic = "voxel_coverage_static",
        /// The classic irradiance map.
        IrradianceMap = "irradiance_map",
        /// The N stacked sector maps.
        SectorMaps = "sector_maps",
        /// A host's buffer the presented image is copied into.
        PresentReadback = "present readback",
    }
}

#[cfg(test)]
mod tests {
    use super::{PassKey, ResourceKey};
    use std::collections::HashSet;

    #[test]
    fn key_names_are_unique_and_round_trip() {
        let passes: HashSet<&str> = PassKey::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(passes.len(), PassKey::ALL.len());
        let resources: HashSet<&str> = ResourceKey::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(resources.len(), ResourceKey::ALL.len());
        for &k in PassKey::ALL {
            assert_eq!(PassKey::from_name(k.name()), Some(k));
        }
        for &k in ResourceKey::ALL {
            assert_eq!(ResourceKey::from_name(k.name()), Some(k));
        }
        assert_eq!(PassKey::ConeTrace.to_string(), "cone_trace");
        assert_eq!(PassKey::from_name("release voxels"), None);
    }
}
