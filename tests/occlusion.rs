//! Directional occlusion end to end (lavapipe, validation on): the cone
//! tracer against analytic cases and against its CPU twin, and the methods
//! against each other. The tracer's and the upsample's hard cases (grazing
//! normals, voxel-plane faces, a closed room, an empty scene, depth edges,
//! one-pixel features) are in the hard-case suite, src/hard_cases/.

mod common;

use common::scene_of;
use dirocc::camera::Camera;
use dirocc::env::EnvMap;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::trace_pixel;
use dirocc::occlusion::Method;
use dirocc::occlusion_core::CoreSettings;
use dirocc::passes::resolve::OutputQuantity;
use dirocc::renderer::{FrameImages, RenderSettings, Renderer, TraceCapture};
use dirocc::scene::procedural::{box_mesh, quad_grid, uv_sphere, Facing};
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use dirocc::voxel::VoxelMips;
use glam::{DVec3, Vec2, Vec3};

fn camera(eye: Vec3, target: Vec3) -> Camera {
    Camera { eye, target, up: Vec3::Y, fov_y_deg: 45.0 }
}

struct Frame {
    images: FrameImages,
    capture: Option<TraceCapture>,
    culled: Vec<String>,
}

/// What a test's renderer is made for, and what its frame renders.
type Setup = (CoreSettings, RenderSettings);

fn render_with(scene: &Scene, env: &EnvMap, (core, mut settings): Setup) -> Frame {
    let gpu = common::gpu();
    settings.capture = core.method.traces();
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), scene, env, core, settings).expect("renderer");
    r.render_frame(true).expect("frame");
    let images = r.read_images().unwrap();
    let capture = r.settings.capture.then(|| r.read_capture().unwrap());
    let culled = r.timings.last().unwrap().culled.iter().map(|c| c.name.clone()).collect();
    common::assert_all_finite(&images.hdr);
    if let Some(c) = &capture {
        common::assert_all_finite(&c.visibility);
        common::assert_all_finite(&c.trace_visibility);
    }
    common::assert_no_validation_messages(&gpu);
    Frame { images, capture, culled }
}

fn settings(size: [u32; 2], cam: Camera, method: Method, sectors: usize, voxels: u32) -> Setup {
    let s = RenderSettings::new(size, cam, OutputQuantity::Irradiance);
    (CoreSettings { method, sectors, voxels, ..CoreSettings::default() }, s)
}

/// Uniform sky, one convex object: nothing occludes, so V_i = 1 and every
/// method gives the furnace value E/π = L — seen from above and from below
/// (normals at and around −Y, the frame singularity).
#[test]
fn furnace_every_method_on_a_convex_object() {
    let _l = common::lock();
    let scene = scene_of(vec![(uv_sphere("sphere", 1.0, 48, 24), Vec3::ZERO)]);
    // Fine enough that the prefilters' own discretization stays below the bound.
    let env = EnvMap::constant(256, 128, [1.0; 3]);
    let views = [camera(Vec3::new(1.5, 1.8, 2.8), Vec3::ZERO), camera(Vec3::new(0.4, -3.2, 0.9), Vec3::ZERO)];
    let cases = [
        (Method::None, 1),
        (Method::Ao, 1),
        (Method::BentNormal, 1),
        (Method::Multi, 1),
        (Method::Multi, 3),
        (Method::Multi, 5),
        (Method::Multi, 15),
    ];
    let gpu = common::gpu();
    for (method, n) in cases {
        let (c, mut s) = settings([96, 64], views[0], method, n, 64);
        s.capture = method.traces();
        let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s).unwrap();
        // One renderer per case, both views: the prefilters run once.
        for cam in views {
            r.settings.camera = cam;
            r.render_frame(true).unwrap();
            let images = r.read_images().unwrap();
            common::assert_all_finite(&images.hdr);
            let geometry: Vec<&[f32; 4]> = images.hdr.iter().filter(|p| p[3] == 1.0).collect();
            assert!(geometry.len() > 1000, "{method:?}: {} geometry pixels", geometry.len());
            let worst =
                geometry.iter().flat_map(|p| p[..3].iter()).map(|v| (*v as f64 - 1.0).abs()).fold(0.0, f64::max);
            let mut worst_v = 0.0f64;
            if method.traces() {
                let c = r.read_capture().unwrap();
                common::assert_all_finite(&c.visibility);
                for (i, v) in c.visibility.iter().enumerate() {
                    if images.hdr[i % (96 * 64)][3] == 1.0 {
                        // Tile 0 is (AO, bent normal); later tiles are visibilities.
                        let ch = if i < 96 * 64 { 1 } else { 4 };
                        worst_v = v[..ch].iter().map(|x| (1.0 - *x as f64).abs()).fold(worst_v, f64::max);
                    }
                }
            }
            println!(
                "furnace {method:?} N={n} eye {:?}: {} px, worst |E/π − L| {worst:.2e}, worst |1 − V| {worst_v:.2e}",
                cam.eye,
                geometry.len()
            );
            // Measured ≤ 6.9e-5 (multi, seen from below: the prefilters' f32
            // sums) and V = 1 exactly. Bounds: 3× the first for another
            // driver's summation order; two snorm16 steps.
            assert!(worst <= 3.0 * 6.9e-5, "{method:?} N={n}: furnace error {worst:e}");
            assert!(worst_v <= 2.0 / 32767.0, "{method:?} N={n}: visibility off 1 by {worst_v:e}");
        }
    }
    common::assert_no_validation_messages(&gpu);
}

/// A floor beside a tall wall under a uniform sky: the wall hides exactly
/// the half of the hemisphere facing it (an infinite wall does so at any
/// distance), so AO = 1/2 and E = πL/2 at its foot. Farther out the wall's
/// finite height and length open the hemisphere again, which a constant
/// AO of ½ would not follow: there the traced AO is held to the ray-traced
/// AO at the same points.
#[test]
fn wall_foot_is_half_occluded() {
    let _l = common::lock();
    let floor = quad_grid("floor", Vec2::splat(8.0), [4, 4]);
    let wall = box_mesh("wall", Vec3::new(0.0, 2.0, 0.0), Vec3::new(4.0, 2.0, 0.02), Facing::Outward);
    let scene = scene_of(vec![(floor, Vec3::ZERO), (wall, Vec3::ZERO)]);
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    let cam = camera(Vec3::new(0.3, 1.2, 1.6), Vec3::new(0.0, 0.0, 0.25));
    let size = [128, 96];
    let f = render_with(&scene, &env, settings(size, cam, Method::Ao, 1, 128));
    let c = f.capture.as_ref().unwrap();
    let vs = c.grid.voxel_size as f64;
    let rays = dirocc::reference::SceneRays::new(&scene);
    let mut rng = dirocc::reference::sampling::Pcg32::new(3, 1);
    let (mut sum, mut count, mut worst) = (0.0, 0, 0.0f64);
    let (mut far_got, mut far_truth) = (Vec::new(), Vec::new());
    for y in 0..c.trace_size[1] {
        for x in 0..c.trace_size[0] {
            let Some((p, n)) = c.trace_point([x, y]) else { continue };
            let d = (p.z - 0.02) / vs;
            if n.y <= 0.99 || p.y.abs() >= 1e-3 || p.x.abs() >= 2.0 {
                continue;
            }
            let ao = c.trace_tile(0, [x, y])[0] as f64;
            // Floor points 4 to 12 voxels in front of the wall, well inside it sideways.
            if (4.0..12.0).contains(&d) {
                sum += ao;
                count += 1;
                worst = worst.max((ao - 0.5).abs());
            } else if d >= 16.0 {
                far_truth.push(common::traced_ao(&rays, p, n.normalize(), 1024, &mut rng));
                far_got.push(ao);
            }
        }
    }
    assert!(count >= 50, "only {count} floor samples near the wall");
    let mean = sum / count as f64;
    println!("wall foot: {count} samples, mean AO {mean:.4}, worst |AO − 1/2| {worst:.4}");
    // Measured mean 0.601, worst 0.120 (15 cones, the default anisotropic
    // pyramid at σ = 4 on the face coverage: a cone running along the wall
    // weighs the wall's coverage by its own axis, |d_z| ≈ 0, and counts as
    // open what its rays spreading towards the wall would meet; the isotropic
    // pyramid at σ = 0.5: 0.497, 0.089). Bounds: 1.25× the error measured.
    assert!((mean - 0.5).abs() <= 0.127 && worst <= 0.15, "AO near the wall: mean {mean}, worst {worst}");
    let n_far = far_got.len() as f64;
    let far_error = far_got.iter().zip(&far_truth).map(|(g, t)| (g - t).abs()).sum::<f64>() / n_far;
    let far_mean = far_truth.iter().sum::<f64>() / n_far;
    let (lo, hi) = far_truth.iter().fold((1.0f64, 0.0f64), |(lo, hi), t| (lo.min(*t), hi.max(*t)));
    println!("wall, farther out: {n_far} samples, truth {lo:.3} … {hi:.3} (mean {far_mean:.4}), mean |AO − truth| {far_error:.4}");
    let far_got_mean = far_got.iter().sum::<f64>() / n_far;
    println!("wall: AO rises from {mean:.4} at the foot to {far_got_mean:.4} farther out (truth {far_mean:.4})");
    // Measured: 91 samples 1 to 1.3 m out (truth 0.611 … 0.685), mean
    // |AO − truth| 0.0235; the traced AO rises by 0.021 from the foot where
    // the truth rises by 0.145 (the over-open foot above). A constant AO
    // does not rise. Bounds: half the samples, 1.25× the error, half the rise.
    assert!(n_far >= 45.0, "{n_far} far samples");
    assert!(far_error <= 1.25 * 0.0235, "AO farther from the wall is off the truth by {far_error} on average");
    assert!(
        far_got_mean - mean >= 0.5 * 0.021,
        "AO must rise away from the wall as the truth does: {mean} at the foot, {far_got_mean} farther out"
    );
}

/// N = 1 multi is AO by construction (one sector over all cones, the
/// classic map when no light is extracted).
#[test]
fn multi_with_one_sector_equals_ao() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    let env = common::env_asset("city");
    let cam = camera(Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2));
    let ao = render_with(&scene, &env, settings([128, 72], cam, Method::Ao, 1, 64));
    let multi = render_with(&scene, &env, settings([128, 72], cam, Method::Multi, 1, 64));
    let mut worst = 0.0f64;
    let mut darker = 0;
    let none = render_with(&scene, &env, settings([128, 72], cam, Method::None, 1, 64));
    for ((a, m), u) in ao.images.hdr.iter().zip(&multi.images.hdr).zip(&none.images.hdr) {
        for ch in 0..3 {
            worst = worst.max((a[ch] as f64 - m[ch] as f64).abs() / (a[ch] as f64).abs().max(1e-6));
        }
        darker += (a[3] == 1.0 && a[0] < u[0] * 0.98) as usize;
    }
    println!("multi N=1 vs ao: worst relative difference {worst:.2e}; {darker} pixels occluded by > 2 %");
    // Measured 0: one sector over all cones reads the classic map when no
    // light is cut out, the very resolve ao runs.
    assert!(worst == 0.0, "multi N=1 differs from ao by {worst:e}");
    assert!(darker > 100, "occlusion darkens only {darker} pixels: the test would not see a difference");
}

/// The GPU tracer against its f64 twin on the same voxels and the same
/// trace inputs, at random visible pixels, with the lights' shadow cones.
fn gpu_matches_cpu(factor: u32, sectors: usize, env_name: &str, mips: VoxelMips, density: f32) {
    let scene = Scene::default_scene();
    let env = common::env_asset(env_name);
    let cam = camera(Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2));
    let size = [160, 90];
    let (mut core, mut s) = settings(size, cam, Method::Multi, sectors, 64);
    s.frame.trace_scale = 1.0 / factor as f32;
    s.frame.voxel_filter = dirocc::occlusion::VoxelFilter::Exact;
    core.voxel_mips = mips;
    s.frame.cone_density = Some(density);
    let trace = s.frame.trace_params(mips);
    let gpu = common::gpu();
    s.capture = true;
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, core, s).unwrap();
    r.render_frame(true).unwrap();
    let c = r.read_capture().unwrap();
    let lights: Vec<(DVec3, f64)> = r.lights().iter().map(|l| (DVec3::from(l.direction), l.half_angle())).collect();
    common::assert_no_validation_messages(&gpu);
    let voxels = c.pyramid();
    assert_eq!(voxels.directional.is_some(), mips == VoxelMips::Anisotropic);
    // The light cones' jump distances: the GPU's empty_distance, cell by
    // cell (captured where lights are traced).
    assert_eq!(c.empty_distance.is_some(), !lights.is_empty());
    if let Some(gpu_distance) = &c.empty_distance {
        let cpu_distance = voxels.empty_distance();
        assert_eq!(gpu_distance.len(), cpu_distance.len());
        let differ = gpu_distance.iter().zip(cpu_distance).filter(|(a, b)| a != b).count();
        let mut histogram = [0usize; 3];
        for &d in cpu_distance {
            histogram[(d as usize).min(2)] += 1;
        }
        println!("empty distances (0, 1, ≥ 2 cells): {histogram:?}; GPU ≠ CPU at {differ} cells");
        assert!(histogram.iter().all(|&n| n > 0), "too plain a grid to test the distances: {histogram:?}");
        assert_eq!(differ, 0, "the GPU's empty distances differ from the twin's");
    }
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, sectors).unwrap();
    let mut seed = 0x9e3779b97f4a7c15u64;
    let (mut checked, mut worst, mut occluded) = (0, 0.0f64, 0);
    while checked < 150 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let p = [(seed % c.trace_size[0] as u64) as u32, ((seed >> 20) % c.trace_size[1] as u64) as u32];
        let Some((world, n)) = c.trace_point(p) else { continue };
        let cpu = trace_pixel(&voxels, &c.grid, &cones, &layout, &trace, world, n, &lights);
        let t0 = c.trace_tile(0, p);
        let mut gpu_values = vec![t0[0] as f64];
        let mut cpu_values = vec![cpu.ao];
        for i in 0..sectors {
            gpu_values.push(c.trace_sector(i as u32, p) as f64);
            cpu_values.push(cpu.sectors[i]);
        }
        for (l, v) in cpu.lights.iter().enumerate() {
            gpu_values.push(c.trace_light(l as u32, p) as f64);
            cpu_values.push(*v);
        }
        for (k, (g, e)) in gpu_values.iter().zip(&cpu_values).enumerate() {
            if (g - e).abs() > worst {
                worst = (g - e).abs();
                println!("  new worst {worst:.2e} at pixel {p:?} value {k}: gpu {g} cpu {e}");
            }
        }
        let bent = DVec3::new(t0[1] as f64, t0[2] as f64, t0[3] as f64);
        // Measured 1 − dot ≤ 2.1e-5 here and below (the snorm16 store and
        // V's f32 order): 5×.
        assert!(
            bent.dot(cpu.bent) > 1.0 - 1e-4,
            "pixel {p:?} n {n}: bent normal {bent} vs {}; V gpu {gpu_values:?} cpu {cpu_values:?}",
            cpu.bent
        );
        occluded += (cpu.ao < 0.95) as usize;
        checked += 1;
    }
    println!(
        "GPU vs CPU tracer ({mips:?}, σ {density}, factor {factor}, N={sectors}, {} lights): {checked} pixels ({occluded} occluded), worst |ΔV| {worst:.2e}",
        lights.len()
    );
    assert!(occluded >= 20, "only {occluded} occluded samples: the comparison would be weak");
    // Measured 1.5e-5 … 1.7e-5 over these configurations; the hard-case
    // closed room, whose near-opaque cells amplify the f32 order, reaches
    // 3.6e-4. One bound for the twin everywhere: 1e-3, 2.8× the latter.
    assert!(worst <= 1e-3, "GPU and CPU cone tracing differ by {worst:e}");
    // What the texture unit's filtering (the default) changes, same frame.
    r.settings.frame.voxel_filter = dirocc::occlusion::VoxelFilter::Hardware;
    r.render_frame(true).unwrap();
    let h = r.read_capture().unwrap();
    common::assert_no_validation_messages(&gpu);
    let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0);
    for (i, (a, b)) in c.trace_visibility.iter().zip(&h.trace_visibility).enumerate() {
        if c.trace_position[i % c.trace_position.len()][3] > 0.5 && i >= c.trace_position.len() {
            for k in 0..4 {
                let d = (a[k] as f64 - b[k] as f64).abs();
                max = max.max(d);
                sum += d;
                count += 1;
            }
        }
    }
    println!("hardware vs exact voxel filtering: max |ΔV| {max:.2e}, mean {:.2e}", sum / count.max(1) as f64);
    if mips == VoxelMips::Isotropic {
        // Measured on lavapipe 1.43e-2 (its R8 coverage is blended with
        // 8-bit weights): 3.5×.
        assert!(max <= 0.05, "hardware filtering moves V by {max}");
        return;
    }
    // Anisotropic (lavapipe measures 0: it blends RGBA16F in float, as the
    // exact filter does): every value of every trace pixel, light cones
    // included, within the bound tests/hardware_filter.rs derives, traced
    // along the jumps of the pyramid itself, which both filters take.
    let kappa = common::filter_bound::kappa_range(&gpu.info);
    let (more, less) = common::filter_bound::bounding(&c, kappa, &voxels);
    let slack = common::filter_bound::STOP + common::filter_bound::TWIN + 2.0 / 32767.0;
    let mut values = 0;
    for y in 0..h.trace_size[1] {
        for x in 0..h.trace_size[0] {
            let Some((world, n)) = h.trace_point([x, y]) else { continue };
            let hi = trace_pixel(&less, &c.grid, &cones, &layout, &trace, world, n, &lights);
            let lo = trace_pixel(&more, &c.grid, &cones, &layout, &trace, world, n, &lights);
            let mut checks = vec![(h.trace_tile(0, [x, y])[0], lo.ao, hi.ao)];
            checks.extend((0..sectors).map(|i| (h.trace_sector(i as u32, [x, y]), lo.sectors[i], hi.sectors[i])));
            checks.extend((0..lights.len()).map(|l| (h.trace_light(l as u32, [x, y]), lo.lights[l], hi.lights[l])));
            for (k, (v, lo, hi)) in checks.into_iter().enumerate() {
                let v = v as f64;
                assert!(
                    v >= lo - slack && v <= hi + slack,
                    "trace pixel ({x}, {y}) value {k}: hardware {v} outside [{:.4}, {:.4}]",
                    lo - slack,
                    hi + slack
                );
                values += 1;
            }
        }
    }
    assert!(values >= 1000, "only {values} values checked against the derived bound");
}

#[test]
fn gpu_cone_trace_matches_cpu_reference_quarter_resolution() {
    let _l = common::lock();
    gpu_matches_cpu(2, 3, "sky", VoxelMips::Isotropic, 0.5);
    // Five lights after three sectors: the light values fill the sectors'
    // last texel and the next (visibility tiles, `occlusion::value_slot`).
    gpu_matches_cpu(2, 3, "esplanade", VoxelMips::Isotropic, 0.5);
}

#[test]
fn gpu_cone_trace_matches_cpu_reference_anisotropic() {
    let _l = common::lock();
    // Opaque voxels (σ = 0) and the default density (σ = 4).
    gpu_matches_cpu(2, 3, "sky", VoxelMips::Anisotropic, 0.0);
    gpu_matches_cpu(2, 5, "city", VoxelMips::Anisotropic, 4.0);
}

#[test]
fn gpu_cone_trace_matches_cpu_reference_full_resolution() {
    let _l = common::lock();
    gpu_matches_cpu(1, 5, "city", VoxelMips::Isotropic, 0.5);
}

/// Trace-scale 1: the tracer reads the G-buffer and there is no upsample.
/// At this scale the full-resolution visibility and the trace capture are
/// one image, so comparing them could not fail; instead the visibility the
/// resolve reads is held to the CPU twin of the tracer, fed the capture's
/// G-buffer positions and normals, at sampled pixels.
#[test]
fn full_resolution_trace_has_no_upsample() {
    let _l = common::lock();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    let cam = camera(Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2));
    let size = [96, 54];
    let (core, mut s) = settings(size, cam, Method::Ao, 1, 64);
    s.frame.trace_scale = 1.0;
    // Float filter weights: what the CPU twin computes (design.md, --voxel-filter).
    s.frame.voxel_filter = dirocc::occlusion::VoxelFilter::Exact;
    let trace = s.frame.trace_params(core.voxel_mips);
    let f = render_with(&scene, &env, (core, s));
    assert!(f.culled.iter().any(|n| n == "upsample"), "{:?}", f.culled);
    assert!(f.culled.iter().any(|n| n == "gbuffer_downsample"), "{:?}", f.culled);
    let c = f.capture.unwrap();
    assert_eq!(c.trace_size, size);
    // (The trace inputs are the G-buffer's own images here, so comparing
    // `position` with `trace_position` compared an image with itself.)

    let voxels = c.pyramid();
    let cones = ConeSet::new(core.cones).unwrap();
    let layout = SectorLayout::new(&cones, 1).unwrap();
    let (mut checked, mut occluded, mut worst) = (0, 0, 0.0f64);
    for y in (0..size[1]).step_by(3) {
        for x in (0..size[0]).step_by(3) {
            let Some((world, n)) = c.trace_point([x, y]) else { continue };
            let cpu = trace_pixel(&voxels, &c.grid, &cones, &layout, &trace, world, n, &[]);
            let shown = c.tile(size, 0, [x, y]);
            worst = worst.max((shown[0] as f64 - cpu.ao).abs());
            let bent = DVec3::new(shown[1] as f64, shown[2] as f64, shown[3] as f64);
            assert!(bent.dot(cpu.bent) > 1.0 - 1e-4, "pixel ({x}, {y}): bent normal {bent} vs {}", cpu.bent);
            occluded += (cpu.ao < 0.95) as usize;
            checked += 1;
        }
    }
    println!("trace scale 1: {checked} pixels ({occluded} occluded), worst |AO − CPU twin| {worst:.2e}");
    assert!(checked >= 200 && occluded >= 20, "{checked} pixels, {occluded} occluded: too few to compare");
    // Measured 1.54e-5 (2026-12-16, lavapipe: f32 against f64 with exact
    // filtering); the bound is that × 6.5 for another driver's f32 order.
    assert!(worst <= 1e-4, "full-resolution AO differs from the CPU twin by {worst:e}");
}

/// Whether any of `light`'s cap is above the horizon of normal `n` (its
/// horizon-clipped irradiance is positive), from the f64 closed form;
/// `None` within 1e-4 in n·l of the boundary, where the shader's f32 may
/// call it either way.
fn light_above_horizon(light: &dirocc::env::lights::Light, n: [f32; 4]) -> Option<bool> {
    let n = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize();
    let cos = n.dot(DVec3::from(light.direction));
    let lit = |c: f64| dirocc::env::lights::cap_irradiance(c, light.half_angle()) > 0.0;
    match (lit(cos - 1e-4), lit(cos + 1e-4)) {
        (true, true) => Some(true),
        (false, false) => Some(false),
        _ => None,
    }
}

/// The debug views show exactly the tracer's outputs.
#[test]
fn debug_views_show_the_visibility_tiles() {
    use dirocc::renderer::DebugView;
    let _l = common::lock();
    let gpu = common::gpu();
    let scene = Scene::default_scene();
    let env = common::env_asset("sky");
    let cam = camera(Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2));
    let size = [96, 54];
    let (c, mut s) = settings(size, cam, Method::Multi, 3, 64);
    s.capture = true;
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s).unwrap();
    assert_eq!(r.lights().len(), 1, "{}", r.light_reason());
    for view in [DebugView::Ao, DebugView::Sector(2), DebugView::BentNormal, DebugView::Lights] {
        r.settings.frame.debug_view = Some(view);
        r.render_frame(true).unwrap();
        let img = r.read_images().unwrap();
        let c = r.read_capture().unwrap();
        let normals = r.read_gbuffer().unwrap().normal;
        common::assert_all_finite(&img.hdr);
        let (mut worst, mut lit, mut shadowed) = (0.0f32, 0, 0);
        // Lights view bookkeeping: pixels facing away from the light whose
        // tile value is not 0 (where a mask that ignored the horizon would
        // fail), and pixels too close to the horizon to call.
        let (mut below_with_visibility, mut on_the_horizon) = (0, 0);
        for (i, p) in img.hdr.iter().enumerate().filter(|(_, p)| p[3] == 1.0) {
            let t0 = c.visibility[i];
            let at = [i as u32 % size[0], i as u32 / size[0]];
            let want = match view {
                DebugView::Ao => [t0[0]; 3],
                DebugView::Sector(k) => [c.sector(size, k, at); 3],
                DebugView::BentNormal => [t0[1] * 0.5 + 0.5, t0[2] * 0.5 + 0.5, t0[3] * 0.5 + 0.5],
                _ => {
                    // One light: the shadow mask is its visibility where any
                    // of its cap is above the horizon of the G-buffer normal
                    // (its unoccluded irradiance is positive), else 0. The
                    // horizon comes from the normal and the light, not from
                    // the pixel under test.
                    let v = c.light(size, 0, at);
                    lit += (p[0] > 0.9) as usize;
                    shadowed += (p[0] < 0.1) as usize;
                    assert!((0.0..=1.0).contains(&p[0]), "mask {}", p[0]);
                    match light_above_horizon(&r.lights()[0], normals[i]) {
                        Some(true) => [v; 3],
                        Some(false) => {
                            below_with_visibility += (v > 0.01) as usize;
                            [0.0; 3]
                        }
                        None => {
                            on_the_horizon += 1;
                            [p[0]; 3]
                        }
                    }
                }
            };
            for k in 0..3 {
                worst = worst.max((p[k] - want[k]).abs());
            }
        }
        println!("debug view {view}: worst |shown − tile| {worst:.2e}");
        // Measured 5.96e-8 (2^−24: the view's one f32 rounding of a value ≤ 1): 2 ulp.
        assert!(worst <= 2.0 * 5.96e-8, "{view}: {worst}");
        if view == DebugView::Lights {
            println!(
                "  lights view: {lit} lit, {shadowed} shadowed, {below_with_visibility} facing away with V > 0.01, \
                 {on_the_horizon} within 1e-4 of the horizon (not called)"
            );
            assert!(lit > 100 && shadowed > 20, "shadow mask: {lit} lit, {shadowed} shadowed");
            // Measured 0 within 1e-4 of the horizon; 10 of the ~3000 is room
            // for another rasterizer's normals.
            assert!(on_the_horizon <= 10, "{on_the_horizon} pixels left uncalled");
            // Measured 17: a mask that ignored the horizon and showed V
            // everywhere would fail on these pixels; bound about a third.
            assert!(below_with_visibility >= 5, "only {below_with_visibility} pixels can tell the horizon apart");
        }
    }
    common::assert_no_validation_messages(&gpu);
}

/// A made core cannot be asked, frame by frame, for passes it was not made
/// with: a view it lacks is refused by name (before, the voxel view fell
/// back to the shaded frame and a visibility view under method none showed
/// V = 1), and the renderer goes on rendering what it can.
#[test]
fn views_a_core_was_not_made_for_are_refused() {
    use dirocc::renderer::DebugView;
    let _l = common::lock();
    let gpu = common::gpu();
    let scene = Scene::default_scene();
    let env = EnvMap::constant(32, 16, [1.0; 3]);
    let cam = camera(Vec3::new(2.8, 2.3, 4.4), Vec3::new(0.0, 0.45, 0.2));
    let (c, s) = settings([32, 18], cam, Method::None, 1, 32);
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s).unwrap();
    r.render_frame(false).unwrap();
    for (view, says) in [(DebugView::Voxels, "without the voxel view"), (DebugView::Ao, "traces no cones")] {
        r.settings.frame.debug_view = Some(view);
        let e = r.render_frame(false).expect_err("a view the core lacks").to_string();
        assert!(e.contains(says), "--debug-view {view}: {e}");
    }
    r.settings.frame.debug_view = None;
    r.render_frame(true).unwrap();
    common::assert_all_finite(&r.read_images().unwrap().hdr);
    // Made for the view, the same core shows it.
    let (c, mut s) = settings([32, 18], cam, Method::None, 1, 32);
    s.frame.debug_view = Some(DebugView::Ao);
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, c, s).unwrap();
    assert!(r.core_settings().visibility_view && !r.core_settings().voxel_view);
    r.render_frame(true).unwrap();
    common::assert_all_finite(&r.read_images().unwrap().hdr);
    common::assert_no_validation_messages(&gpu);
}
