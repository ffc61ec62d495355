//! The occlusion core recorded by two hosts: the CLI renderer (its own
//! device and G-buffer pass, dirocc's frame graph) and
//! `examples/engine_integration.rs` (a separate host: its own instance,
//! device, G-buffer, frames in flight, no dirocc renderer code). Same scene,
//! camera and settings: the outputs must agree. Validation and
//! synchronization validation on in both.

mod common;

#[path = "../examples/engine_integration.rs"]
#[allow(dead_code)]
mod host;

use dirocc::app::RenderArgs;
use dirocc::commands::render::render;
use dirocc::env::DEFAULT_ENV;
use dirocc::occlusion::Method;
use dirocc::passes::resolve::OutputQuantity;
use std::path::PathBuf;

const VOXELS: u32 = 64;

fn cli_irradiance(size: [u32; 2], env: Option<PathBuf>, method: Method) -> Vec<[f32; 4]> {
    let args = RenderArgs {
        width: size[0],
        height: size[1],
        env,
        core: dirocc::occlusion_core::CoreSettings { voxels: VOXELS, method, ..Default::default() },
        frame: dirocc::occlusion_core::FrameSettings {
            output_quantity: OutputQuantity::Irradiance,
            ..Default::default()
        },
        out: common::temp_path("integration-cli.exr"),
        gpu: dirocc::app::DeviceArgs { validate: true, ..Default::default() },
        ..RenderArgs::default()
    };
    let mut r = render(&args).expect("CLI render");
    common::assert_no_validation_messages(&r.gpu);
    r.read_images().unwrap().hdr
}

fn host_options(size: [u32; 2]) -> host::HostOptions {
    host::HostOptions {
        size,
        frames: 2,
        validate: true,
        voxels: VOXELS,
        method: Method::Multi,
        quantity: OutputQuantity::Irradiance,
        ..Default::default()
    }
}

/// Largest |a − b| relative to max(|b|, floor) over every channel, where
/// `floor` is 1e-3 of the image's mean magnitude (so a pixel near zero does
/// not turn rounding into a large ratio).
fn max_relative(a: &[[f32; 4]], b: &[[f32; 4]]) -> (f64, usize) {
    assert_eq!(a.len(), b.len());
    let mean = b.iter().flat_map(|p| p[..3].iter()).map(|v| v.abs() as f64).sum::<f64>() / (3 * b.len()) as f64;
    let floor = 1e-3 * mean.max(1e-12);
    let mut worst = (0.0, 0);
    for (i, (pa, pb)) in a.iter().zip(b).enumerate() {
        assert_eq!(pa[3], pb[3], "pixel {i}: geometry mask differs ({} vs {})", pa[3], pb[3]);
        for c in 0..3 {
            let r = (pa[c] as f64 - pb[c] as f64).abs() / (pb[c].abs() as f64).max(floor);
            if r > worst.0 {
                worst = (r, i);
            }
        }
    }
    worst
}

fn run_host(opts: &host::HostOptions) -> host::HostOutput {
    let out = host::run_host(opts).expect("engine_integration host");
    assert!(out.validation_messages.is_empty(), "host validation: {:#?}", out.validation_messages);
    common::assert_all_finite(&out.pixels);
    out
}

#[test]
fn both_hosts_agree_with_the_host_s_position() {
    let _l = common::lock();
    let size = [128, 72];
    let host = run_host(&host_options(size));
    assert_eq!(host.size, size);
    let cli = cli_irradiance(size, None, Method::Multi);
    let (worst, at) = max_relative(&host.pixels, &cli);
    // The same core on the same device, recorded by two hosts: bit-equal
    // (measured 0 here and below; nothing in the frame depends on the order
    // the GPU runs its invocations in but integer atomics).
    assert!(worst == 0.0, "host vs CLI: max relative difference {worst:.3e} at pixel {at}");
    // Timings come back once a slot is reused or waited for: every pass of
    // the first frame is there, and the second frame leaves the prefilters out.
    let first = &host.timings[0];
    for pass in ["env_sectors", "voxelize", "cone_trace", "upsample", "resolve"] {
        assert!(first.pass_ms(pass).is_some(), "{pass} missing from {:?}", first.passes);
    }
    assert!(first.culled.iter().any(|c| c.name == "visibility_export"), "{:?}", first.culled);
    let second = &host.timings[1];
    assert!(second.pass_ms("voxelize").is_none() && second.culled.iter().any(|c| c.name == "voxelize"));
}

#[test]
fn host_survives_a_resize_and_an_environment_change() {
    let _l = common::lock();
    let env = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/env/city.exr");
    let mut opts = host_options([128, 72]);
    opts.frames = 4;
    opts.resize_at = Some((2, [96, 54]));
    opts.env_at = Some((3, env.clone()));
    let host = run_host(&opts);
    assert_eq!(host.size, [96, 54]);
    // The environment change re-ran the prefilters and only them.
    let last = host.timings.last().unwrap();
    assert!(last.pass_ms("env_sectors").is_some(), "{:?}", last.passes);
    assert!(last.pass_ms("voxelize").is_none());
    let cli = cli_irradiance([96, 54], Some(env), Method::Multi);
    let (worst, at) = max_relative(&host.pixels, &cli);
    assert!(worst == 0.0, "after resize and env change: {worst:.3e} at pixel {at}");
}

/// A frame recorded and dropped unsubmitted (`discard`), here the first,
/// which voxelizes and prefilters: the frames after it give the image a run
/// without it gives, bit for bit, because the next frame makes again what
/// the dropped one would have made. Without `discard` that frame would
/// count as run and the next would leave `voxelize` out (empty voxels).
/// Polling timings while it was pending returned without waiting
/// (the host checks that, and that a second discard is refused).
#[test]
fn a_discarded_frame_leaves_no_trace() {
    let _l = common::lock();
    let plain = run_host(&host_options([96, 54]));
    for k in [0, 1] {
        let mut opts = host_options([96, 54]);
        opts.discard_at = Some(k);
        let dropped = run_host(&opts);
        assert!(dropped.pixels == plain.pixels, "discard at frame {k}: the image differs from a run without it");
        let indices: Vec<u64> = dropped.timings.iter().map(|t| t.index).collect();
        assert_eq!(indices, [0, 1], "discard at frame {k}: one timing per submitted frame");
        let first = &dropped.timings[0];
        assert!(
            first.pass_ms("voxelize").is_some(),
            "discard at {k}: the first run frame voxelizes: {:?}",
            first.passes
        );
    }
}

/// Dynamic resolution (`CoreSettings::max_render_size`): a host that makes
/// its images once at 96×54 and renders 96×54, then 80×45 in their corner,
/// gets at 80×45 the image and visibility tiles (stacked at the images'
/// height) of a host whose images are 80×45, bit for bit, and the core
/// makes no image after each slot's first frame. Without the maximum the
/// resize reallocates (the counter counts).
#[test]
fn a_render_size_below_the_maximum_gives_the_exact_size_image_without_reallocating() {
    let _l = common::lock();
    let small = [80, 45];
    let mut exact = host_options(small);
    exact.export_visibility = true;
    let want = run_host(&exact);
    let mut opts = host_options([96, 54]);
    opts.export_visibility = true;
    opts.frames = 4;
    opts.resize_at = Some((2, small));
    let following = run_host(&opts);
    opts.max_size = Some([96, 54]);
    let dynamic = run_host(&opts);
    common::assert_all_finite(&dynamic.pixels);
    assert_eq!(dynamic.size, small);
    assert!(dynamic.pixels == want.pixels, "80x45 in 96x54 images: the output differs from 80x45 images'");
    assert!(dynamic.visibility == want.visibility, "80x45 in 96x54 images: the visibility tiles differ");
    let a = &dynamic.frame_image_allocations;
    println!("images made after each frame: {a:?} with the maximum, {:?} without", following.frame_image_allocations);
    assert!(a[1] > 0 && a[3] == a[1], "with a maximum size, images were made after the first frames: {a:?}");
    let f = &following.frame_image_allocations;
    assert!(f[3] > f[1], "without a maximum, the resize made no image: {f:?}");
}

/// The environment's rotation (`OcclusionCore::set_environment_rotation`):
/// esplanade turned a quarter turn about +Y gives the image of a map whose
/// columns were moved a quarter of the way round (the same texels, where
/// the turn puts them), with the same five lights turned. The prefilters
/// then integrate in turned frames against moved texels, so the images
/// agree to rounding, not bit for bit.
#[test]
fn a_turned_environment_gives_the_image_of_the_turned_map() {
    use dirocc::env::{direction_to_uv, texel_direction};
    use glam::{Mat3, Vec3};
    let _l = common::lock();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/env/esplanade.exr");
    let map = common::env_asset("esplanade");
    // A quarter turn about +Y, exactly: x → −z, z → x.
    let turn = Mat3::from_cols(Vec3::new(0.0, 0.0, -1.0), Vec3::Y, Vec3::X);
    let (w, h) = (map.width, map.height);
    let mut moved = map.clone();
    moved.name = "esplanade moved".into();
    for y in 0..h {
        for x in 0..w {
            // The world's texel (x, y) shows the map along turnᵀ · its direction.
            let d = turn.as_dmat3().transpose() * texel_direction(w, h, x, y);
            let u = direction_to_uv(d).x;
            let from = ((u * w as f64 - 0.5).round() as i64).rem_euclid(w as i64) as u32;
            moved.texels[(y * w + x) as usize] = map.texel(from, y);
        }
    }
    let moved_path = common::temp_path("esplanade_moved.exr");
    moved.save_exr(&moved_path).expect("write the moved map");
    let mut opts = host_options([96, 54]);
    opts.env = Some(moved_path);
    let want = run_host(&opts);
    opts.env = Some(path);
    opts.env_rotation = turn;
    let got = run_host(&opts);
    common::assert_all_finite(&got.pixels);
    assert_eq!(got.lights.len(), want.lights.len(), "the turned map's lights");
    for (a, b) in got.lights.iter().zip(&want.lights) {
        let gap = glam::DVec3::from(a.direction).angle_between(glam::DVec3::from(b.direction));
        assert!(gap < 1e-6, "a light turned {gap:e} rad away from the moved map's: {a:?} vs {b:?}");
    }
    // Geometry and background apart: the background reads the map with a
    // bilinear lookup whose coordinate, atan2 of another direction in
    // f32, moves by ~1e-7 of a turn, which is 5e-5 of a texel's step.
    let split = |pixels: &[[f32; 4]], geometry: bool| -> Vec<[f32; 4]> {
        pixels.iter().zip(&want.pixels).filter(|(_, w)| (w[3] == 1.0) == geometry).map(|(p, _)| *p).collect()
    };
    let (geometry, at) = max_relative(&split(&got.pixels, true), &split(&want.pixels, true));
    let (background, _) = max_relative(&split(&got.pixels, false), &split(&want.pixels, false));
    let (unturned, _) = max_relative(&run_host(&host_options([96, 54])).pixels, &want.pixels);
    println!(
        "turned esplanade against the moved map: worst relative {geometry:.3e} on geometry (its pixel {at}), \
         {background:.3e} on the background; unturned: {unturned:.3e}"
    );
    // Measured (2026-12-24, lavapipe) 2.5e-7 on geometry, 5.1e-4 on the
    // background; bounds 40× and 10× those.
    assert!(
        geometry < 1e-5,
        "the turned environment's image differs from the moved map's by {geometry:.3e} on geometry"
    );
    assert!(background < 5e-3, "the turned environment's background differs by {background:.3e}");
    assert!(unturned > 1e-2, "the turn changes the image by only {unturned:.3e}: the test shows nothing");
}

/// AO and the bent normal alone (`FrameInputs::ao_bent`): tile 0 of the
/// visibility, bit for bit. Specular occlusion for a host (`FrameInputs::specular`): the GPU pass
/// against its f64 twin (`occlusion::specular`) on the same exported
/// visibility tiles, normals and positions, under esplanade (five lights,
/// so light caps decide some lobe directions), both channels: the sector
/// estimate and the bent-cone baseline. Every pixel is finite and in 0..1.
#[test]
fn host_ao_image_and_specular_occlusion_match_the_tiles_and_the_f64_twin() {
    use dirocc::hemisphere::{ConeSet, SectorLayout};
    use dirocc::occlusion::specular::{bent_cone_specular, sector_specular, Lobe, SectorVisibility};
    use glam::DVec3;
    let _l = common::lock();
    let mut opts = host_options([96, 54]);
    opts.env = Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/env/esplanade.exr"));
    opts.gbuffer.normal_format = ash::vk::Format::R32G32B32A32_SFLOAT;
    opts.export_visibility = true;
    opts.specular_roughness = Some(0.35);
    opts.export_ao_bent = true;
    let out = run_host(&opts);
    // AO and the bent normal alone (FrameInputs::ao_bent) are tile 0 of the tiles.
    let ao_bent = out.ao_bent.as_ref().expect("ao and bent normal");
    let tile0 = &out.visibility.as_ref().expect("visibility")[..ao_bent.len()];
    assert!(ao_bent == tile0, "FrameInputs::ao_bent differs from tile 0 of the visibility");
    let (so, vis, normals, positions) = (
        out.specular.as_ref().expect("specular"),
        out.visibility.as_ref().expect("visibility"),
        out.normals.as_ref().expect("normals"),
        out.positions.as_ref().expect("positions"),
    );
    common::assert_all_finite(so);
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, out.sectors as usize).unwrap();
    let n_pixels = so.len();
    let value = |p: usize, j: u32| vis[(1 + j as usize / 4) * n_pixels + p][j as usize % 4] as f64;
    let d = |v: &[f32]| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    let eye = d(&out.eye);
    let (mut worst, mut worst_cone, mut covered) = ((0.0f64, 0), (0.0f64, 0), 0);
    for p in 0..n_pixels {
        assert!(so[p][..2].iter().all(|v| (0.0..=1.0 + 1e-6).contains(v)), "pixel {p}: {:?}", so[p]);
        if positions[p][3] < 0.5 {
            continue;
        }
        covered += 1;
        let lobe = Lobe { normal: d(&normals[p]).normalize(), view: eye - d(&positions[p]), roughness: 0.35 };
        let sectors: Vec<f64> = (0..out.sectors).map(|i| value(p, i)).collect();
        let lights: Vec<(DVec3, f64, f64)> = out
            .lights
            .iter()
            .enumerate()
            .map(|(l, light)| {
                let cos_cap = (light.half_angle() as f32).cos() as f64;
                (DVec3::from(light.direction), cos_cap, value(p, out.sectors + l as u32))
            })
            .collect();
        let v = SectorVisibility { cones: &cones, layout: &layout, sectors: &sectors, lights: &lights };
        let want = sector_specular(&lobe, &v);
        let ao_bent = vis[p];
        let want_cone = bent_cone_specular(&lobe, ao_bent[0] as f64, d(&ao_bent[1..]));
        let gap = (so[p][0] as f64 - want).abs();
        let gap_cone = (so[p][1] as f64 - want_cone).abs();
        if gap > worst.0 {
            worst = (gap, p);
        }
        if gap_cone > worst_cone.0 {
            worst_cone = (gap_cone, p);
        }
    }
    println!(
        "specular occlusion, GPU against f64 on {covered} pixels: worst {:.3e} (pixel {}) sectors, {:.3e} (pixel {}) bent cone",
        worst.0, worst.1, worst_cone.0, worst_cone.1
    );
    assert!(covered > n_pixels / 4, "{covered} geometry pixels");
    // Measured (2026-12-24, lavapipe) 1.7e-5 and 2.4e-5: f32 against f64,
    // no lobe direction on another side of a sector border or cap. A
    // direction that changes sides moves a value by about 1/64 of a
    // visibility step; the bounds are ~10× the measurement, below that.
    assert!(worst.0 < 2e-4, "sectors: {:.3e} at pixel {}", worst.0, worst.1);
    assert!(worst_cone.0 < 2e-4, "bent cone: {:.3e} at pixel {}", worst_cone.0, worst_cone.1);
}

/// The G-buffer conventions a host may state (`FrameInputs::conventions`,
/// the depth format) give the image the default ones give, bit for bit,
/// where the G-buffer holds the same positions and normals: depth then
/// decides only what is background (the downsample keeps the pixel nearest
/// the eye by position), and a reversed matrix's far plane gives the
/// background rays. Octahedral normals round through the encoding, and
/// positions reconstructed from reversed depth are more precise than from
/// forward depth: those are held to what they measure against the image
/// with the G-buffer's own positions.
#[test]
fn host_gbuffer_conventions_give_the_default_image() {
    use ash::vk;
    let _l = common::lock();
    let size = [96, 54];
    let with = |style: host::GBufferStyle, position: bool| {
        let mut opts = host_options(size);
        opts.gbuffer = style;
        opts.provide_position = position;
        run_host(&opts).pixels
    };
    let float_normals = host::GBufferStyle { normal_format: vk::Format::R32G32B32A32_SFLOAT, ..Default::default() };
    let base = with(float_normals, true);
    let style = |depth_format, reverse_z| host::GBufferStyle { depth_format, reverse_z, ..float_normals };
    for (name, s) in [
        ("D32_SFLOAT_S8_UINT", style(vk::Format::D32_SFLOAT_S8_UINT, false)),
        ("D24_UNORM_S8_UINT", style(vk::Format::D24_UNORM_S8_UINT, false)),
        ("reverse-Z", style(vk::Format::D32_SFLOAT, true)),
        ("reverse-Z, D24_UNORM_S8_UINT", style(vk::Format::D24_UNORM_S8_UINT, true)),
    ] {
        let image = with(s, true);
        common::assert_all_finite(&image);
        let differing = image.iter().zip(&base).filter(|(a, b)| a != b).count();
        assert!(differing == 0, "{name}: {differing} pixels differ from the default conventions' image");
    }
    let octahedral =
        with(host::GBufferStyle { normal_format: vk::Format::R32G32_SFLOAT, octahedral: true, ..float_normals }, true);
    common::assert_all_finite(&octahedral);
    let (worst, at) = max_relative(&octahedral, &base);
    println!("octahedral RG32F normals: worst relative {worst:.3e} at pixel {at}");
    // Measured 3.1e-6 (the normals move by f32 rounding through the map); 10×.
    assert!(worst < 3e-5, "octahedral normals: {worst:.3e} at pixel {at}");
    // Positions from depth: reversed depth reconstructs them at least as
    // well as forward depth does.
    let forward = with(float_normals, false);
    let reversed = with(style(vk::Format::D32_SFLOAT, true), false);
    common::assert_all_finite(&reversed);
    let (forward_worst, _) = max_relative(&forward, &base);
    let (reversed_worst, at) = max_relative(&reversed, &base);
    println!("positions from depth: worst relative {forward_worst:.3e} forward, {reversed_worst:.3e} reversed");
    assert!(reversed_worst <= forward_worst, "reverse-Z positions from depth: {reversed_worst:.3e} at pixel {at}");
}

/// The optional outputs: the visibility tiles a host asks for, and lights
/// it shades itself. Under esplanade (five extracted lights) the host adds
/// each light from the exported visibility and its own normals
/// (`host::add_host_lights`, cap_irradiance in f64); with the core's output
/// without lights that gives the core's full output. The tiles' AO is in
/// 0..1 and their bent normals unit, on every geometry pixel.
#[test]
fn host_shaded_lights_and_exported_visibility_give_the_core_s_image() {
    let _l = common::lock();
    let env = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/env/esplanade.exr");
    let mut opts = host_options([96, 54]);
    opts.env = Some(env);
    opts.gbuffer.normal_format = ash::vk::Format::R32G32B32A32_SFLOAT;
    let full = run_host(&opts);
    opts.export_visibility = true;
    opts.host_lights = true;
    let part = run_host(&opts);
    assert!(part.lights.len() >= 2, "esplanade's lights: {}", part.lights.len());
    let shaded = host::add_host_lights(&part).expect("host lights");
    common::assert_all_finite(&shaded);
    let (worst, at) = max_relative(&shaded, &full.pixels);
    // Per pixel, the host's lights term over the core's (full − without).
    let term = |img: &[[f32; 4]], i: usize| (0..3).map(|c| (img[i][c] - part.pixels[i][c]) as f64).sum::<f64>();
    let mut ratios: Vec<f64> = (0..full.pixels.len())
        .filter(|&i| term(&full.pixels, i) > 1e-2)
        .map(|i| term(&shaded, i) / term(&full.pixels, i))
        .collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    println!(
        "host-shaded lights: worst relative {worst:.3e} at pixel {at}; host/core lights term over {} lit pixels: \
         median {median:.6}, max {:.4}",
        ratios.len(),
        ratios[ratios.len() - 1]
    );
    // The same terms: the median ratio is 1 (measured 1.00000). Where a cap
    // straddles the horizon the resolve's f32 closed form (acos, atan on the
    // device) drifts from the f64 twin: the lights term by up to 2.9 % there,
    // the pixel by 2.1e-3 (measured); bound 5e-3.
    assert!((median - 1.0).abs() < 1e-4, "the host's lights term is {median} of the core's (median)");
    assert!(worst < 5e-3, "host-shaded lights: {worst:.3e} at pixel {at}");
    let visibility = part.visibility.as_ref().unwrap();
    for (i, _) in part.pixels.iter().enumerate().filter(|(_, p)| p[3] == 1.0) {
        let t = visibility[i];
        let bent = glam::Vec3::new(t[1], t[2], t[3]).length();
        // The bent normal is stored unit; snorm16 keeps it to ~3e-5 per channel.
        assert!((0.0..=1.0).contains(&t[0]) && (bent - 1.0).abs() < 1e-3, "pixel {i}: AO {} |bent| {bent}", t[0]);
    }
}

/// The output formats a host may ask for (`CoreSettings::output_format`)
/// hold the RGBA32F image to their precision: each channel within one step
/// of its mantissa (rounding toward zero allowed), 2⁻¹⁰ for RGBA16F, 2⁻⁶
/// (r, g) and 2⁻⁵ (b) for B10G11R11, whose alpha reads 1.
#[test]
fn host_output_formats_hold_the_rgba32f_image_to_their_precision() {
    let _l = common::lock();
    let with = |format| {
        let mut opts = host_options([96, 54]);
        opts.output_format = format;
        run_host(&opts).pixels
    };
    let exact = with(dirocc::OutputFormat::Rgba32f);
    for (format, steps) in [(dirocc::OutputFormat::Rgba16f, [10, 10, 10]), (dirocc::OutputFormat::B10g11r11, [6, 6, 5])]
    {
        let image = with(format);
        common::assert_all_finite(&image);
        let mut worst = [0f64; 3];
        for (a, b) in image.iter().zip(&exact) {
            for c in 0..3 {
                // Half's and the small floats' smallest normal is 2⁻¹⁴: below
                // it the step is absolute.
                let r = (a[c] - b[c]).abs() as f64 / (b[c].abs() as f64).max(2f64.powi(-14));
                worst[c] = worst[c].max(r);
            }
        }
        println!("{format:?}: worst relative error per channel {:.3e} {:.3e} {:.3e}", worst[0], worst[1], worst[2]);
        for c in 0..3 {
            assert!(worst[c] <= 2f64.powi(-steps[c]), "{format:?} channel {c}: {:.3e}", worst[c]);
        }
    }
}

/// The core voxelizes the host's own vertex and index buffers (its stride,
/// its transforms): the same triangles give the same voxels and image.
#[test]
fn host_geometry_voxelizes_like_the_upload_helper() {
    let _l = common::lock();
    let size = [128, 72];
    let mut opts = host_options(size);
    opts.method = Method::Ao;
    opts.host_geometry = true;
    let host = run_host(&opts);
    let first = &host.timings[0];
    assert!(first.pass_ms("voxelize").is_some(), "{:?}", first.passes);
    let cli = cli_irradiance(size, None, Method::Ao);
    let (worst, at) = max_relative(&host.pixels, &cli);
    assert!(worst == 0.0, "host geometry: {worst:.3e} at pixel {at}");
}

/// Without a position image the core unprojects depth (`position_from_depth`).
/// With the near plane at 1e-3 of the target distance an f32 depth keeps
/// the position to ~1e-4 of the view distance, a few hundredths of a voxel
/// at the cone starts, so the output moves where the occlusion changes
/// fast: measured 8.4e-3 at one pixel (ao at 128×72, 64³ voxels, the
/// default anisotropic pyramid: near-opaque voxels sharpen every shadow
/// edge); the bound is twice that.
#[test]
fn reconstructed_position_agrees_to_depth_precision() {
    let _l = common::lock();
    let size = [128, 72];
    let mut opts = host_options(size);
    opts.method = Method::Ao;
    opts.provide_position = false;
    let host = run_host(&opts);
    let cli = cli_irradiance(size, None, Method::Ao);
    let (worst, at) = max_relative(&host.pixels, &cli);
    println!("reconstructed position: max relative difference {worst:.3e} at pixel {at}");
    assert!(worst > 0.0, "unprojected depth cannot match the rasterized position exactly");
    assert!(worst <= 2.0 * 8.4e-3, "reconstructed position: {worst:.3e} at pixel {at}");
    let _ = DEFAULT_ENV;
}
