//! The ray-traced reference against closed forms and the f64 quadrature:
//! a white furnace, a closed box, a wall's view factor, a wall under a sun
//! map, convergence, and convex geometry (every point sees its whole
//! hemisphere) against the f64 E(n), through the GPU G-buffer.

mod common;

use dirocc::env::{irradiance_reference, row_solid_angle, uv_to_direction, EnvMap};
use dirocc::reference::sampling::Pcg32;
use dirocc::reference::{luminance, trace_image, EnvSampler, Reference, SceneRays, Surface};
use dirocc::scene::{procedural, Instance, Mesh, Scene};
use glam::{DVec2, DVec3, Mat4, Vec3};
use std::f64::consts::PI;

fn quad(c: [Vec3; 4]) -> Vec<[Vec3; 3]> {
    vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
}

/// A wall in the plane x = d, 0 ≤ y ≤ h, |z| ≤ half_width.
fn wall(d: f32, h: f32, half_width: f32) -> Vec<[Vec3; 3]> {
    let w = half_width;
    quad([Vec3::new(d, 0.0, -w), Vec3::new(d, h, -w), Vec3::new(d, h, w), Vec3::new(d, 0.0, w)])
}

fn floor_point(x: f64, z: f64) -> Surface {
    Surface { position: DVec3::new(x, 0.0, z), normal: DVec3::Y }
}

fn estimate(rays: &SceneRays, env: &EnvMap, s: &Surface, spp: u32, seed: u64) -> dirocc::reference::Estimate {
    let sampler = EnvSampler::new(env);
    let reference = Reference { rays, env: &sampler };
    reference.irradiance(s, spp, &mut Pcg32::new(seed, 0)).0
}

fn assert_within(got: DVec3, se: DVec3, want: DVec3, slack: f64, what: &str) {
    for c in 0..3 {
        let tol = 4.5 * se[c] + slack * want[c].abs().max(1e-12);
        assert!((got[c] - want[c]).abs() <= tol, "{what}: channel {c}: got {got} ± {se}, want {want}");
    }
}

#[test]
fn furnace_open_plane_is_the_sky_radiance() {
    let l = DVec3::new(0.5, 1.0, 2.0);
    let env = EnvMap::constant(64, 32, [0.5, 1.0, 2.0]);
    let big = 1e3;
    let rays = SceneRays::from_triangles(&quad([
        Vec3::new(-big, 0.0, -big),
        Vec3::new(-big, 0.0, big),
        Vec3::new(big, 0.0, big),
        Vec3::new(big, 0.0, -big),
    ]));
    for (i, (x, z)) in [(0.0, 0.0), (3.5, -7.25), (-120.0, 40.0)].into_iter().enumerate() {
        let e = estimate(&rays, &env, &floor_point(x, z), 512, i as u64);
        assert_within(e.mean, e.stderr, l, 1e-9, "furnace");
        assert!(e.stderr.max_element() < 0.02 * l.max_element(), "{e:?}");
    }
}

#[test]
fn closed_box_is_black_under_a_sun() {
    let env = common::env_asset("sky");
    let b = procedural::box_mesh("box", Vec3::ZERO, Vec3::splat(1.0), procedural::Facing::Inward);
    let scene = Scene {
        name: "box".into(),
        meshes: vec![b],
        instances: vec![Instance { name: "box".into(), mesh: 0, transform: Mat4::IDENTITY, base_color: [1.0; 4] }],
        view: None,
        rig: Default::default(),
    };
    let rays = SceneRays::new(&scene);
    for n in [DVec3::Y, DVec3::NEG_Y, DVec3::new(0.3, 0.8, -0.52).normalize()] {
        let s = Surface { position: DVec3::new(0.1, -0.2, 0.3), normal: n };
        let e = estimate(&rays, &env, &s, 256, 7);
        assert_eq!(e.mean, DVec3::ZERO, "light inside a closed box for n = {n}");
    }
}

/// Floor point at distance d from an infinitely wide wall of height h under
/// a uniform sky: the wall's view factor is ½(1 − d/√(d² + h²)).
#[test]
fn wall_beside_a_point_blocks_its_view_factor() {
    let env = EnvMap::constant(128, 64, [1.0, 1.0, 1.0]);
    for (d, h) in [(1.0f64, 1.0f64), (0.5, 2.0), (2.0, 0.5), (0.1, 3.0)] {
        let rays = SceneRays::from_triangles(&wall(d as f32, h as f32, 4000.0));
        let e = estimate(&rays, &env, &floor_point(0.0, 0.0), 2048, 11);
        let open = 1.0 - 0.5 * (1.0 - d / (d * d + h * h).sqrt());
        assert_within(e.mean, e.stderr, DVec3::splat(open), 1e-4, &format!("wall d={d} h={h}"));
    }
}

/// Same wall under the sun map, against the exact integral of the
/// piecewise-constant map over the unblocked directions (each texel split
/// into 8×8 solid-angle cells so the wall's edge is resolved).
#[test]
fn wall_under_a_sun_matches_the_quadrature() {
    let env = common::env_asset("sky");
    let (d, h) = (1.0f64, 0.8f64);
    // Walls on the two sides facing the sun's azimuth and away from it.
    for side in [1.0f64, -1.0] {
        let tris: Vec<[Vec3; 3]> = wall(d as f32, h as f32, 4000.0)
            .into_iter()
            .map(|t| t.map(|v| Vec3::new(v.x * side as f32, v.y, v.z)))
            .collect();
        let rays = SceneRays::from_triangles(&tris);
        let blocked = |l: DVec3| {
            let lx = l.x * side;
            lx > 0.0 && d * l.y / lx < h
        };
        let want = quadrature(&env, DVec3::Y, blocked) / PI;
        let e = estimate(&rays, &env, &floor_point(0.0, 0.0), 4096, 5);
        assert_within(e.mean, e.stderr, want, 2e-3, &format!("wall on side {side}"));
    }
}

/// ∫ L(l) max(n·l, 0) [not blocked(l)] dl over the piecewise-constant map.
fn quadrature(env: &EnvMap, n: DVec3, blocked: impl Fn(DVec3) -> bool) -> DVec3 {
    const SUB: u32 = 8;
    let (w, h) = (env.width, env.height);
    let mut total = DVec3::ZERO;
    for y in 0..h {
        let d_omega = row_solid_angle(w, h, y) / (SUB * SUB) as f64;
        let (c0, c1) = ((y as f64 * PI / h as f64).cos(), ((y + 1) as f64 * PI / h as f64).cos());
        for x in 0..w {
            let t = env.texel(x, y);
            let radiance = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            if radiance == DVec3::ZERO {
                continue;
            }
            for j in 0..SUB {
                // Equal solid angle: cos θ uniform inside the texel.
                let cos_t = c0 + (c1 - c0) * (j as f64 + 0.5) / SUB as f64;
                let v = cos_t.clamp(-1.0, 1.0).acos() / PI;
                for i in 0..SUB {
                    let u = (x as f64 + (i as f64 + 0.5) / SUB as f64) / w as f64;
                    let l = uv_to_direction(DVec2::new(u, v));
                    let cos = n.dot(l);
                    if cos > 0.0 && !blocked(l) {
                        total += radiance * cos * d_omega;
                    }
                }
            }
        }
    }
    total
}

#[test]
fn four_times_the_samples_halve_the_error() {
    let env = common::env_asset("sky");
    let rays = SceneRays::from_triangles(&wall(0.7, 1.0, 100.0));
    let sampler = EnvSampler::new(&env);
    let reference = Reference { rays: &rays, env: &sampler };
    let mut ratios = Vec::new();
    for i in 0..24u64 {
        let s = floor_point(-0.1 * i as f64, 0.05 * i as f64);
        let lo = reference.irradiance(&s, 256, &mut Pcg32::new(100 + i, 0)).0;
        let hi = reference.irradiance(&s, 1024, &mut Pcg32::new(200 + i, 0)).0;
        ratios.push(luminance(hi.stderr) / luminance(lo.stderr));
        let combined = (luminance(lo.stderr).powi(2) + luminance(hi.stderr).powi(2)).sqrt();
        assert!((luminance(lo.mean) - luminance(hi.mean)).abs() < 5.0 * combined, "point {i}: {lo:?} vs {hi:?}");
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    assert!((0.44..0.56).contains(&mean), "stderr(4N)/stderr(N) = {mean} over {} points", ratios.len());
}

/// A UV sphere with flat facets: a convex polyhedron, so every point on it
/// sees its whole hemisphere.
fn faceted_sphere() -> Scene {
    let smooth = procedural::uv_sphere("ball", 0.5, 14, 9);
    let mut mesh = Mesh::empty("ball");
    for tri in smooth.indices.chunks_exact(3) {
        let p: [Vec3; 3] = std::array::from_fn(|k| Vec3::from(smooth.positions[tri[k] as usize]));
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        for v in p {
            mesh.indices.push(mesh.positions.len() as u32);
            mesh.positions.push(v.to_array());
            mesh.normals.push(n.to_array());
        }
    }
    let inst = Instance { name: "ball".into(), mesh: 0, transform: Mat4::IDENTITY, base_color: [1.0; 4] };
    Scene {
        name: "faceted sphere".into(),
        meshes: vec![mesh],
        instances: vec![inst],
        view: None,
        rig: Default::default(),
    }
}

/// Through the GPU G-buffer: on a convex object every pixel's reference is
/// the unoccluded E(n)/π of the f64 quadrature, per pixel and on average.
#[test]
fn convex_object_matches_the_f64_irradiance_at_every_pixel() {
    let _lock = common::lock();
    let gpu = common::gpu();
    let scene = faceted_sphere();
    for env_name in ["sky", "city"] {
        let env = common::env_asset(env_name);
        let mut args = dirocc::app::RenderArgs::default();
        (args.width, args.height) = (96, 64);
        args.eye = Some(Vec3::new(0.4, 0.9, 1.6));
        args.target = Some(Vec3::ZERO);
        let shaders = dirocc::shaders::Shaders::embedded();
        let loaded =
            dirocc::app::Loaded::still(gpu.clone(), shaders, scene.clone(), "faceted sphere".into(), env.clone());
        let gb = dirocc::app::reference_io::gbuffer(&loaded, &args).unwrap();
        common::assert_all_finite(&gb.position);
        let surfaces = dirocc::app::reference_io::surfaces_of(&gb);
        let covered = surfaces.iter().flatten().count();
        assert!(covered > 1000, "only {covered} pixels on the sphere");
        let rays = SceneRays::new(&scene);
        let sampler = EnvSampler::new(&env);
        let image = trace_image(&Reference { rays: &rays, env: &sampler }, &surfaces, 96, 64, 3, "test");
        common::assert_all_finite(&image.mean);
        common::assert_all_finite(&image.stderr);
        let (mut outliers, mut sum_diff, mut sum_var, mut sum_want) = (0, 0.0, 0.0, 0.0);
        for (i, s) in surfaces.iter().enumerate() {
            let m = image.mean[i];
            let Some(s) = s else {
                assert_eq!(m, [0.0; 4], "background pixel {i}");
                continue;
            };
            let want = irradiance_reference(&env, s.normal) / PI;
            let got = DVec3::new(m[0] as f64, m[1] as f64, m[2] as f64);
            let se =
                luminance(DVec3::new(image.stderr[i][0] as f64, image.stderr[i][1] as f64, image.stderr[i][2] as f64));
            let diff = luminance(got) - luminance(want);
            if diff.abs() > 4.5 * se + 1e-3 * luminance(want) {
                outliers += 1;
            }
            sum_diff += diff;
            sum_var += se * se;
            sum_want += luminance(want);
        }
        // Heavy-tailed sun samples: allow a few, never many.
        assert!(outliers * 200 <= covered, "{env_name}: {outliers} of {covered} pixels off by > 4.5 σ");
        let mean_se = sum_var.sqrt();
        assert!(sum_diff.abs() < 4.0 * mean_se + 1e-4 * sum_want, "{env_name}: total bias {sum_diff} vs σ {mean_se}");
    }
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn same_seed_same_image() {
    let env = common::env_asset("studio");
    let rays = SceneRays::from_triangles(&wall(0.3, 0.6, 10.0));
    let sampler = EnvSampler::new(&env);
    let reference = Reference { rays: &rays, env: &sampler };
    let surfaces: Vec<Option<Surface>> =
        (0..48).map(|i| (i % 5 != 0).then(|| floor_point(-0.02 * i as f64, 0.01 * i as f64))).collect();
    let a = trace_image(&reference, &surfaces, 8, 16, 9, "a");
    let b = trace_image(&reference, &surfaces, 8, 16, 9, "b");
    let c = trace_image(&reference, &surfaces, 8, 16, 10, "c");
    assert_eq!(a.mean, b.mean);
    assert_ne!(a.mean, c.mean);
}

/// The command end to end: files written, finite, alpha where the G-buffer
/// has geometry, error bars beside the image, a JSON summary.
#[test]
fn reference_command_writes_image_error_and_summary() {
    let _lock = common::lock();
    let out = common::temp_path("ref.exr");
    let cli = <dirocc::commands::Cli as clap::Parser>::parse_from([
        "dirocc",
        "reference",
        "--width",
        "48",
        "--height",
        "27",
        "--spp",
        "4",
        "--validate",
        "--out",
        out.to_str().unwrap(),
    ]);
    dirocc::commands::run(cli).unwrap();
    let read = |p: &std::path::Path| {
        let img = exr::prelude::read_first_rgba_layer_from_file(
            p,
            |res, _| vec![[0f32; 4]; res.width() * res.height()],
            |px: &mut Vec<[f32; 4]>, pos, (r, g, b, a): (f32, f32, f32, f32)| px[pos.y() * 48 + pos.x()] = [r, g, b, a],
        )
        .unwrap();
        img.layer_data.channel_data.pixels
    };
    let mean = read(&out);
    let err = read(&dirocc::app::reference_io::sibling(&out, "stderr.exr"));
    common::assert_all_finite(&mean);
    common::assert_all_finite(&err);
    let covered = mean.iter().filter(|p| p[3] == 1.0).count();
    assert!(covered > 48 * 27 / 3, "{covered} pixels on geometry");
    assert!(mean.iter().zip(&err).all(|(m, e)| m[3] == e[3] && m[..3].iter().all(|c| *c >= 0.0)));
    assert!(mean.iter().filter(|p| p[3] == 1.0).any(|p| p[1] > 0.0));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dirocc::app::reference_io::sibling(&out, "json")).unwrap())
            .unwrap();
    assert_eq!(json["spp"], 4);
    assert!(json["rays_per_second"].as_f64().unwrap() > 0.0);
    assert!(json["relative_mc_error"].as_f64().unwrap().is_finite());
}
