//! The Chrome trace (`--trace`; opens in Perfetto or chrome://tracing): each
//! frame's GPU passes, and their nested scopes, at the times their
//! timestamps were taken, on the CPU's clock beside the CPU's recording
//! (of the frame and of each pass), submit and fence-wait spans (a track
//! each for CPU and GPU). GPU stamps
//! are placed through VK_EXT_calibrated_timestamps where the device has it;
//! otherwise each frame's first stamp is aligned with the start of its
//! submit, and `otherData.clock` says so.

use crate::profile::FrameTiming;
use serde_json::{json, Value};

const PID: u32 = 1;
const CPU_TRACK: u32 = 1;
const GPU_TRACK: u32 = 2;

/// Microseconds since `zero` (ns), the trace's unit.
fn us(ns: f64, zero: u64) -> f64 {
    (ns - zero as f64) / 1e3
}

fn span(name: String, cat: &str, tid: u32, ts_us: f64, dur_us: f64, args: Value) -> Value {
    json!({"name": name, "cat": cat, "ph": "X", "ts": ts_us, "dur": dur_us.max(0.0), "pid": PID, "tid": tid, "args": args})
}

fn track_name(tid: u32, name: &str) -> Value {
    json!({"name": "thread_name", "ph": "M", "pid": PID, "tid": tid, "args": {"name": name}})
}

pub fn trace_json(frames: &[FrameTiming]) -> Value {
    let placed: Vec<&FrameTiming> = frames.iter().filter(|f| f.clock.gpu_begin_ns.is_some()).collect();
    let zero = placed.iter().map(|f| f.clock.record_ns.0).min().unwrap_or(0);
    let mut events = vec![
        json!({"name": "process_name", "ph": "M", "pid": PID, "args": {"name": "dirocc"}}),
        track_name(CPU_TRACK, "CPU: record (frame, passes), submit, fence wait"),
        track_name(GPU_TRACK, "GPU: passes (timestamps)"),
    ];
    for f in &placed {
        let label = |what: &str| format!("{what} {}{}", f.index, if f.warmup { " (warmup)" } else { "" });
        let args = json!({"frame": f.index, "warmup": f.warmup});
        let cpu = |name: String, (a, b): (u64, u64)| {
            span(name, "cpu", CPU_TRACK, us(a as f64, zero), (b.saturating_sub(a)) as f64 / 1e3, args.clone())
        };
        events.push(cpu(label("record frame"), f.clock.record_ns));
        for p in &f.passes {
            events.push(cpu(format!("record {}", p.name), p.cpu_record_ns));
        }
        events.extend(f.clock.submit_ns.map(|s| cpu(label("submit frame"), s)));
        events.extend(f.clock.wait_ns.map(|w| cpu(label("fence wait frame"), w)));
        let begin = f.clock.gpu_begin_ns.expect("placed frames have a GPU time");
        events.push(span(label("frame"), "frame", GPU_TRACK, us(begin, zero), f.gpu_total_ms * 1e3, args.clone()));
        for p in &f.passes {
            let at = |start_ms: f64| us(begin + start_ms * 1e6, zero);
            events.push(span(p.name.clone(), "pass", GPU_TRACK, at(p.start_ms), p.gpu_ms * 1e3, args.clone()));
            for s in &p.scopes {
                let name = format!("{}/{}", p.name, s.name);
                events.push(span(name, "scope", GPU_TRACK, at(s.start_ms), s.gpu_ms * 1e3, args.clone()));
            }
        }
    }
    let calibrated = !placed.is_empty() && placed.iter().all(|f| f.clock.calibrated);
    let clock = if calibrated {
        "calibrated: GPU timestamps related to CLOCK_MONOTONIC by VK_EXT_calibrated_timestamps after each frame"
    } else {
        "aligned: VK_EXT_calibrated_timestamps is not available, so each frame's first GPU timestamp is placed \
         at the start of its submit (GPU spans are exact relative to each other within a frame, not to the CPU)"
    };
    json!({
        "traceEvents": events,
        "displayTimeUnit": "ms",
        "otherData": {
            "clock": clock,
            "calibrated": calibrated,
            "max_deviation_ns": placed.iter().map(|f| f.clock.max_deviation_ns).max().unwrap_or(0),
            "time_zero": "the first frame's recording start (CLOCK_MONOTONIC)",
            "frames_left_out": frames.len() - placed.len(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::{FrameClock, PassTiming, ScopeTiming};

    fn frame(calibrated: bool) -> FrameTiming {
        let scope = ScopeTiming { name: "level 1".into(), gpu_ms: 0.5, start_ms: 2.25 };
        let pass = |name: &str, start_ms, gpu_ms, scopes| PassTiming {
            name: name.into(),
            gpu_ms,
            start_ms,
            cpu_record_ns: (1_100_000, 1_200_000),
            scopes,
        };
        FrameTiming {
            index: 7,
            gpu_total_ms: 4.0,
            passes: vec![pass("gbuffer", 0.0, 2.0, vec![]), pass("voxel_mips", 2.0, 2.0, vec![scope])],
            clock: FrameClock {
                record_ns: (1_000_000, 2_000_000),
                submit_ns: Some((2_000_000, 2_100_000)),
                wait_ns: Some((2_100_000, 9_000_000)),
                gpu_begin_ns: Some(3_000_000.0),
                calibrated,
                max_deviation_ns: 5,
            },
            ..Default::default()
        }
    }

    fn event<'a>(trace: &'a Value, name: &str) -> &'a Value {
        trace["traceEvents"].as_array().unwrap().iter().find(|e| e["name"] == name).unwrap()
    }

    #[test]
    fn spans_sit_at_the_frame_s_gpu_time_on_the_cpu_clock() {
        let trace = trace_json(&[frame(true)]);
        // Microseconds since the first recording began (1 ms).
        assert_eq!(event(&trace, "frame 7")["ts"], 2000.0);
        assert_eq!(event(&trace, "voxel_mips")["ts"], 4000.0);
        assert_eq!(event(&trace, "voxel_mips/level 1")["ts"], 4250.0);
        assert_eq!(event(&trace, "voxel_mips/level 1")["dur"], 500.0);
        assert_eq!(event(&trace, "record frame 7")["ts"], 0.0);
        assert_eq!(event(&trace, "fence wait frame 7")["dur"], 6900.0);
        assert_eq!(event(&trace, "gbuffer")["tid"], GPU_TRACK);
        assert_eq!(event(&trace, "record gbuffer")["tid"], CPU_TRACK);
        assert_eq!(trace["otherData"]["calibrated"], true);
        assert_eq!(trace["otherData"]["max_deviation_ns"], 5);
    }

    #[test]
    fn without_calibration_the_trace_says_how_it_was_placed() {
        let trace = trace_json(&[frame(false)]);
        assert_eq!(trace["otherData"]["calibrated"], false);
        assert!(trace["otherData"]["clock"].as_str().unwrap().starts_with("aligned"));
        let mut host_frame = frame(true);
        host_frame.clock.gpu_begin_ns = None;
        let trace = trace_json(&[frame(true), host_frame]);
        assert_eq!(trace["otherData"]["frames_left_out"], 1);
    }
}
