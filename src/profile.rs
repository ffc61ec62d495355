//! Timing reports from GPU timestamps: the design.md §6 profile JSON, a
//! Chrome trace (opens in Perfetto) and the console table. Medians over frames.

use crate::gpu::DeviceInfo;
use crate::graph::Culled;
use serde::Serialize;
use serde_json::{json, Value};

#[derive(Clone, Debug)]
pub struct PassTiming {
    pub name: String,
    pub gpu_ms: f64,
}

#[derive(Clone, Debug)]
pub struct FrameTiming {
    pub index: u64,
    pub gpu_total_ms: f64,
    pub cpu_record_ms: f64,
    pub passes: Vec<PassTiming>,
    pub culled: Vec<Culled>,
}

impl FrameTiming {
    /// GPU time of the pass `name`, if it ran in this frame.
    pub fn pass_ms(&self, name: &str) -> Option<f64> {
        self.passes.iter().find(|p| p.name == name).map(|p| p.gpu_ms)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ProfileSettings {
    pub method: String,
    pub sectors: Option<u32>,
    /// Lights extracted and traced, and the `--max-lights` cap (multi only).
    pub lights: Option<u32>,
    pub max_lights: Option<u32>,
    pub cones: Option<u32>,
    pub voxels: Option<u32>,
    pub trace_scale: Option<f32>,
    pub width: u32,
    pub height: u32,
    pub scene: String,
    pub env: String,
    pub triangles: usize,
    pub voxelizer: Option<String>,
    /// `--voxel-mips` and `--cone-density` (tracing methods only).
    pub voxel_mips: Option<String>,
    pub cone_density: Option<f32>,
    pub output_quantity: String,
    pub frames: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PassSummary {
    pub name: String,
    pub frames: usize,
    pub median_ms: f64,
    pub p95_ms: f64,
    pub min_ms: f64,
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

/// Per pass, in the order passes first ran, over the frames that ran it.
pub fn summarize(frames: &[FrameTiming]) -> Vec<PassSummary> {
    let mut names: Vec<String> = Vec::new();
    for f in frames {
        for p in &f.passes {
            if !names.contains(&p.name) {
                names.push(p.name.clone());
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let ms: Vec<f64> =
                frames.iter().flat_map(|f| &f.passes).filter(|p| p.name == name).map(|p| p.gpu_ms).collect();
            PassSummary {
                frames: ms.len(),
                median_ms: median(&ms),
                p95_ms: percentile(&ms, 0.95),
                min_ms: ms.iter().copied().fold(f64::INFINITY, f64::min),
                name,
            }
        })
        .collect()
}

fn culled_json(c: &[Culled]) -> Value {
    Value::Array(c.iter().map(|c| json!({"name": c.name, "reason": c.reason})).collect())
}

pub fn profile_json(device: &DeviceInfo, settings: &ProfileSettings, frames: &[FrameTiming]) -> Value {
    let totals: Vec<f64> = frames.iter().map(|f| f.gpu_total_ms).collect();
    json!({
        "device": {
            "name": device.name,
            "driver": format!("{} {}", device.driver_name, device.driver_info).trim(),
            "api": device.api_version,
            "timestamp_period_ns": device.timestamp_period_ns,
            "type": device.device_type,
        },
        "settings": settings,
        "frames": frames.iter().map(|f| json!({
            "index": f.index,
            "gpu_total_ms": f.gpu_total_ms,
            "cpu_record_ms": f.cpu_record_ms,
            "passes": f.passes.iter().map(|p| json!({"name": p.name, "gpu_ms": p.gpu_ms})).collect::<Vec<_>>(),
            "culled": culled_json(&f.culled),
        })).collect::<Vec<_>>(),
        "summary": {
            "frame_median_ms": median(&totals),
            "passes": summarize(frames).iter().map(|s| json!({
                "name": s.name, "median_ms": s.median_ms, "p95_ms": s.p95_ms, "min_ms": s.min_ms, "frames": s.frames,
            })).collect::<Vec<_>>(),
        },
        "culled": culled_json(frames.last().map(|f| f.culled.as_slice()).unwrap_or(&[])),
    })
}

/// Chrome trace events: one track, frames laid end to end on the GPU time
/// axis (microseconds), each pass a complete ("X") event inside its frame.
pub fn trace_json(frames: &[FrameTiming]) -> Value {
    let mut events = Vec::new();
    let mut t = 0.0f64;
    for f in frames {
        events.push(json!({"name": format!("frame {}", f.index), "cat": "frame", "ph": "X", "ts": t * 1e3, "dur": f.gpu_total_ms * 1e3, "pid": 1, "tid": 1}));
        let mut p_t = t;
        for p in &f.passes {
            events.push(json!({"name": p.name, "cat": "pass", "ph": "X", "ts": p_t * 1e3, "dur": p.gpu_ms * 1e3, "pid": 1, "tid": 2}));
            p_t += p.gpu_ms;
        }
        t += f.gpu_total_ms.max(p_t - t);
    }
    json!({
        "traceEvents": events,
        "displayTimeUnit": "ms",
        "otherData": {"note": "GPU timestamps; frames are placed back to back"},
    })
}

pub fn table(frames: &[FrameTiming]) -> String {
    let mut s = format!("{:<18} {:>7} {:>10} {:>10} {:>10}\n", "pass", "frames", "median ms", "p95 ms", "min ms");
    for p in summarize(frames) {
        s += &format!("{:<18} {:>7} {:>10.3} {:>10.3} {:>10.3}\n", p.name, p.frames, p.median_ms, p.p95_ms, p.min_ms);
    }
    let totals: Vec<f64> = frames.iter().map(|f| f.gpu_total_ms).collect();
    s += &format!(
        "{:<18} {:>7} {:>10.3} {:>10.3} {:>10.3}\n",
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
}
