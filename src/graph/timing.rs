//! What a frame's timestamps measured, as the executor reads them back:
//! per pass and per step scope, and the frame's CPU clock. Summaries over
//! frames, the table and the profile JSON are `crate::profile`'s.

use super::Culled;

#[derive(Clone, Debug, Default)]
pub struct PassTiming {
    pub name: String,
    pub gpu_ms: f64,
    /// From the frame's first timestamp to this pass's first.
    pub start_ms: f64,
    /// CLOCK_MONOTONIC (ns) around the recording of the pass's commands.
    pub cpu_record_ns: (u64, u64),
    /// Named steps timed on their own, inside the pass (each mip level of
    /// `voxel_mips`), in recording order.
    pub scopes: Vec<ScopeTiming>,
}

/// A step of a pass with its own timestamp pair (`PassBuilder::scope`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScopeTiming {
    pub name: String,
    pub gpu_ms: f64,
    /// From the frame's first timestamp to the scope's first.
    pub start_ms: f64,
}

/// When a frame ran on the CPU's CLOCK_MONOTONIC (ns), for the trace.
/// Recording is timed by the graph; submit and fence wait by the host
/// that submits (the CLI renderer; None for a host engine's frames).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameClock {
    pub record_ns: (u64, u64),
    pub submit_ns: Option<(u64, u64)>,
    pub wait_ns: Option<(u64, u64)>,
    /// The frame's first GPU timestamp on the CPU clock: calibrated
    /// (VK_EXT_calibrated_timestamps) when `calibrated`, else aligned with
    /// the start of the submit; None when neither is known.
    pub gpu_begin_ns: Option<f64>,
    pub calibrated: bool,
    /// The driver's bound on the calibration's error, ns.
    pub max_deviation_ns: u64,
}

#[derive(Clone, Debug, Default)]
pub struct FrameTiming {
    pub index: u64,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub passes: Vec<PassTiming>,
    pub culled: Vec<Culled>,
    /// Run before the measurement (`--warmup`): listed, not summarized.
    pub warmup: bool,
    pub clock: FrameClock,
}

impl FrameTiming {
    /// GPU time of the pass `name`, if it ran in this frame.
    pub fn pass_ms(&self, name: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.name == name).map(|p| p.gpu_ms)
    }
}
