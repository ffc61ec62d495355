//! What the viewer's keys cycle through: the method (M), the sector count N
//! (N), the trace scale (T), the debug view (V). Pure: which values are
//! valid for which method and cone count, and the next one.

use crate::occlusion::Method;
use crate::occlusion_core::DebugView;
use crate::passes::gbuffer_downsample::TRACE_SCALES;

pub const METHODS: [Method; 4] = [Method::None, Method::Ao, Method::BentNormal, Method::Multi];

/// The V cycle, `None` being the shaded frame.
pub const VIEWS: [Option<DebugView>; 6] = [
    None,
    Some(DebugView::Ao),
    Some(DebugView::BentNormal),
    Some(DebugView::Lights),
    Some(DebugView::Voxels),
    Some(DebugView::Sector(0)),
];

/// The item after `current` in `all` (the first if `current` is not in it).
fn after<T: PartialEq + Copy>(all: &[T], current: T) -> T {
    match all.iter().position(|v| *v == current) {
        Some(i) => all[(i + 1) % all.len()],
        None => all[0],
    }
}

pub fn next_method(m: Method) -> Method {
    after(&METHODS, m)
}

/// The sector counts `--cones K` allows: the divisors of K up to the
/// shaders' `MAX_SECTORS`.
pub fn sector_counts(cones: usize) -> Vec<usize> {
    (1..=cones.min(crate::shader_constants::MAX_SECTORS as usize)).filter(|n| cones.is_multiple_of(*n)).collect()
}

pub fn next_sectors(n: usize, cones: usize) -> usize {
    let counts = sector_counts(cones);
    if counts.is_empty() {
        return n;
    }
    after(&counts, n)
}

/// Full-resolution pixels per trace pixel: 1, 2, 4 (`--trace-scale` 1, 0.5, 0.25).
pub fn next_trace_factor(f: u32) -> u32 {
    let factors: Vec<u32> = TRACE_SCALES.iter().map(|(_, f)| *f).collect();
    after(&factors, f)
}

/// The `--trace-scale` a factor stands for.
pub fn trace_scale(factor: u32) -> f32 {
    TRACE_SCALES.iter().find(|(_, f)| *f == factor).map(|(s, _)| *s).unwrap_or(1.0 / factor as f32)
}

/// Whether `view` exists under `method` (the checks `dirocc render` makes:
/// lights and sectors are `multi`'s).
pub fn view_valid(view: Option<DebugView>, method: Method) -> bool {
    match view {
        Some(DebugView::Lights) | Some(DebugView::Sector(_)) => method == Method::Multi,
        _ => true,
    }
}

/// The next view of the V cycle that exists under `method`.
pub fn next_view(view: Option<DebugView>, method: Method) -> Option<DebugView> {
    let mut v = view;
    for _ in 0..VIEWS.len() {
        v = after(&VIEWS, v);
        if view_valid(v, method) {
            return v;
        }
    }
    None
}

pub fn view_name(view: Option<DebugView>) -> String {
    view.map(|v| v.to_string()).unwrap_or_else(|| "none".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_cycle_through_all_four() {
        let mut m = Method::None;
        let mut seen = vec![];
        for _ in 0..4 {
            m = next_method(m);
            seen.push(m);
        }
        assert_eq!(seen, [Method::Ao, Method::BentNormal, Method::Multi, Method::None]);
    }

    #[test]
    fn sector_counts_divide_the_cones() {
        assert_eq!(sector_counts(15), [1, 3, 5, 15]);
        assert_eq!(sector_counts(24), [1, 2, 3, 4, 6, 8, 12, 24]);
        assert_eq!(sector_counts(6), [1, 2, 3, 6]);
        assert_eq!(next_sectors(5, 15), 15);
        assert_eq!(next_sectors(15, 15), 1);
        // A count the cones do not allow starts the cycle over.
        assert_eq!(next_sectors(4, 15), 1);
    }

    #[test]
    fn trace_factors_cycle_one_half_quarter() {
        assert_eq!([next_trace_factor(1), next_trace_factor(2), next_trace_factor(4)], [2, 4, 1]);
        assert_eq!([trace_scale(1), trace_scale(2), trace_scale(4)], [1.0, 0.5, 0.25]);
    }

    #[test]
    fn views_skip_what_the_method_lacks() {
        let mut v = None;
        let mut multi = vec![];
        for _ in 0..6 {
            v = next_view(v, Method::Multi);
            multi.push(view_name(v));
        }
        assert_eq!(multi, ["ao", "bent-normal", "lights", "voxels", "sector:0", "none"]);
        let mut v = None;
        let mut ao = vec![];
        for _ in 0..4 {
            v = next_view(v, Method::Ao);
            ao.push(view_name(v));
        }
        assert_eq!(ao, ["ao", "bent-normal", "voxels", "none"]);
        assert!(!view_valid(Some(DebugView::Lights), Method::None));
        // From a view the method lacks, the cycle goes on to the next valid one.
        assert_eq!(next_view(Some(DebugView::Lights), Method::None), Some(DebugView::Voxels));
    }
}
