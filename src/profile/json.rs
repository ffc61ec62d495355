//! The design.md §6 profile JSON (feature `cli`): the settings a run was
//! made with (as its caller records them, `app::run_record`), its
//! provenance, every frame's passes and the summaries.

use super::{measured, median, summarize, summarize_scopes, FrameTiming, PassSummary, PassTiming};
use crate::gpu::DeviceInfo;
use crate::graph::Culled;
use serde_json::{json, Value};

fn culled_json(c: &[Culled]) -> Value {
    Value::Array(c.iter().map(|c| json!({"name": c.name, "reason": c.reason})).collect())
}

fn summary_json(s: &PassSummary) -> Value {
    let mut v = json!({
        "name": s.name, "median_ms": s.median_ms, "p95_ms": s.p95_ms, "min_ms": s.min_ms, "frames": s.frames,
    });
    if s.from_warmup {
        v["from_warmup"] = json!(true);
    }
    v
}

fn pass_json(p: &PassTiming) -> Value {
    let (r0, r1) = p.cpu_record_ns;
    let cpu_record_ms = r1.saturating_sub(r0) as f64 / 1e6;
    let mut v = json!({"name": p.name, "gpu_ms": p.gpu_ms, "start_ms": p.start_ms, "cpu_record_ms": cpu_record_ms});
    if !p.scopes.is_empty() {
        v["scopes"] =
            p.scopes.iter().map(|s| json!({"name": s.name, "gpu_ms": s.gpu_ms, "start_ms": s.start_ms})).collect();
    }
    v
}

/// The design.md §6 profile. `device` is `device_json`.
pub fn profile_json(device: Value, settings: Value, frames: &[FrameTiming]) -> Value {
    let totals: Vec<f64> = measured(frames).iter().map(|f| f.gpu_total_ms).collect();
    json!({
        "provenance": crate::provenance::provenance_json(),
        "device": device,
        "settings": settings,
        "frames": frames.iter().map(|f| json!({
            "index": f.index,
            "warmup": f.warmup,
            "gpu_total_ms": f.gpu_total_ms,
            "cpu_record_ms": f.cpu_record_ms,
            "passes": f.passes.iter().map(pass_json).collect::<Vec<_>>(),
            "culled": culled_json(&f.culled),
        })).collect::<Vec<_>>(),
        "summary": {
            "frames": totals.len(),
            "warmup_frames": frames.len() - totals.len(),
            "frame_median_ms": median(&totals),
            "passes": summarize(frames).iter().map(summary_json).collect::<Vec<_>>(),
            "scopes": summarize_scopes(frames).iter().map(summary_json).collect::<Vec<_>>(),
        },
        "culled": culled_json(frames.last().map(|f| f.culled.as_slice()).unwrap_or(&[])),
    })
}

/// The profile's `device` object.
pub fn device_json(d: &DeviceInfo) -> Value {
    json!({
        "name": d.name,
        "type": d.device_type,
        "vendor_id": format!("0x{:04x}", d.vendor_id),
        "driver": format!("{} {}", d.driver_name, d.driver_info).trim(),
        "driver_name": d.driver_name,
        "driver_info": d.driver_info,
        "driver_version": driver_version(d.vendor_id, d.driver_version),
        "driver_version_raw": d.driver_version,
        "api": d.api_version,
        "timestamp_period_ns": d.timestamp_period_ns,
        "timestamp_valid_bits": d.timestamp_valid_bits,
        "calibrated_timestamps": d.calibrated_timestamps,
    })
}

/// `driverVersion` decoded the way the vendor packs it: NVIDIA uses
/// 10.8.8.6 bits, the others (Mesa, AMD's open driver) Vulkan's version
/// encoding.
fn driver_version(vendor_id: u32, v: u32) -> String {
    const NVIDIA: u32 = 0x10de;
    if vendor_id == NVIDIA {
        format!("{}.{}.{}.{}", v >> 22, (v >> 14) & 0xff, (v >> 6) & 0xff, v & 0x3f)
    } else {
        let (major, minor, patch) = (v >> 22, (v >> 12) & 0x3ff, v & 0xfff);
        format!("{major}.{minor}.{patch}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driver_versions_decode_per_vendor() {
        // NVIDIA 550.54.14 as its driver packs it; Mesa 22.3.6 as Vulkan does.
        let nvidia = (550 << 22) | (54 << 14) | (14 << 6);
        assert_eq!(driver_version(0x10de, nvidia), "550.54.14.0");
        assert_eq!(driver_version(0x10005, (22 << 22) | (3 << 12) | 6), "22.3.6");
    }
}
