//! What a frame's timestamps measured, as the executor reads them back:
//! per pass and per step scope, and the frame's CPU clock. Summaries over
//! frames, the table and the profile JSON are `crate::profile`'s.

use super::Culled;

/// One pass of a completed frame, as its timestamps measured it.
#[derive(Clone, Debug, Default)]
pub struct PassTiming {
    /// The pass's name (`voxelize`, `cone_trace`, ...).
    pub name: String,
    /// GPU time between the timestamps around the pass, ms.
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
    /// The step's name (`level 1`, ...).
    pub name: String,
    /// GPU time between the timestamps around the step, ms.
    pub gpu_ms: f64,
    /// From the frame's first timestamp to the scope's first.
    pub start_ms: f64,
}

/// When a frame ran on the CPU's CLOCK_MONOTONIC (ns), for the trace.
/// Recording is timed by the graph; submit and fence wait by the host
/// that submits (the CLI renderer; None for a host engine's frames).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameClock {
    /// Around the recording of the frame's commands.
    pub record_ns: (u64, u64),
    /// Around the submission (the CLI renderer's).
    pub submit_ns: Option<(u64, u64)>,
    /// Around the fence wait (the CLI renderer's).
    pub wait_ns: Option<(u64, u64)>,
    /// The frame's first GPU timestamp on the CPU clock: calibrated
    /// (VK_EXT_calibrated_timestamps) when `calibrated`, else aligned with
    /// the start of the submit; None when neither is known.
    pub gpu_begin_ns: Option<f64>,
    /// Whether `gpu_begin_ns` comes from a calibration.
    pub calibrated: bool,
    /// The driver's bound on the calibration's error, ns.
    pub max_deviation_ns: u64,
}

/// What a completed frame's timestamps measured.
#[derive(Clone, Debug, Default)]
pub struct FrameTiming {
    /// The frame's index (0 for the core's first recorded frame).
    pub index: u64,
    /// From the frame's first timestamp to its last, ms.
    pub gpu_total_ms: f64,
    /// CPU time spent recording the frame's commands, ms.
    pub cpu_record_ms: f64,
    /// The passes that ran, in recording order.
    pub passes: Vec<PassTiming>,
    /// The passes left out, each with its reason.
    pub culled: Vec<Culled>,
    /// Run before the measurement (`--warmup`): listed, not summarized.
    pub warmup: bool,
    /// When the frame ran on the CPU clock.
    pub clock: FrameClock,
}

impl FrameTiming {
    /// GPU time of the pass `name`, if it ran in this frame.
    pub fn pass_ms(&self, name: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.name == name).map(|p| p.gpu_ms)
    }
}
