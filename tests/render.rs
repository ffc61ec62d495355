//! End-to-end frames on the GPU (lavapipe in CI), validation on.

mod common;

use dirocc::app::RenderArgs;
use dirocc::camera::Camera;
use dirocc::commands::render::render;
use dirocc::env::EnvMap;
use dirocc::passes::resolve::OutputQuantity;
use dirocc::renderer::{RenderSettings, Renderer};
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use glam::Vec3;

fn small_args(out: &str) -> RenderArgs {
    // The plumbing tests run without occlusion; tests/occlusion.rs covers it.
    RenderArgs {
        width: 160,
        height: 90,
        out: common::temp_path(out),
        gpu: dirocc::app::DeviceArgs { validate: true, ..Default::default() },
        core: dirocc::occlusion_core::CoreSettings { method: dirocc::occlusion::Method::None, ..Default::default() },
        ..RenderArgs::default()
    }
}

#[test]
fn default_scene_renders_cleanly() {
    let _l = common::lock();
    let mut args = small_args("default.png");
    // The default method (multi) on the default scene and sun sky, smaller grid.
    args.core.method = dirocc::occlusion::Method::default();
    args.core.voxels = 64;
    let mut r = render(&args).expect("default render");
    let names: Vec<&str> = r.timings[0].passes.iter().map(|p| p.name.as_str()).collect();
    for pass in ["env_sectors", "voxelize", "voxel_mips", "gbuffer_downsample", "cone_trace", "upsample", "resolve"] {
        assert!(names.contains(&pass), "{pass} missing: {names:?}");
    }
    assert!(!r.lights().is_empty(), "the sky's sun is extracted: {}", r.light_reason());
    common::assert_no_validation_messages(&r.gpu);
    let img = r.read_images().unwrap();
    common::assert_all_finite(&img.hdr);
    let geometry = img.hdr.iter().filter(|p| p[3] == 1.0).count();
    assert!(
        geometry > img.hdr.len() / 10 && geometry < img.hdr.len(),
        "geometry covers {geometry} of {} pixels",
        img.hdr.len()
    );
    // Not a flat image: the display has real variation.
    let lum: Vec<f64> = img.display.chunks(4).map(|p| p[0] as f64 + p[1] as f64 + p[2] as f64).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    // Measured 166 (the three channels' codes summed); half that. What the
    // pixels hold is checked below against the tonemap of the HDR image.
    assert!(var.sqrt() > 83.0, "display is nearly flat (std {})", var.sqrt());
    // The PNG written: decoded, it holds the frame's display image, and that
    // is the tonemap of the frame's HDR image.
    let (size, png) = read_png(&args.out);
    assert_eq!(size, [160, 90], "{}", args.out.display());
    let first = png.iter().zip(&img.display).position(|(a, b)| a != b);
    assert!(png.len() == img.display.len() && first.is_none(), "PNG vs display image: byte {first:?} differs");
    let worst = tonemap_error(&img.hdr, &png, args.exposure);
    println!("PNG vs the CPU tonemap of the HDR frame: worst {worst} LSB");
    // tonemap.comp in f32, rounded to unorm8, vs the same curve in f64:
    // one step where a value lies near a rounding boundary (measured 1).
    assert!(worst <= 1, "PNG vs the tonemap of the HDR frame: {worst} LSB");
}

/// A PNG's size and RGBA8 pixels (it must be RGBA8, as `write_png` writes).
fn read_png(path: &std::path::Path) -> ([u32; 2], Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgba, png::BitDepth::Eight), "{}", path.display());
    buf.truncate(info.buffer_size());
    ([info.width, info.height], buf)
}

/// The largest difference, in 8-bit steps, between `display` and
/// tonemap.comp's curve (exposure, Narkowicz's ACES fit, sRGB encode,
/// alpha 1) applied to `hdr` on the CPU in f64.
fn tonemap_error(hdr: &[[f32; 4]], display: &[u8], exposure: f32) -> u8 {
    let curve = |c: f32| {
        let x = (c as f64 * exposure as f64).max(0.0);
        let x = ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
        let v = if x < 0.0031308 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 };
        (v * 255.0).round() as u8
    };
    assert_eq!(display.len(), hdr.len() * 4);
    hdr.iter()
        .zip(display.chunks(4))
        .flat_map(|(p, d)| [curve(p[0]), curve(p[1]), curve(p[2]), 255].into_iter().zip(d.iter().copied()))
        .map(|(want, got)| want.abs_diff(got))
        .max()
        .unwrap_or(0)
}

/// An EXR's size and RGBA f32 pixels, row-major.
fn read_exr(path: &std::path::Path) -> ([usize; 2], Vec<[f32; 4]>) {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 4]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), pos, (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b, a]
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let size = img.layer_data.size;
    ([size.width(), size.height()], img.layer_data.channel_data.pixels.1)
}

fn furnace(level: f32) {
    let gpu = common::gpu();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(256, 128, [level; 3]);
    let b = scene.bounds();
    let camera = Camera::framing(b.min, b.max);
    let settings = RenderSettings::new([160, 90], camera, OutputQuantity::Irradiance);
    // The irradiance map alone (the occluded furnace is in tests/occlusion.rs).
    let core = dirocc::occlusion_core::CoreSettings { method: dirocc::occlusion::Method::None, ..Default::default() };
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, core, settings).unwrap();
    r.render_frame(true).unwrap();
    let img = r.read_images().unwrap();
    common::assert_all_finite(&img.hdr);
    let mut worst = 0.0f64;
    let mut count = 0;
    for p in img.hdr.iter().filter(|p| p[3] == 1.0) {
        count += 1;
        for c in &p[..3] {
            worst = worst.max((*c as f64 - level as f64).abs() / level as f64);
        }
    }
    assert!(count > 1000, "only {count} geometry pixels");
    // Measured 7.6e-5 (L = 1 and 1e4: relative, so the level does not
    // matter); 3× for another driver's f32 summation order.
    assert!(worst <= 3.0 * 7.6e-5, "furnace L={level}: worst relative error {worst:e}");
    println!("furnace L={level}: {count} geometry pixels, worst relative error {worst:.2e}");
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn white_furnace_unit() {
    let _l = common::lock();
    furnace(1.0);
}

#[test]
fn white_furnace_bright() {
    let _l = common::lock();
    furnace(1e4);
}

#[test]
fn timestamps_are_sane_and_prefilter_runs_once() {
    let _l = common::lock();
    let mut args = small_args("timed.exr");
    args.frames = 4;
    args.profile = Some(common::temp_path("profile.json"));
    args.trace = Some(common::temp_path("trace.json"));
    let mut r = render(&args).unwrap();
    assert_eq!(r.timings.len(), 4);
    for (i, f) in r.timings.iter().enumerate() {
        assert_eq!(f.index, i as u64);
        let largest = f.passes.iter().map(|p| p.gpu_ms).fold(0.0, f64::max);
        for p in &f.passes {
            assert!(p.gpu_ms.is_finite() && p.gpu_ms >= 0.0, "frame {i} pass {}: {}", p.name, p.gpu_ms);
        }
        assert!(f.gpu_total_ms >= largest, "frame {i}: total {} < largest pass {largest}", f.gpu_total_ms);
        let names: Vec<&str> = f.passes.iter().map(|p| p.name.as_str()).collect();
        if i == 0 {
            assert!(names.contains(&"env_irradiance"), "{names:?}");
        } else {
            assert!(!names.contains(&"env_irradiance"), "{names:?}");
            assert!(f.culled.iter().any(|c| c.name == "env_irradiance" && c.reason.contains("unchanged")));
        }
        for required in ["gbuffer", "resolve", "tonemap"] {
            assert!(names.contains(&required), "frame {i}: {names:?}");
        }
    }
    let profile: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(args.profile.unwrap()).unwrap()).unwrap();
    assert_eq!(profile["frames"].as_array().unwrap().len(), 4);
    assert!(profile["summary"]["frame_median_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(profile["culled"][0]["name"], "env_irradiance");
    for key in ["name", "driver", "api", "timestamp_period_ns"] {
        assert!(!profile["device"][key].is_null(), "device.{key}");
    }
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(args.trace.unwrap()).unwrap()).unwrap();
    assert!(trace["traceEvents"].as_array().unwrap().len() >= 4 * 4);
    // EXR output: linear, alpha marks geometry; the last frame's HDR image,
    // bit for bit (f32 channels), every value finite and non-negative.
    let (size, exr) = read_exr(&args.out);
    assert_eq!(size, [160, 90]);
    common::assert_all_finite(&exr);
    assert!(exr.iter().all(|p| p[..3].iter().all(|c| *c >= 0.0) && (p[3] == 0.0 || p[3] == 1.0)), "RGB ≥ 0, A 0 or 1");
    let geometry = exr.iter().filter(|p| p[3] == 1.0).count();
    assert!(geometry > exr.len() / 10 && geometry < exr.len(), "geometry covers {geometry} of {} pixels", exr.len());
    let hdr = r.read_images().unwrap().hdr;
    let first = exr.iter().zip(&hdr).position(|(a, b)| a != b);
    assert!(first.is_none(), "EXR vs the frame's HDR image: pixel {first:?}: {:?}", first.map(|i| (exr[i], hdr[i])));
}

/// Needs the compiler (feature `shader-compiler`; CI runs it).
#[cfg(feature = "shader-compiler")]
#[test]
fn shader_dir_compiles_at_start_up() {
    let _l = common::lock();
    let mut args = small_args("shader_dir.png");
    args.shader_dir = Some(std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders"));
    render(&args).unwrap();
    assert_missing_shader_dir_is_named();
}

/// A `--shader-dir` that does not exist is refused naming the folder and
/// the fault (with or without the compiler: both read the folder first),
/// and no image is written.
fn assert_missing_shader_dir_is_named() {
    let mut bad = small_args("bad.png");
    let _ = std::fs::remove_file(&bad.out);
    let dir = common::temp_path("no-such-dir");
    bad.shader_dir = Some(dir.clone());
    let e = render(&bad).err().expect("a missing --shader-dir must fail").to_string();
    assert!(e.contains(dir.to_str().unwrap()) && e.contains("No such file or directory"), "{e}");
    assert!(!bad.out.exists(), "{} was written", bad.out.display());
}

/// `NAME`'s text with its `#include "X"` lines replaced by X's text
/// (each file once, as the include guards do), `//` comments dropped.
fn glsl_expanded(dir: &std::path::Path, name: &str, seen: &mut Vec<String>) -> String {
    if seen.iter().any(|s| s == name) {
        return String::new();
    }
    seen.push(name.to_string());
    let text = std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut out = String::new();
    for line in text.lines() {
        let line = line.split("//").next().unwrap();
        match line.trim().strip_prefix("#include \"").and_then(|r| r.strip_suffix('"')) {
            Some(included) => out += &glsl_expanded(dir, included, seen),
            None => out += line,
        }
        out.push('\n');
    }
    out
}

/// The workgroup size a compute shader's GLSL declares: its one
/// `layout(local_size_x = …, …) in;`, each value a literal or a `#define`d
/// name (`32u`), unset axes 1.
fn glsl_local_size(dir: &std::path::Path, name: &str) -> [u32; 3] {
    let text = glsl_expanded(dir, name, &mut Vec::new());
    let layouts: Vec<&str> = text.match_indices("layout(local_size_").map(|(i, _)| &text[i + 7..]).collect();
    assert_eq!(layouts.len(), 1, "{name}: {} local_size layouts", layouts.len());
    let inner = layouts[0].split(')').next().unwrap();
    let value = |v: &str| -> u32 {
        let v = v.trim();
        let v = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("#define ")?.strip_prefix(v)?.strip_prefix(' ').map(str::trim))
            .unwrap_or(v);
        v.trim_end_matches('u').parse().unwrap_or_else(|_| panic!("{name}: local size {v:?}"))
    };
    let mut size = [1; 3];
    for entry in inner.split(',') {
        let (key, v) = entry.split_once('=').unwrap_or_else(|| panic!("{name}: {inner}"));
        let axis = ["local_size_x", "local_size_y", "local_size_z"].iter().position(|k| *k == key.trim());
        size[axis.unwrap_or_else(|| panic!("{name}: {key}"))] = value(v);
    }
    size
}

/// Every compute pipeline dispatches with its shader's own workgroup size
/// (once, a merge of the one stage's reflection dropped it and every pass
/// launched 64× the groups of an 8×8 shader: 10–50× slower, same image):
/// the size the GLSL source declares, read from its text, is what the
/// SPIR-V's reflection and the pipeline both report.
#[test]
fn compute_pipelines_take_the_shader_s_workgroup_size() {
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if !name.ends_with(".comp") {
            continue;
        }
        let source = glsl_local_size(&dir, &name);
        let spirv = shaders.get(&name).unwrap();
        let declared = dirocc::gpu::reflect::reflect(&spirv.words).unwrap().local_size.unwrap();
        let pipeline = dirocc::gpu::Pipeline::compute(&gpu, &spirv).unwrap();
        assert_eq!(declared, source, "{name}: reflection vs the GLSL's local_size");
        assert_eq!(pipeline.local_size, source, "{name}: pipeline vs the GLSL's local_size");
        // Every pass's workgroup holds at least 16 invocations (8×2 and up):
        // a local_size of 1 would still reflect and build, and dispatch one
        // invocation per workgroup.
        assert!(source.iter().product::<u32>() >= 16, "{name}: {source:?}");
        seen += 1;
    }
    assert!(seen >= 15, "{seen} compute shaders");
    common::assert_no_validation_messages(&gpu);
}

/// Without the compiler, `--shader-dir` is refused by name before any work:
/// the message names the folder and the feature, and no image is written.
#[cfg(not(feature = "shader-compiler"))]
#[test]
fn shader_dir_is_refused_without_the_compiler() {
    let _l = common::lock();
    let mut args = small_args("shader_dir_refused.png");
    let _ = std::fs::remove_file(&args.out);
    args.shader_dir = Some(std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders"));
    let e = render(&args).err().expect("--shader-dir without the compiler must fail").to_string();
    assert!(e.contains("shaders") && e.contains("--features shader-compiler"), "{e}");
    assert!(!args.out.exists(), "{} was written", args.out.display());
    assert_missing_shader_dir_is_named();
}

/// A copy of `shaders/` (its files; not the committed SPIR-V) with
/// `tonemap.comp` edited by `edit`.
#[cfg(feature = "shader-compiler")]
fn shader_dir_with_tonemap(name: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let src = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let dir = common::temp_path(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        // The sources only (not `spirv/`, the committed SPIR-V).
        if path.is_file() {
            std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
        }
    }
    let tonemap = dir.join("tonemap.comp");
    let text = std::fs::read_to_string(&tonemap).unwrap();
    let edited = edit(&text);
    assert_ne!(edited, text, "the edit changed nothing");
    std::fs::write(&tonemap, edited).unwrap();
    dir
}

/// A shader that compiles but does not match what its pass binds (or
/// pushes) is refused before anything is recorded: exit 1 with the shader,
/// the binding (or block) and both sides' types (or layouts) named, never a
/// crash (it used to be SIGSEGV in about a third of runs, since the set
/// layout was built from the Rust side).
#[cfg(feature = "shader-compiler")]
#[test]
fn mismatched_shader_is_refused_with_both_sides_named() {
    let _l = common::lock();
    let renumbered = shader_dir_with_tonemap("shaders-renumbered", |t| {
        t.replace(
            "binding = 0, rgba32f) uniform readonly image2D hdr",
            "binding = 7, rgba32f) uniform readonly image2D hdr",
        )
    });
    let retyped = shader_dir_with_tonemap("shaders-retyped", |t| {
        t.replace(
            "layout(set = 0, binding = 0, rgba32f) uniform readonly image2D hdr;",
            "layout(set = 0, binding = 0) uniform sampler2D hdr;",
        )
        .replace("imageLoad(hdr, ivec2(p))", "texelFetch(hdr, ivec2(p), 0)")
    });
    let extra = shader_dir_with_tonemap("shaders-extra", |t| {
        t.replace("void main() {", "layout(set = 0, binding = 2) uniform Extra { vec4 x; } extra;\nvoid main() {")
            .replace("* pc.params.x;", "* pc.params.x * extra.x.x;")
    });
    // The same 32 bytes, a member of another size: the size check let it through.
    let push_retyped =
        shader_dir_with_tonemap("shaders-push-retyped", |t| t.replace("vec4 params; // x", "vec2 params; // x"));
    let cases = [
        (renumbered, vec!["tonemap.comp", "numbered 0..2", "found 1, 7"]),
        (push_retyped, vec!["tonemap.comp", "tonemap::Push", "member 0 ends at byte 8", "@0..8", "params @0..16"]),
        (retyped, vec!["tonemap.comp", "binding 0", "combined image sampler in the shader", "as a storage image"]),
        (extra, vec!["tonemap.comp", "binding 2", "uniform buffer", "bound by nothing"]),
    ];
    for (dir, wanted) in cases {
        let out = common::temp_path("mismatch.png");
        let _ = std::fs::remove_file(&out);
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_dirocc"))
            .args(["render", "--width", "32", "--height", "18", "--method", "none", "--validate"])
            .arg("--shader-dir")
            .arg(&dir)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{}: exit {:?} (a signal if None)\n{stderr}", dir.display(), run.status);
        for w in wanted {
            assert!(stderr.contains(w), "{}: stderr lacks {w:?}:\n{stderr}", dir.display());
        }
        assert!(!out.exists(), "nothing is written when a shader is refused");
    }
}

#[test]
fn bad_inputs_fail_with_the_file_named() {
    let _l = common::lock();
    let text = common::temp_path("not-an-exr.exr");
    std::fs::write(&text, "hello").unwrap();
    let mut args = small_args("never.png");
    args.env = Some(text.clone());
    let e = render(&args).err().expect("a text file is not an environment").to_string();
    assert!(e.contains("not-an-exr.exr"), "{e}");
    assert!(!args.out.exists(), "no output is written on failure");

    let truncated = common::temp_path("truncated.exr");
    let real = std::fs::read(dirocc::env::DEFAULT_ENV).unwrap();
    std::fs::write(&truncated, &real[..real.len() / 3]).unwrap();
    args.env = Some(truncated);
    let e = render(&args).err().expect("truncated EXR").to_string();
    assert!(e.contains("truncated.exr"), "{e}");

    let mut args = small_args("bad-ext.tiff");
    args.width = 64;
    assert!(render(&args).err().unwrap().to_string().contains(".png"));
    let mut args = small_args("cam.png");
    args.eye = Some(Vec3::ZERO);
    args.target = Some(Vec3::ZERO);
    assert!(render(&args).err().unwrap().to_string().contains("coincide"));
}

#[test]
fn voxel_debug_view_culls_the_shading_passes() {
    let _l = common::lock();
    let mut args = small_args("voxels.png");
    args.frame.debug_view = Some(dirocc::renderer::DebugView::Voxels);
    args.core.voxels = 64;
    args.frames = 2;
    let mut r = render(&args).unwrap();
    common::assert_no_validation_messages(&r.gpu);
    let img = r.read_images().unwrap();
    common::assert_all_finite(&img.hdr);
    let hit = img.hdr.iter().filter(|p| p[3] == 1.0).count();
    assert!(hit > img.hdr.len() / 10 && hit < img.hdr.len(), "voxels cover {hit} of {} pixels", img.hdr.len());
    let first: Vec<&str> = r.timings[0].passes.iter().map(|p| p.name.as_str()).collect();
    assert!(first.contains(&"voxelize") && first.contains(&"voxel_debug"), "{first:?}");
    // Level 0 is shown and nothing traces: the anisotropic pyramid's levels
    // above 0 (their own image) have no reader, so `voxel_mips` is culled;
    // the isotropic ones share the voxel image the view samples.
    let anisotropic = r.core_settings().voxel_mips == dirocc::voxel::VoxelMips::Anisotropic;
    assert_eq!(first.contains(&"voxel_mips"), !anisotropic, "{first:?}");
    for name in ["gbuffer", "resolve", "env_irradiance"] {
        assert!(!first.contains(&name), "{name} should be culled: {first:?}");
        assert!(r.timings[0].culled.iter().any(|c| c.name == name));
    }
    let second = &r.timings[1];
    assert!(!second.passes.iter().any(|p| p.name == "voxelize"));
    assert!(second.culled.iter().any(|c| c.name == "voxelize" && c.reason.contains("static")));
}

#[test]
fn voxelize_command_writes_npy_and_sidecar() {
    let _l = common::lock();
    let out = common::temp_path("vox.npy");
    let run = |reference: bool| {
        let cli = dirocc::commands::Cli {
            command: Some(dirocc::commands::Command::Voxelize(dirocc::commands::voxelize::VoxelizeArgs {
                scene: None,
                voxels: 32,
                voxelizer: dirocc::passes::voxelize::VoxelizerChoice::Emulated,
                out: out.clone(),
                reference,
                gpu: dirocc::app::DeviceArgs { device: None, validate: true },
            })),
        };
        dirocc::commands::run(cli).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let data = bytes[10 + header_len..].to_vec();
        assert_eq!(data.len(), 32 * 32 * 32);
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
        assert_eq!(meta["resolution"], 32);
        assert!(meta["voxel_size"].as_f64().unwrap() > 0.0);
        data
    };
    let gpu = run(false);
    let cpu = run(true);
    assert!(cpu.iter().chain(&gpu).all(|v| *v <= 1), "occupancy is 0 or 1");
    assert!(cpu.iter().zip(&gpu).all(|(c, g)| *c == 0 || *g == 1), "GPU ⊇ CPU in the written arrays");
    let (exact, set) = (cpu.iter().filter(|v| **v == 1).count(), gpu.iter().filter(|v| **v == 1).count());
    assert!(exact > 100, "{exact} exact voxels");
    // The other side: a conservative voxelizer adds only voxels touching
    // the exact set's neighbourhood (tests/voxelize.rs says why), and few.
    let far = dirocc::voxel::compare::beyond(&cpu, &gpu, 32, 2);
    assert!(far.is_empty(), "{} GPU voxels lie more than two voxels from the exact set", far.len());
    let extra = (set - exact) as f64 / exact as f64;
    println!("voxelize 32³: exact {exact}, GPU {set} (+{:.1} %)", 100.0 * extra);
    // Measured +11.2 % (1256 of 1130; lavapipe, emulated, default scene at
    // 32³; a grid of all ones is +2800 %): ×1.5 for another device's rounding.
    assert!(extra <= 1.5 * 0.112, "the GPU sets {set} voxels, {:.1} % beyond the exact {exact}", 100.0 * extra);
}

#[test]
fn passes_the_method_does_not_need_are_culled_with_reasons() {
    let _l = common::lock();
    // Per frame: the passes that ran and the culled ones with their reasons.
    type Frames = Vec<(Vec<String>, Vec<(String, String)>)>;
    let run_with = |method, env: &str, sectors, max_lights, frames: u32| -> Frames {
        let mut args = small_args("culled.png");
        args.core.method = method;
        args.core.sectors = sectors;
        args.core.max_lights = max_lights;
        args.core.voxels = 64;
        args.frames = frames;
        args.env = Some(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/env/{env}.exr")));
        let r = render(&args).unwrap();
        common::assert_no_validation_messages(&r.gpu);
        assert!(max_lights > 0 || r.lights().is_empty());
        r.timings
            .iter()
            .map(|f| {
                let ran = f.passes.iter().map(|p| p.name.clone()).collect();
                (ran, f.culled.iter().map(|c| (c.name.clone(), c.reason.clone())).collect())
            })
            .collect()
    };
    let max = dirocc::env::lights::MAX_LIGHTS;
    let run = |method, env: &str, sectors| run_with(method, env, sectors, max, 1).remove(0);
    use dirocc::occlusion::Method;
    // A diffuse map under multi: no light to extract, and N = 1 reads the classic map.
    let (ran, culled) = run(Method::Multi, "city", 1);
    let reason = |name: &str| culled.iter().find(|c| c.0 == name).map(|c| c.1.clone()).unwrap_or_default();
    assert!(reason("light_extract").contains("no concentrated source"), "{culled:?}");
    assert!(reason("env_sectors").contains("classic map"), "{culled:?}");
    assert!(ran.contains(&"cone_trace".to_string()) && ran.contains(&"env_irradiance".to_string()), "{ran:?}");
    // The baselines never prefilter sector maps; none traces nothing.
    let (_, culled) = run(Method::Ao, "city", 5);
    assert!(culled.iter().any(|c| c.0 == "env_sectors" && c.1.contains("method ao")), "{culled:?}");
    let (ran, culled) = run(Method::None, "city", 5);
    assert!(!ran.iter().any(|p| p == "cone_trace" || p == "voxelize"), "{ran:?}");
    assert!(culled.iter().any(|c| c.0 == "cone_trace") && culled.iter().any(|c| c.0 == "voxelize"), "{culled:?}");
    // A sun map under multi: the first frame cuts the sun out on the GPU
    // before the sector prefilter; the next frame needs neither.
    let frames = run_with(Method::Multi, "sky", 1, max, 2);
    let ran = &frames[0].0;
    let at = |name: &str| ran.iter().position(|p| p == name);
    assert!(at("light_extract").is_some() && at("light_extract") < at("env_sectors"), "{ran:?}");
    let (ran, culled) = &frames[1];
    assert!(!ran.iter().any(|p| p == "light_extract" || p == "env_sectors"), "{ran:?}");
    assert!(culled.iter().any(|c| c.0 == "light_extract" && c.1.contains("unchanged since frame 0")), "{culled:?}");
    // --max-lights 0: the sun stays in the environment (here, with N = 1
    // and no light, the classic map); `run_with` checks no light is kept.
    let (_, culled) = run_with(Method::Multi, "sky", 1, 0, 1).remove(0);
    assert!(culled.iter().any(|c| c.0 == "light_extract" && c.1.contains("off")), "{culled:?}");
}

#[test]
fn sector_maps_are_cached_by_content_and_a_damaged_entry_is_prefiltered_anew() {
    let _l = common::lock();
    let dir = common::temp_path("sector-cache");
    let _ = std::fs::remove_dir_all(&dir);
    // (passes that ran in frame 0, env_sectors' reason if left out, HDR image)
    let run = |cache: bool, env: &str| {
        let mut args = small_args("cached.png");
        args.core.method = dirocc::occlusion::Method::Multi;
        args.core.voxels = 32;
        args.cache_dir = Some(dir.clone());
        args.no_cache = !cache;
        args.env = Some(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/env/{env}.exr")));
        let mut r = render(&args).unwrap();
        common::assert_no_validation_messages(&r.gpu);
        let f = &r.timings[0];
        let ran: Vec<String> = f.passes.iter().map(|p| p.name.clone()).collect();
        let why = f.culled.iter().find(|c| c.name == "env_sectors").map(|c| c.reason.clone());
        let img = r.read_images().unwrap();
        common::assert_all_finite(&img.hdr);
        (ran, why, img.hdr)
    };
    let entries = || std::fs::read_dir(&dir).map(|d| d.count()).unwrap_or(0);
    // --no-cache prefilters and stores nothing.
    let (ran, _, fresh) = run(false, "sky");
    assert!(ran.iter().any(|p| p == "env_sectors") && entries() == 0, "{ran:?}");
    // The first cached run prefilters and stores; the second loads, says
    // from where, and renders the same image bit for bit.
    let (ran, _, first) = run(true, "sky");
    assert!(ran.iter().any(|p| p == "env_sectors") && entries() == 1, "{ran:?}");
    let (ran, why, second) = run(true, "sky");
    let why = why.unwrap_or_default();
    assert!(!ran.iter().any(|p| p == "env_sectors" || p == "light_extract"), "{ran:?}");
    assert!(why.starts_with("loaded from cache") && why.contains(dir.to_str().unwrap()), "{why}");
    assert!(fresh == first && first == second, "cached maps change the image");
    // Another environment is another key.
    let (ran, _, _) = run(true, "city");
    assert!(ran.iter().any(|p| p == "env_sectors") && entries() == 2, "{ran:?}");
    // A damaged entry is refused (a warning) and prefiltered anew.
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        let mut bytes = std::fs::read(&path).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 0x40;
        std::fs::write(&path, bytes).unwrap();
    }
    let (ran, _, again) = run(true, "sky");
    assert!(ran.iter().any(|p| p == "env_sectors"), "{ran:?}");
    assert!(again == fresh);
}
