//! The GPU irradiance prefilter against the f64 reference integration of the
//! same map, on real HDRIs (suns included) and hard cases.

mod common;

use dirocc::env::{irradiance_reference, EnvMap};
use dirocc::passes::env_irradiance::EnvIrradiancePass;
use dirocc::passes::env_tables::EnvTables;
use dirocc::shaders::Shaders;
use glam::DVec3;

/// Normals the test did not choose: random, plus the axes and the −Y neighbourhood.
fn normals() -> Vec<DVec3> {
    let mut n = common::random_normals(64, 0x5eed_1234);
    n.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    n.push(DVec3::new(1e-4, -1.0, 0.0).normalize());
    n.push(DVec3::new(0.0, -1.0, 1e-6).normalize());
    n
}

/// The classic map against f64, relative to E's largest channel: measured
/// at most 3.5e-6 (studio; 8e-7 for the 1e6 sun and the clamped map). The
/// bound is that × 5.7 (another driver's f32 order; the row sums carry a
/// low part, so the error does not grow with the map's width).
const PREFILTER_BOUND: f64 = 2e-5;

/// Worst relative error per channel (relative to the largest channel of
/// the reference, so a dark channel next to a bright one is not a 0/0).
fn worst_error(env: &EnvMap, pass: &EnvIrradiancePass, gpu: &dirocc::gpu::Gpu) -> f64 {
    let env_gpu = EnvTables::upload(gpu, env).unwrap();
    let ns = normals();
    let input: Vec<[f32; 3]> = ns.iter().map(|n| [n.x as f32, n.y as f32, n.z as f32]).collect();
    let got = pass.probe(gpu, &env_gpu, &input).unwrap();
    let mut worst = 0.0f64;
    for (n, g) in input.iter().zip(&got) {
        // The reference sees the same (f32) normal the GPU saw.
        let r = irradiance_reference(env, DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64));
        let scale = r.max_element().max(1e-30);
        for c in 0..3 {
            assert!(g[c].is_finite(), "non-finite E at {n:?}");
            worst = worst.max((g[c] as f64 - r[c]).abs() / scale);
        }
    }
    worst
}

#[test]
fn prefilter_matches_f64_on_real_hdris() {
    let _l = common::lock();
    let gpu = common::gpu();
    let pass = EnvIrradiancePass::new(&gpu, &Shaders::embedded()).unwrap();
    for name in ["sky", "esplanade", "studio", "city", "venice", "apartment"] {
        let env = common::env_asset(name);
        let worst = worst_error(&env, &pass, &gpu);
        println!("{name}: worst relative error of E over {} normals: {worst:.2e}", normals().len());
        assert!(worst <= PREFILTER_BOUND, "{name}: {worst:e}");
    }
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn prefilter_hard_cases_stay_finite_and_exact() {
    let _l = common::lock();
    let gpu = common::gpu();
    let pass = EnvIrradiancePass::new(&gpu, &Shaders::embedded()).unwrap();
    // A single 1e6 texel (a sun half floats could not hold), on a dim sky.
    let (w, h) = (128u32, 64u32);
    let mut rgb = vec![[0.01f32; 3]; (w * h) as usize];
    rgb[(20 * w + 77) as usize] = [1e6, 5e5, 2e5];
    let sun = EnvMap::from_rgb("sun", w, h, &rgb).unwrap();
    assert!(worst_error(&sun, &pass, &gpu) <= PREFILTER_BOUND);
    // All-zero environment: E = 0 exactly, no NaN from 0/0.
    let black = EnvMap::constant(64, 32, [0.0; 3]);
    let env_gpu = EnvTables::upload(&gpu, &black).unwrap();
    let got = pass.probe(&gpu, &env_gpu, &[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]).unwrap();
    assert!(got.iter().all(|v| v.iter().all(|c| *c == 0.0)), "{got:?}");
    // NaN / Inf / negative texels are clamped by the loader before the GPU sees them.
    let mut rgb = vec![[1.0f32; 3]; (w * h) as usize];
    rgb[5] = [f32::NAN, 1.0, 1.0];
    rgb[6] = [f32::INFINITY, 1.0, 1.0];
    rgb[7] = [-50.0, 1.0, 1.0];
    let dirty = EnvMap::from_rgb("dirty", w, h, &rgb).unwrap();
    assert_eq!((dirty.clamp.non_finite, dirty.clamp.negative), (2, 1));
    assert!(worst_error(&dirty, &pass, &gpu) <= PREFILTER_BOUND);
    common::assert_no_validation_messages(&gpu);
}

/// The map as the resolve samples it (bilinear lat-long) against f64 at
/// random normals. The integral is exact (above); what remains is the
/// interpolation of a map whose sun makes E(n) kink at the sun's horizon.
#[test]
fn irradiance_map_lookup_error_is_bounded() {
    use dirocc::camera::Camera;
    use dirocc::passes::resolve::OutputQuantity;
    use dirocc::renderer::{RenderSettings, Renderer};
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let scene = dirocc::scene::Scene::default_scene();
    let camera = Camera::framing(glam::Vec3::splat(-1.0), glam::Vec3::splat(1.0));
    let settings = RenderSettings::new([8, 8], camera, OutputQuantity::Irradiance);
    // The classic map is what the baselines (and `none`) read.
    let core = dirocc::occlusion_core::CoreSettings { method: dirocc::occlusion::Method::None, ..Default::default() };
    let ns = normals();
    let input: Vec<[f32; 3]> = ns.iter().map(|n| [n.x as f32, n.y as f32, n.z as f32]).collect();
    let mut r = Renderer::new(&gpu, &shaders, &scene, &common::env_asset("city"), core, settings).unwrap();
    for name in ["city", "venice", "apartment", "sky", "esplanade", "studio"] {
        let env = common::env_asset(name);
        r.set_env(&env).unwrap();
        r.render_frame(false).unwrap();
        let got = r.sample_irradiance_map(&shaders, &input).unwrap();
        let (mut worst, mut sum) = (0.0f64, 0.0f64);
        for (n, g) in input.iter().zip(&got) {
            let e = irradiance_reference(&env, DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64));
            let scale = e.max_element().max(1e-30);
            let err = (0..3).map(|c| (g[c] as f64 - e[c]).abs() / scale).fold(0.0, f64::max);
            worst = worst.max(err);
            sum += err;
        }
        let mean = sum / input.len() as f64;
        println!("{name}: map lookup error over {} normals: max {worst:.2e}, mean {mean:.2e}", input.len());
        // Measured at 128x64 (pole-aligned rows): diffuse maps max ≤ 1.92e-3
        // (venice), mean ≤ 2.6e-4 (city); sun maps pay near the sun's
        // horizon, where E(n) kinks: max ≤ 2.82e-2, mean ≤ 1.92e-3
        // (esplanade), which light extraction takes out of the frame. The
        // map is bilinear in f32 on fixed normals, so the values move only
        // with a driver's sub-texel rounding: bounds 1.25× each.
        let sun = matches!(name, "sky" | "esplanade" | "studio");
        let (max_bound, mean_bound) =
            if sun { (1.25 * 2.82e-2, 1.25 * 1.92e-3) } else { (1.25 * 1.92e-3, 1.25 * 2.6e-4) };
        assert!(mean <= mean_bound && worst <= max_bound, "{name}: max {worst:e} mean {mean:e}");
    }
    common::assert_no_validation_messages(&gpu);
}
