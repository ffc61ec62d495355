//! The viewer's GPU times: the frames' `FrameTiming`s over a moving window,
//! summarized by the profile code (`profile::summarize`, `profile::table`)
//! as medians: short in the window title, every pass on stdout.

use crate::profile::{median, summarize, table, FrameTiming};

/// Frames the medians are taken over.
pub const WINDOW: usize = 30;

#[derive(Default)]
pub struct Timings {
    /// The last `WINDOW` completed frames, oldest first.
    frames: Vec<FrameTiming>,
}

impl Timings {
    /// Adds completed frames, keeping the last `WINDOW`.
    pub fn push(&mut self, frames: impl IntoIterator<Item = FrameTiming>) {
        self.frames.extend(frames);
        let excess = self.frames.len().saturating_sub(WINDOW);
        self.frames.drain(..excess);
    }

    /// Forgets the window (the settings changed).
    pub fn clear(&mut self) {
        self.frames.clear();
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// "12.3 ms: cone_trace 8.10, resolve 1.20, gbuffer 0.90": the median
    /// frame and the three passes with the largest medians among those the
    /// latest frame ran (a one-off pass, like the first frame's voxelize,
    /// leaves the title once it stops running).
    pub fn short(&self) -> String {
        let Some(last) = self.frames.last() else { return "no frame timed yet".into() };
        let totals: Vec<f64> = self.frames.iter().map(|f| f.gpu_total_ms).collect();
        let mut passes: Vec<_> =
            summarize(&self.frames).into_iter().filter(|p| last.pass_ms(&p.name).is_some()).collect();
        passes.sort_by(|a, b| b.median_ms.total_cmp(&a.median_ms));
        let top: Vec<String> = passes.iter().take(3).map(|p| format!("{} {:.2}", p.name, p.median_ms)).collect();
        format!("{:.1} ms: {}", median(&totals), top.join(", "))
    }

    /// Every pass's median, p95 and minimum over the window (the table
    /// `dirocc render` prints).
    pub fn report(&self) -> String {
        format!("GPU ms over the last {} frame(s):\n{}", self.frames.len(), table(&self.frames))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::PassTiming;

    fn frame(index: u64, passes: &[(&str, f64)]) -> FrameTiming {
        FrameTiming {
            index,
            gpu_total_ms: passes.iter().map(|p| p.1).sum(),
            passes: passes
                .iter()
                .map(|(n, ms)| PassTiming { name: n.to_string(), gpu_ms: *ms, ..Default::default() })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn the_title_has_the_median_frame_and_the_three_biggest_current_passes() {
        let mut t = Timings::default();
        assert_eq!(t.short(), "no frame timed yet");
        t.push([frame(
            0,
            &[("voxelize", 500.0), ("gbuffer", 1.0), ("cone_trace", 9.0), ("resolve", 2.0), ("tonemap", 0.5)],
        )]);
        for i in 1..5 {
            t.push([frame(i, &[("gbuffer", 1.0), ("cone_trace", 8.0 + i as f64), ("resolve", 2.0), ("tonemap", 0.5)])]);
        }
        // cone_trace 9, 9, 10, 11, 12 → 10; totals 512.5, 12.5, 13.5, 14.5, 15.5 → 14.5.
        assert_eq!(t.short(), "14.5 ms: cone_trace 10.00, resolve 2.00, gbuffer 1.00");
        let report = t.report();
        assert!(report.starts_with("GPU ms over the last 5 frame(s):"), "{report}");
        for pass in ["voxelize", "gbuffer", "cone_trace", "resolve", "tonemap", "frame (gpu)"] {
            assert!(report.contains(pass), "{pass} missing from\n{report}");
        }
    }

    #[test]
    fn the_window_keeps_the_last_frames_only() {
        let mut t = Timings::default();
        t.push((0..100).map(|i| frame(i, &[("gbuffer", i as f64)])));
        assert_eq!(t.frames.len(), WINDOW);
        assert_eq!(t.frames.first().map(|f| f.index), Some(100 - WINDOW as u64));
        // Median of 70..=99.
        assert_eq!(t.short(), "84.5 ms: gbuffer 84.50");
    }
}
