//! Timing reports from GPU timestamps: what a frame's stamps measured, the
//! summaries over frames and the console table; with the feature `cli`,
//! the design.md §6 profile JSON (`json`; the Chrome trace is
//! `crate::app::trace`). Medians over the measured frames; `--warmup` frames are
//! listed but not summarized.

pub use crate::graph::timing::{FrameClock, FrameTiming, PassTiming, ScopeTiming};

#[cfg(feature = "cli")]
mod json;
#[cfg(feature = "cli")]
pub use json::{device_json, profile_json};

#[derive(Clone, Debug, PartialEq)]
pub struct PassSummary {
    pub name: String,
    pub frames: usize,
    pub median_ms: f64,
    pub p95_ms: f64,
    pub min_ms: f64,
    /// Ran in warmup frames only (a one-off pass in a run whose first frame
    /// is warmup): summarized over those, so it is not lost.
    pub from_warmup: bool,
}

/// Nearest-rank percentile of an unsorted sample (`q` in [0, 1]).
pub fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

/// Median (mean of the middle two for even counts).
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The frames a summary is taken over: all but the warmup ones.
pub fn measured(frames: &[FrameTiming]) -> Vec<&FrameTiming> {
    frames.iter().filter(|f| !f.warmup).collect()
}

/// Per pass, in the order passes first ran, over the measured frames that
/// ran it (over the warmup frames for a pass no measured frame ran).
pub fn summarize(frames: &[FrameTiming]) -> Vec<PassSummary> {
    summarize_by(frames, |f| f.passes.iter().map(|p| (p.name.clone(), p.gpu_ms)).collect())
}

/// Per nested scope, named `pass/scope`, as [`summarize`] does for passes.
pub fn summarize_scopes(frames: &[FrameTiming]) -> Vec<PassSummary> {
    summarize_by(frames, |f| {
        f.passes.iter().flat_map(|p| p.scopes.iter().map(|s| (format!("{}/{}", p.name, s.name), s.gpu_ms))).collect()
    })
}

fn summarize_by(frames: &[FrameTiming], samples: impl Fn(&FrameTiming) -> Vec<(String, f64)>) -> Vec<PassSummary> {
    let per_frame: Vec<(bool, Vec<(String, f64)>)> = frames.iter().map(|f| (f.warmup, samples(f))).collect();
    let mut names: Vec<String> = Vec::new();
    for (name, _) in per_frame.iter().flat_map(|(_, s)| s) {
        if !names.contains(name) {
            names.push(name.clone());
        }
    }
    names
        .into_iter()
        .map(|name| {
            let of = |warmup: bool| -> Vec<f64> {
                per_frame
                    .iter()
                    .filter(|(w, _)| *w == warmup)
                    .flat_map(|(_, s)| s)
                    .filter(|(n, _)| *n == name)
                    .map(|(_, ms)| *ms)
                    .collect()
            };
            let mut ms = of(false);
            let from_warmup = ms.is_empty();
            if from_warmup {
                ms = of(true);
            }
            PassSummary {
                frames: ms.len(),
                median_ms: median(&ms),
                p95_ms: percentile(&ms, 0.95),
                min_ms: ms.iter().copied().fold(f64::INFINITY, f64::min),
                from_warmup,
                name,
            }
        })
        .collect()
}

/// The console table: passes, their nested scopes indented below them, and
/// the frame, over the measured frames.
pub fn table(frames: &[FrameTiming]) -> String {
    let row = |name: &str, p: &PassSummary| {
        let mark = if p.from_warmup { " (warmup)" } else { "" };
        format!("{:<22} {:>7} {:>10.3} {:>10.3} {:>10.3}{mark}\n", name, p.frames, p.median_ms, p.p95_ms, p.min_ms)
    };
    let mut s = format!("{:<22} {:>7} {:>10} {:>10} {:>10}\n", "pass", "frames", "median ms", "p95 ms", "min ms");
    let scopes = summarize_scopes(frames);
    for p in summarize(frames) {
        s += &row(&p.name, &p);
        for sc in scopes.iter().filter(|sc| sc.name.strip_prefix(&p.name).is_some_and(|r| r.starts_with('/'))) {
            s += &row(&format!("  {}", &sc.name[p.name.len() + 1..]), sc);
        }
    }
    let totals: Vec<f64> = measured(frames).iter().map(|f| f.gpu_total_ms).collect();
    s += &format!(
        "{:<22} {:>7} {:>10.3} {:>10.3} {:>10.3}\n",
        "frame (gpu)",
        totals.len(),
        median(&totals),
        percentile(&totals, 0.95),
        totals.iter().copied().fold(f64::INFINITY, f64::min)
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_percentile() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.95), 19.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    fn frame(index: u64, warmup: bool, passes: &[(&str, f64)]) -> FrameTiming {
        let passes = passes.iter().map(|(n, ms)| PassTiming { name: n.to_string(), gpu_ms: *ms, ..Default::default() });
        FrameTiming { index, warmup, passes: passes.collect(), ..Default::default() }
    }

    #[test]
    fn warmup_frames_are_left_out_of_the_summary_unless_a_pass_ran_only_there() {
        let frames = [
            frame(0, true, &[("voxelize", 50.0), ("gbuffer", 100.0)]),
            frame(1, false, &[("gbuffer", 2.0)]),
            frame(2, false, &[("gbuffer", 4.0)]),
        ];
        let s = summarize(&frames);
        assert_eq!((s[0].name.as_str(), s[0].frames, s[0].median_ms, s[0].from_warmup), ("voxelize", 1, 50.0, true));
        assert_eq!((s[1].name.as_str(), s[1].frames, s[1].median_ms, s[1].from_warmup), ("gbuffer", 2, 3.0, false));
    }
}
