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
