//! The radiance output (the default quantity) and the background under a
//! non-constant environment, end to end (lavapipe, validation on): a
//! procedural gradient sky written to EXR by the test and loaded back as a
//! user's map is, the default scene with every instance one known albedo,
//! one renderer drawing the same frame as irradiance and as radiance.
//! Every background pixel equals the map's bilinear lookup along its camera
//! ray (the f64 twin in tests/stage_io/sky.rs, per-pixel bound), in both
//! quantities bit for bit; every geometry pixel's radiance is the albedo
//! times its irradiance; every value is finite.

mod common;
mod stage_io;

use dirocc::camera::Camera;
use dirocc::env::{EnvMap, MIN_SIZE};
use dirocc::occlusion_core::CoreSettings;
use dirocc::passes::resolve::OutputQuantity;
use dirocc::reference::env_sampling::EnvSampler;
use dirocc::renderer::{RenderSettings, Renderer};
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use glam::Vec3;
use stage_io::sky::{background, EPS};
use std::f64::consts::PI;

const SIZE: [u32; 2] = [96, 64];
const ENV: [u32; 2] = [64, 32];
/// Exact unorm8 codes (204, 153, 51), so the G-buffer holds them as given.
const ALBEDO: [f32; 4] = [0.8, 0.6, 0.2, 1.0];

/// Bright at the zenith, dim at the nadir, and varying around the horizon
/// in every channel (no texel bright enough to be cut out as a light).
fn gradient() -> EnvMap {
    let rgb: Vec<[f32; 3]> = (0..ENV[1])
        .flat_map(|y| {
            (0..ENV[0]).map(move |x| {
                let v = (y as f64 + 0.5) / ENV[1] as f64;
                let phi = 2.0 * PI * (x as f64 + 0.5) / ENV[0] as f64;
                [0.3 + 1.5 * (1.0 - v), 0.8 + 0.5 * phi.sin() * (PI * v).sin(), 0.4 + 0.3 * (2.0 * phi).cos() + v]
                    .map(|c| c as f32)
            })
        })
        .collect();
    EnvMap::from_rgb("gradient", ENV[0], ENV[1], &rgb).unwrap()
}

#[test]
fn radiance_is_albedo_times_irradiance_and_the_sky_is_the_map() {
    let _l = common::lock();
    assert!(ENV[0] >= MIN_SIZE[0] && ENV[1] >= MIN_SIZE[1], "the map must load unrefined");
    let path = common::temp_path("gradient.exr");
    gradient().save_exr(&path).unwrap();
    let env = EnvMap::load_exr(&path).unwrap();
    assert_eq!([env.width, env.height], ENV);
    let mut scene = Scene::default_scene();
    for inst in &mut scene.instances {
        inst.base_color = ALBEDO;
    }
    let gpu = common::gpu();
    let camera =
        Camera { eye: Vec3::new(2.8, 2.3, 4.4), target: Vec3::new(0.0, 0.45, 0.2), up: Vec3::Y, fov_y_deg: 45.0 };
    let settings = RenderSettings::new(SIZE, camera, OutputQuantity::Irradiance);
    let core = CoreSettings { voxels: 64, ..CoreSettings::default() };
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), &scene, &env, core, settings).expect("renderer");
    assert!(r.lights().is_empty(), "the gradient holds no light: {}", r.light_reason());
    r.render_frame(true).unwrap();
    let irradiance = r.read_images().unwrap().hdr;
    r.settings.frame.output_quantity = OutputQuantity::Radiance;
    r.render_frame(true).unwrap();
    let radiance = r.read_images().unwrap().hdr;
    common::assert_all_finite(&irradiance);
    common::assert_all_finite(&radiance);
    common::assert_no_validation_messages(&gpu);

    let view = camera.view(SIZE);
    let nearest = EnvSampler::new(&env);
    let albedo = ALBEDO.map(|a| (a * 255.0).round() as f64 / 255.0);
    let (mut sky, mut geometry, mut worst_sky, mut share, mut worst_nearest, mut worst_ratio) =
        (0, 0, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut irradiance_sum = 0.0;
    for y in 0..SIZE[1] {
        for x in 0..SIZE[0] {
            let i = (y * SIZE[0] + x) as usize;
            let (irr, rad) = (irradiance[i], radiance[i]);
            assert_eq!(irr[3], rad[3], "pixel ({x}, {y}): alpha differs between the quantities");
            if rad[3] == 0.0 {
                sky += 1;
                // The sky does not depend on the quantity.
                assert_eq!(irr.map(f32::to_bits), rad.map(f32::to_bits), "pixel ({x}, {y}): sky differs");
                let (want, bound) = background(&env.texels, ENV, &view, SIZE, [x, y]);
                for c in 0..3 {
                    let d = (rad[c] as f64 - want[c]).abs();
                    assert!(
                        d <= bound[c],
                        "sky pixel ({x}, {y}) ch {c}: GPU {} vs twin {} (bound {:.2e})",
                        rad[c],
                        want[c],
                        bound[c]
                    );
                    worst_sky = worst_sky.max(d);
                    share = share.max(d / bound[c]);
                }
                // The reference's nearest-texel lookup (design.md §3: "lookups
                // are nearest"), for the record: the resolve's sampler is bilinear.
                let ray = stage_io::sky::camera_ray(&view, SIZE, [x, y]).normalize();
                let n = nearest.radiance(ray);
                worst_nearest = worst_nearest.max((0..3).map(|c| (rad[c] as f64 - n[c]).abs()).fold(0.0, f64::max));
            } else {
                assert_eq!(rad[3], 1.0, "pixel ({x}, {y}): alpha on geometry");
                geometry += 1;
                irradiance_sum += irr[0] as f64;
                // radiance = (a/π)·E and irradiance = E/π from the same E in
                // f32: the unorm8 albedo's conversion, a/π, the two products
                // and E/π each round by 1 ulp: 5·2^-24 of the value.
                for c in 0..3 {
                    let want = albedo[c] * irr[c] as f64;
                    let d = (rad[c] as f64 - want).abs();
                    let bound = 5.0 * EPS * want.abs();
                    assert!(d <= bound, "pixel ({x}, {y}) ch {c}: radiance {} vs albedo × irradiance {want}", rad[c]);
                    worst_ratio = worst_ratio.max(d / want.abs().max(1e-30));
                }
            }
        }
    }
    println!(
        "sky: {sky} pixels, worst |GPU − bilinear twin| {worst_sky:.2e} ({share:.3} of its bound), \
         against the nearest texel {worst_nearest:.2e}; geometry: {geometry} pixels, worst relative \
         |radiance − albedo × irradiance| {worst_ratio:.2e} (bound 5 × 2^-24 = {:.2e})",
        5.0 * EPS
    );
    assert!(sky >= 500 && geometry >= 2000, "sky {sky}, geometry {geometry}");
    // The checks above hold for any E, E ≡ 0 too; the irradiance itself is
    // the resolve twin's (tests/resolve_twin.rs). Here only that it is
    // there: measured 1.048 (red E/π over the geometry); bound: half.
    let mean_irradiance = irradiance_sum / geometry as f64;
    println!("geometry: mean E/π (red) {mean_irradiance:.4}");
    assert!(mean_irradiance >= 0.5 * 1.048, "the geometry's mean E/π is {mean_irradiance}");
}
