//! What a profile and a trace claim (design.md §6), checked on a real run
//! (lavapipe, validation on): provenance, warmup frames left out of the
//! summary, voxel_mips' nested level scopes inside their pass, the
//! calibrated trace's GPU spans inside each frame's submit…fence-wait
//! window, and `dirocc profile-diff` on two known profiles. No timing
//! thresholds: only what must hold on any device.

mod common;

use dirocc::app::RenderArgs;
use dirocc::commands::render::render;
use serde_json::Value;

/// One small ao run (voxels and cones, no sector prefilter) with a profile
/// and a trace: 1 warmup frame, then 3 measured.
fn profiled_run() -> (Value, Value) {
    let args = RenderArgs {
        width: 160,
        height: 90,
        core: dirocc::occlusion_core::CoreSettings {
            voxels: 64,
            method: dirocc::occlusion::Method::Ao,
            ..Default::default()
        },
        frames: 3,
        warmup: 1,
        gpu: dirocc::app::DeviceArgs { validate: true, ..Default::default() },
        out: common::temp_path("profiled.png"),
        profile: Some(common::temp_path("profiled.json")),
        trace: Some(common::temp_path("profiled.trace.json")),
        ..RenderArgs::default()
    };
    render(&args).unwrap();
    let read = |p: &std::path::Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    (read(args.profile.as_ref().unwrap()), read(args.trace.as_ref().unwrap()))
}

fn str_of<'a>(v: &'a Value, path: &str) -> &'a str {
    v.pointer(path).and_then(Value::as_str).unwrap_or_else(|| panic!("{path} missing or not a string"))
}

#[test]
fn profile_records_provenance_and_leaves_warmup_frames_out_of_the_summary() {
    let _l = common::lock();
    let (profile, trace) = profiled_run();

    // Provenance: the build, the date, the host.
    assert_eq!(str_of(&profile, "/provenance/crate_version"), env!("CARGO_PKG_VERSION"));
    let commit = str_of(&profile, "/provenance/git_commit");
    assert!(commit == "unknown" || (commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit())), "{commit}");
    assert!(["true", "false", "unknown"].contains(&str_of(&profile, "/provenance/git_dirty")));
    let date = str_of(&profile, "/provenance/date_utc");
    let b = date.as_bytes();
    assert!(date.len() == 20 && b[4] == b'-' && b[10] == b'T' && b[19] == b'Z', "not RFC 3339 UTC: {date}");
    assert!(!str_of(&profile, "/provenance/cpu/model").is_empty());
    assert!(profile.pointer("/provenance/cpu/threads").and_then(Value::as_u64).unwrap() >= 1);
    for key in ["name", "driver_name", "driver_info", "driver_version", "api", "vendor_id"] {
        assert!(!str_of(&profile, &format!("/device/{key}")).is_empty(), "device.{key}");
    }
    assert!(profile["device"]["calibrated_timestamps"].is_boolean());

    // Settings: what changes cost, with the values this run used.
    let s = &profile["settings"];
    assert_eq!((s["cone_step"].as_f64(), s["voxel_filter"].as_str()), (Some(0.5), Some("hardware")));
    let pyramid = dirocc::voxel::VoxelMips::default().name();
    assert_eq!((s["voxels"].as_u64(), s["voxel_mips"].as_str()), (Some(64), Some(pyramid)));
    assert_eq!((s["validation"].as_bool(), s["warmup"].as_u64(), s["frames"].as_u64()), (Some(true), Some(1), Some(3)));
    assert!(s["voxelizer"].is_string() && s["cone_density"].is_number());
    let eye: Vec<f64> = s["camera"]["eye"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    // The eye is an f32 written as f64: within ½ ulp(2.8) = 1.2e-7 of it.
    assert!((eye[0] - 2.8).abs() < 1.2e-7 && (eye[1] - 2.3).abs() < 1.2e-7, "default scene's eye: {eye:?}");
    assert_eq!(s["camera"]["fov_y_deg"].as_f64(), Some(45.0));
    assert_eq!(str_of(s, "/shaders/origin"), "embedded");
    assert_eq!(str_of(s, "/shaders/source_hash"), dirocc::provenance::EMBEDDED_SHADER_HASH);

    // Warmup: listed per frame, left out of the summary.
    let frames = profile["frames"].as_array().unwrap();
    let warm: Vec<bool> = frames.iter().map(|f| f["warmup"].as_bool().unwrap()).collect();
    assert_eq!(warm, [true, false, false, false]);
    assert_eq!(profile["summary"]["frames"].as_u64(), Some(3));
    assert_eq!(profile["summary"]["warmup_frames"].as_u64(), Some(1));
    let summary = |name: &str| -> Value {
        profile["summary"]["passes"].as_array().unwrap().iter().find(|p| p["name"] == name).cloned().unwrap()
    };
    let gbuffer: Vec<f64> = frames[1..]
        .iter()
        .map(|f| {
            f["passes"].as_array().unwrap().iter().find(|p| p["name"] == "gbuffer").unwrap()["gpu_ms"].as_f64().unwrap()
        })
        .collect();
    let mut sorted = gbuffer.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(summary("gbuffer")["frames"].as_u64(), Some(3));
    assert_eq!(summary("gbuffer")["median_ms"].as_f64(), Some(sorted[1]), "median of the measured frames {gbuffer:?}");
    let totals: Vec<f64> = frames[1..].iter().map(|f| f["gpu_total_ms"].as_f64().unwrap()).collect();
    let mut t = totals.clone();
    t.sort_by(f64::total_cmp);
    assert_eq!(profile["summary"]["frame_median_ms"].as_f64(), Some(t[1]));
    // The static scene is voxelized in frame 0 only, a warmup frame: kept, and marked.
    assert_eq!(summary("voxelize")["from_warmup"].as_bool(), Some(true));
    assert!(summary("gbuffer").get("from_warmup").is_none());

    // The trace marks the same frames.
    let warmup_frames = trace["traceEvents"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["cat"] == "frame" && e["args"]["warmup"] == true)
        .count();
    assert_eq!(warmup_frames, 1);
}

#[test]
fn voxel_mips_levels_are_nested_scopes_inside_the_pass() {
    let _l = common::lock();
    let (profile, _) = profiled_run();
    let frame0 = &profile["frames"][0];
    let pass = frame0["passes"].as_array().unwrap().iter().find(|p| p["name"] == "voxel_mips").expect("voxel_mips ran");
    let (start, ms) = (pass["start_ms"].as_f64().unwrap(), pass["gpu_ms"].as_f64().unwrap());
    let scopes = pass["scopes"].as_array().expect("voxel_mips has scopes");
    // 64³, the anisotropic pyramid: levels 0 (64³, from the coverage) to 6
    // (1³), one scope each, in order.
    let names: Vec<&str> = scopes.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["level 0", "level 1", "level 2", "level 3", "level 4", "level 5", "level 6"]);
    // Float rounding of tick differences, not a timing tolerance.
    let eps = 1e-9;
    let mut sum = 0.0;
    let mut previous_end = start;
    for s in scopes {
        let (s_start, s_ms) = (s["start_ms"].as_f64().unwrap(), s["gpu_ms"].as_f64().unwrap());
        assert!(s_ms >= 0.0, "{s}");
        assert!(s_start + eps >= previous_end, "{s} starts before the previous scope ends ({previous_end})");
        previous_end = s_start + s_ms;
        sum += s_ms;
    }
    assert!(previous_end <= start + ms + eps, "the last scope ends after its pass: {previous_end} > {start} + {ms}");
    assert!(sum <= ms + eps, "scopes sum to {sum} > pass {ms}");
    // Summarized under the pass's name.
    let summarized: Vec<&str> =
        profile["summary"]["scopes"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert!(summarized.contains(&"voxel_mips/level 1") && summarized.contains(&"voxel_mips/level 6"), "{summarized:?}");
}

#[test]
fn trace_gpu_spans_are_ordered_and_inside_their_frame_s_submit_to_wait_window() {
    let _l = common::lock();
    let (profile, trace) = profiled_run();
    let calibrated = profile["device"]["calibrated_timestamps"].as_bool().unwrap();
    assert_eq!(trace["otherData"]["calibrated"].as_bool(), Some(calibrated));
    // Lavapipe has VK_EXT_calibrated_timestamps; the aligned fallback would
    // make the window check below trivially true for the first span.
    if profile["device"]["driver_name"] == "llvmpipe" {
        assert!(calibrated, "lavapipe offers VK_EXT_calibrated_timestamps");
    }
    let events = trace["traceEvents"].as_array().unwrap();
    let deviation_us = trace["otherData"]["max_deviation_ns"].as_f64().unwrap() / 1e3;
    // Rounding of f64 microseconds, plus the driver's bound on the calibration.
    let eps = 1e-3 + deviation_us;
    let frame_count = profile["frames"].as_array().unwrap().len() as u64;
    for index in 0..frame_count {
        let of = |cat: &str| -> Vec<&Value> {
            events.iter().filter(|e| e["cat"] == cat && e["args"]["frame"].as_u64() == Some(index)).collect()
        };
        let cpu = of("cpu");
        let find = |prefix: &str| {
            let e = cpu.iter().find(|e| e["name"].as_str().unwrap().starts_with(prefix)).unwrap();
            (e["ts"].as_f64().unwrap(), e["ts"].as_f64().unwrap() + e["dur"].as_f64().unwrap())
        };
        let (record, submit, wait) = (find("record frame"), find("submit"), find("fence wait"));
        assert!(record.1 <= submit.0 + eps && submit.1 <= wait.1 + eps, "frame {index}: CPU spans out of order");
        // Each pass's recording, in order, inside the frame's.
        let mut recorded_until = record.0;
        let pass_records = cpu.iter().filter(|e| e["name"].as_str().unwrap().starts_with("record ")).count() - 1;
        assert!(pass_records >= 5, "frame {index}: {pass_records} pass recording spans");
        for r in cpu.iter().filter(|e| {
            e["name"].as_str().unwrap().starts_with("record ")
                && !e["name"].as_str().unwrap().starts_with("record frame")
        }) {
            let (r0, r1) = (r["ts"].as_f64().unwrap(), r["ts"].as_f64().unwrap() + r["dur"].as_f64().unwrap());
            assert!(
                r0 + eps >= recorded_until && r1 <= record.1 + eps,
                "frame {index}: {} outside its frame's recording",
                r["name"]
            );
            recorded_until = r1;
        }
        let frame = of("frame");
        assert_eq!(frame.len(), 1);
        let (f0, f1) =
            (frame[0]["ts"].as_f64().unwrap(), frame[0]["ts"].as_f64().unwrap() + frame[0]["dur"].as_f64().unwrap());
        assert!(f0 + eps >= submit.0, "frame {index}: GPU starts at {f0} before its submit at {}", submit.0);
        assert!(f1 <= wait.1 + eps, "frame {index}: GPU ends at {f1} after the CPU saw its fence at {}", wait.1);
        let passes = of("pass");
        assert!(passes.len() >= 5, "frame {index}: {} passes", passes.len());
        let mut previous_end = f0;
        for p in passes {
            let (p0, p1) = (p["ts"].as_f64().unwrap(), p["ts"].as_f64().unwrap() + p["dur"].as_f64().unwrap());
            assert!(p0 + eps >= previous_end, "frame {index}: {} starts at {p0}, before {previous_end}", p["name"]);
            assert!(p1 <= f1 + eps, "frame {index}: {} ends after its frame", p["name"]);
            previous_end = p1;
        }
    }
}

/// Two profiles with known medians, as `--profile` writes them.
fn known_profile(method: &str, gbuffer: f64, cone_trace: Option<f64>, level1: f64, frame: f64) -> String {
    let mut passes = vec![serde_json::json!({"name": "gbuffer", "median_ms": gbuffer, "frames": 3})];
    passes.extend(cone_trace.map(|ms| serde_json::json!({"name": "cone_trace", "median_ms": ms, "frames": 3})));
    passes.push(serde_json::json!({"name": "voxel_mips", "median_ms": 2.0 * level1, "frames": 1, "from_warmup": true}));
    serde_json::json!({
        "provenance": {"git_commit": "0123", "date_utc": format!("2026-12-16T00:00:0{}Z", passes.len())},
        "device": {"name": "gpu"},
        "settings": {"method": method, "width": 320},
        "summary": {"frames": 3, "frame_median_ms": frame, "passes": passes,
                    "scopes": [{"name": "voxel_mips/level 1", "median_ms": level1, "frames": 1, "from_warmup": true}]},
    })
    .to_string()
}

#[test]
fn profile_diff_prints_the_ratios_of_two_known_profiles() {
    let a = common::temp_path("diff_a.json");
    let b = common::temp_path("diff_b.json");
    std::fs::write(&a, known_profile("ao", 4.0, Some(100.0), 1.0, 110.0)).unwrap();
    std::fs::write(&b, known_profile("multi", 5.0, None, 0.25, 99.0)).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dirocc"))
        .arg("profile-diff")
        .args([&a, &b])
        .args(["--labels", "ao,multi"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = String::from_utf8(out.stdout).unwrap();
    let row = |name: &str| md.lines().find(|l| l.starts_with(&format!("| {name} |"))).map(str::to_string);
    assert_eq!(row("pass").as_deref(), Some("| pass | ao ms | multi ms | multi / ao |"));
    assert_eq!(row("gbuffer").as_deref(), Some("| gbuffer | 4.000 | 5.000 | 1.250 |"));
    assert_eq!(row("cone_trace").as_deref(), Some("| cone_trace | 100.000 | — | — |"));
    assert_eq!(row("voxel_mips").as_deref(), Some("| voxel_mips | 2.000 (warmup) | 0.500 (warmup) | 0.250 |"));
    assert_eq!(
        row("voxel_mips/level 1").as_deref(),
        Some("| voxel_mips/level 1 | 1.000 (warmup) | 0.250 (warmup) | 0.250 |")
    );
    assert_eq!(row("frame (gpu)").as_deref(), Some("| frame (gpu) | 110.000 | 99.000 | 0.900 |"));
    assert!(md.contains("- `cone_trace`: not in multi"), "{md}");
    assert_eq!(row("settings.method").as_deref(), Some("| settings.method | ao | multi |"));
    // Equal fields and the date are not flagged.
    assert!(
        row("settings.width").is_none() && row("provenance.git_commit").is_none() && !md.contains("date_utc"),
        "{md}"
    );

    // A file that is not a profile is refused, named.
    std::fs::write(&b, "{}").unwrap();
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_dirocc")).arg("profile-diff").args([&a, &b]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("diff_b.json") && err.contains("not a dirocc profile"), "{err}");
}

/// A step scope times its step: the three steps of `empty_distance` run
/// the same number of invocations over the same image, so each must hold
/// a real share of the pass. On lavapipe a begin stamp followed straight
/// by a dispatch used to read the clock after it, leaving every scope but
/// the first near 0 ms (0.5 % of the pass; `TimestampPool::write`). A
/// share, not a time: it holds however fast the device is. Read from the
/// second build of the distances, after a move: llvmpipe compiles a
/// pipeline at its first dispatch, so on a cold shader cache the first
/// build's x and y steps also hold a compile each.
#[test]
fn empty_distance_steps_each_hold_a_share_of_their_pass() {
    use dirocc::renderer::{RenderSettings, Renderer};
    let _l = common::lock();
    let gpu = common::gpu();
    let env = common::env_asset("sky");
    let scene = dirocc::scene::Scene::default_scene();
    let b = scene.bounds();
    let cam = dirocc::camera::Camera::framing(b.min, b.max);
    let s = RenderSettings::new([64, 36], cam, dirocc::passes::resolve::OutputQuantity::Irradiance);
    let core = dirocc::occlusion_core::CoreSettings {
        voxels: 64,
        method: dirocc::occlusion::Method::Multi,
        ..Default::default()
    };
    let mut r = Renderer::new(&gpu, &dirocc::shaders::Shaders::embedded(), &scene, &env, core, s).unwrap();
    assert!(!r.lights().is_empty(), "the sky's sun is traced");
    r.render_frame(false).unwrap();
    let mut pose: Vec<glam::Mat4> = scene.instances.iter().map(|i| i.transform).collect();
    pose[0] = glam::Mat4::from_translation(glam::Vec3::new(0.1, 0.0, 0.1)) * pose[0];
    r.set_instance_transforms(&pose).unwrap();
    r.render_frame(false).unwrap();
    r.wait_all().unwrap();
    common::assert_no_validation_messages(&gpu);
    let builds: Vec<_> =
        r.timings.iter().filter_map(|f| f.passes.iter().find(|p| p.name == "empty_distance")).collect();
    assert_eq!(builds.len(), 2, "the move rebuilds the distances");
    let pass = builds[1];
    let names: Vec<&str> = pass.scopes.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z"]);
    for step in &pass.scopes {
        println!("empty_distance/{}: {:.3} of {:.3} ms", step.name, step.gpu_ms, pass.gpu_ms);
        assert!(step.gpu_ms >= 0.03 * pass.gpu_ms, "step {} holds {} ms of {} ms", step.name, step.gpu_ms, pass.gpu_ms);
    }
}
