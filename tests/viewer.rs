//! `dirocc view` in a window on an X server (Xvfb through `xvfb-run -a`),
//! on lavapipe with validation and synchronization validation on: the
//! viewer fails its run on any validation message, and these tests check
//! that it ran clean. Without xvfb-run, Xvfb or xauth they fail, saying
//! what to install.

mod common;

use dirocc::app::RenderArgs;
use dirocc::commands::render::render;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Small and quick on lavapipe: the default scene and sky, method multi.
const SETTINGS: [&str; 8] = ["--width", "96", "--height", "64", "--voxels", "64", "--trace-scale", "0.5"];

fn on_path(tool: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(tool)).find(|p| p.is_file())
}

fn xvfb_run() -> PathBuf {
    for tool in ["Xvfb", "xauth"] {
        assert!(
            on_path(tool).is_some(),
            "{tool} not found: the viewer tests need an X server; install xvfb (apt-get install xvfb xauth)"
        );
    }
    on_path("xvfb-run")
        .expect("xvfb-run not found: the viewer tests need an X server; install xvfb (apt-get install xvfb)")
}

/// Runs `dirocc view --validate --no-cache ARGS` on a fresh Xvfb; returns
/// its stdout after checking that it succeeded with no validation message.
fn view(args: &[&str]) -> String {
    let out = Command::new(xvfb_run())
        .args(["-a", "-e", "/dev/stderr", "-s", "-screen 0 640x480x24"])
        .arg(env!("CARGO_BIN_EXE_dirocc"))
        .args(["view", "--validate", "--no-cache"])
        .args(args)
        .output()
        .expect("xvfb-run runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "dirocc view {args:?}: {}\nstdout:\n{stdout}\nstderr:\n{stderr}", out.status);
    assert!(stdout.contains("validation: 0 message(s)"), "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(!stderr.contains("VALIDATION"), "stderr:\n{stderr}");
    stdout.into_owned()
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgba, png::BitDepth::Eight));
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 4]>) {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 4]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), pos, (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b, a]
        },
    )
    .unwrap();
    let size = img.layer_data.size;
    (size.width(), size.height(), img.layer_data.channel_data.pixels.1)
}

/// `view --screenshot` after `extra` flags and 3 frames against `dirocc
/// render` of the same settings (`offscreen` sets them there): equal to
/// tonemapping rounding at every pixel.
fn assert_screenshot_is_the_render(tag: &str, extra: &[&str], offscreen: impl FnOnce(&mut RenderArgs)) {
    let shot = common::temp_path(&format!("{tag}.png"));
    let mut args: Vec<&str> = SETTINGS.to_vec();
    args.extend(extra);
    args.extend(["--frames", "3", "--screenshot", shot.to_str().unwrap()]);
    let stdout = view(&args);
    assert!(stdout.contains("present_blit"), "the blit is timed with the frame:\n{stdout}");

    let mut o = RenderArgs::default();
    (o.width, o.height, o.core.voxels, o.frame.trace_scale) = (96, 64, 64, 0.5);
    o.out = common::temp_path(&format!("{tag}-render.png"));
    o.gpu.validate = true;
    offscreen(&mut o);
    let mut r = render(&o).expect("offscreen render");
    common::assert_no_validation_messages(&r.gpu);
    let img = r.read_images().unwrap();
    common::assert_all_finite(&img.hdr);

    let (w, h, presented) = read_png(&shot);
    assert_eq!((w, h), (96, 64));
    assert_eq!(presented.len(), img.display.len());
    let mut worst = (0u8, 0usize);
    for (i, (a, b)) in presented.iter().zip(&img.display).enumerate() {
        worst = worst.max((a.abs_diff(*b), i));
    }
    let (diff, at) = worst;
    let px = at / 4;
    // Measured 0 (both cases): the blit copies the display image between
    // 8-bit UNORM formats. One code allows a driver that converts through
    // float on the way.
    assert!(
        diff <= 1,
        "{tag}: pixel ({}, {}) channel {}: presented {} vs offscreen {}",
        px % 96,
        px / 96,
        at % 4,
        presented[at],
        img.display[at]
    );
    // Not an image that would match anything: the frame has content.
    // Measured 1787 and 2000 distinct colours; bound half the fewer.
    let distinct: std::collections::HashSet<&[u8]> = presented.chunks(4).collect();
    assert!(distinct.len() > 890, "{} distinct colours", distinct.len());
}

#[test]
fn the_screenshot_is_the_offscreen_render_of_the_same_camera() {
    let _l = common::lock();
    assert_screenshot_is_the_render("view", &[], |_| {});
}

/// A moving sphere: the viewer steps the scene by --time-step per frame
/// as `render --frames` does, so frame 3 shows the same pose in both.
#[test]
fn an_animated_screenshot_is_the_offscreen_render_of_the_same_time() {
    let _l = common::lock();
    let flags = ["--animate", "sphere:orbit", "--time-step", "1.5"];
    assert_screenshot_is_the_render("animated", &flags, |o| {
        o.animate = vec!["sphere:orbit".parse().unwrap()];
        o.time_step = 1.5;
        o.frames = 3;
    });
}

#[test]
fn a_resize_mid_run_makes_a_new_swapchain_and_the_screenshot_has_the_new_size() {
    let _l = common::lock();
    let shot = common::temp_path("resized.png");
    let mut args: Vec<&str> = SETTINGS.to_vec();
    args.extend(["--frames", "4", "--resize-at", "2:80x40", "--screenshot", shot.to_str().unwrap()]);
    let stdout = view(&args);
    assert!(stdout.contains("asked the window for 80x40 after frame 2"), "{stdout}");
    let (w, h, px) = read_png(&shot);
    assert_eq!((w, h), (80, 40));
    assert!(px.chunks(4).any(|p| p != &px[..4]), "a flat image");
}

#[test]
fn keys_switch_settings_paying_only_for_what_they_change() {
    let _l = common::lock();
    let shot = common::temp_path("keys.exr");
    let mut args: Vec<&str> = SETTINGS.to_vec();
    // Under ao: T and V are per-frame, M (to bent-normal) needs a new core,
    // E a new environment only; then V twice more reaches the voxel view,
    // which needs the voxel ray-marcher and so a new core.
    args.extend(["--method", "ao", "--frames", "3", "--keys-at", "1:TVME", "--keys-at", "2:VV"]);
    args.extend(["--screenshot", shot.to_str().unwrap()]);
    let stdout = view(&args);
    for line in [
        "T: trace scale 0.25: a per-frame setting, nothing rebuilt",
        "V: debug view ao: a per-frame setting, nothing rebuilt",
        "M: method bent-normal: rebuilt the occlusion core (method ao → bent-normal)",
        "voxels (64³) kept, nothing voxelized",
        "E: environment ",
        "V: debug view bent-normal: a per-frame setting, nothing rebuilt",
        "V: debug view voxels: rebuilt the occlusion core (voxel view needs the voxel ray-marcher)",
    ] {
        assert!(stdout.contains(line), "{line:?} missing from\n{stdout}");
    }
    assert!(stdout.contains("nothing else rebuilt"), "an environment change rebuilds nothing else:\n{stdout}");
    // The last frame's HDR image, as the viewer writes an .exr screenshot.
    let (w, h, hdr) = read_exr(&shot);
    assert_eq!((w, h), (96, 64));
    common::assert_all_finite(&hdr);
    assert!(hdr.iter().any(|p| p[..3] != hdr[0][..3]), "a flat voxel view");
}
