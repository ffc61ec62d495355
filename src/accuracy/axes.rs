//! The settings a sweep varies, one at a time around the defaults: each row
//! is the defaults with one setting changed (or none, the `default` row).

use crate::app::RenderArgs;
use crate::occlusion::{Method, VoxelFilter};
use crate::occlusion_core::MapSize;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setting {
    Default,
    Sectors(usize),
    Cones(usize),
    Voxels(u32),
    TraceScale(f32),
    ConeStep(f32),
    GuardStep(f32),
    Density(f32),
    Filter(VoxelFilter),
    SectorMap([u32; 2]),
    MaxLights(usize),
}

impl Setting {
    /// The column name of the setting varied.
    pub fn axis(&self) -> &'static str {
        match self {
            Setting::Default => "default",
            Setting::Sectors(_) => "sectors",
            Setting::Cones(_) => "cones",
            Setting::Voxels(_) => "voxels",
            Setting::TraceScale(_) => "trace_scale",
            Setting::ConeStep(_) => "cone_step",
            Setting::GuardStep(_) => "guard_step",
            Setting::Density(_) => "cone_density",
            Setting::Filter(_) => "voxel_filter",
            Setting::SectorMap(_) => "sector_map",
            Setting::MaxLights(_) => "max_lights",
        }
    }

    pub fn value(&self) -> String {
        match self {
            Setting::Default => String::new(),
            Setting::Sectors(v) | Setting::Cones(v) | Setting::MaxLights(v) => v.to_string(),
            Setting::Voxels(v) => v.to_string(),
            Setting::TraceScale(v) | Setting::ConeStep(v) | Setting::GuardStep(v) | Setting::Density(v) => {
                v.to_string()
            }
            Setting::Filter(f) => format!("{f:?}").to_lowercase(),
            Setting::SectorMap([w, h]) => format!("{w}x{h}"),
        }
    }

    /// Settings of the sector maps and lights mean something for multi only.
    pub fn applies_to(&self, method: Method) -> bool {
        match self {
            Setting::Sectors(_) | Setting::SectorMap(_) | Setting::MaxLights(_) => method == Method::Multi,
            _ => method.traces(),
        }
    }

    /// `base` with this setting applied. For multi, a cone count the sector
    /// count does not divide takes the largest sector count that divides it
    /// and is not above the base's.
    pub fn apply(&self, base: &RenderArgs) -> RenderArgs {
        let mut a = base.clone();
        match *self {
            Setting::Default => {}
            Setting::Sectors(n) => a.core.sectors = n,
            Setting::Cones(k) => {
                a.core.cones = k;
                a.core.sectors = (1..=a.core.sectors.min(k)).rev().find(|n| k % n == 0).unwrap_or(1);
            }
            Setting::Voxels(r) => a.core.voxels = r,
            Setting::TraceScale(s) => a.frame.trace_scale = s,
            Setting::ConeStep(s) => a.frame.cone_step = s,
            Setting::GuardStep(s) => a.frame.guard_step = s,
            Setting::Density(d) => a.frame.cone_density = Some(d),
            Setting::Filter(f) => a.frame.voxel_filter = f,
            Setting::SectorMap(m) => a.core.sector_map = MapSize(m),
            Setting::MaxLights(l) => a.core.max_lights = l,
        }
        a
    }
}

/// The rows for one method: the default, then every listed value that
/// differs from the default (`base`) on each axis that applies.
pub fn rows_for(method: Method, base: &RenderArgs, grid: &[Setting]) -> Vec<Setting> {
    if !method.traces() {
        return vec![Setting::Default];
    }
    let mut rows = vec![Setting::Default];
    for s in grid.iter().filter(|s| s.applies_to(method)) {
        let changed = s.apply(base);
        // Rows that render alike are one row.
        let same = changed.core == base.core
            && changed.frame.trace_scale == base.frame.trace_scale
            && changed.trace_params() == base.trace_params();
        if !same && !rows.contains(s) {
            rows.push(*s);
        }
    }
    rows
}
