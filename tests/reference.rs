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

/// |got − want| ≤ 4.5 σ + slack·|want| per channel. 4.5 σ two-sided
/// Gaussian: a false alarm with probability 6.8e-6 per channel; the callers
/// make 9 (furnace), 12 (wall) and 6 (sun wall) comparisons, 1.8e-4 in all.
/// `slack` carries the systematic part each caller derives.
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
        // The standard error the estimator must have here. Under a constant
        // map the env strategy's pdf is 1/(4π) and the cosine one's c/π
        // (c = n·l); power heuristic w_env = 1/(1 + 16c²). One sample is
        // L·(X + Y): X = [c > 0]·4c/(1 + 16c²), c uniform in [−1, 1] (the
        // env direction), and Y = 16c²/(1 + 16c²), c² uniform in [0, 1]
        // (the cosine direction); E[X + Y] = 1 and, integrated numerically,
        // Var = 0.06427: σ₁ = 0.2535 L, σ₁/√512 = 0.01120 L. Not zero: MIS
        // of two strategies is not the zero-variance cosine estimator.
        // Measured 0.01057, 0.01095, 0.01080 (× L, each channel) at the
        // three points. The estimate's own spread is √((κ − 1)/(4N)) = 3.6 %
        // (kurtosis κ = 3.62, sampled); ± 20 % is 5.6 of those, and fails an
        // estimator with zero or doubled variance.
        let expected = 0.2535 / 512f64.sqrt();
        for c in 0..3 {
            let ratio = e.stderr[c] / (expected * l[c]);
            assert!((ratio - 1.0).abs() < 0.2, "furnace stderr {} vs derived {}: {e:?}", e.stderr[c], expected * l[c]);
        }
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
/// a uniform sky: the wall's view factor is ½(1 − d/√(d² + h²)). The rays
/// start `rays.offset` above the point (1e-5 of the scene's diagonal: 0.08
/// for the 8000-wide wall), which sees the wall above it, h − offset high:
/// the view factor there is the exact expectation (it shifts the open share
/// by up to 0.014 at d = h = 1, 1.8 σ of the estimate).
#[test]
fn wall_beside_a_point_blocks_its_view_factor() {
    let env = EnvMap::constant(128, 64, [1.0, 1.0, 1.0]);
    for (d, h) in [(1.0f64, 1.0f64), (0.5, 2.0), (2.0, 0.5), (0.1, 3.0)] {
        let rays = SceneRays::from_triangles(&wall(d as f32, h as f32, 4000.0));
        let e = estimate(&rays, &env, &floor_point(0.0, 0.0), 2048, 11);
        let he = h - rays.offset;
        let open = 1.0 - 0.5 * (1.0 - d / (d * d + he * he).sqrt());
        // Slack: the wall's missing ends |z| > W (W = 4000) subtend a
        // projected solid angle ∫∫ y·d/(π r⁴) ≈ d h²/(3π W³) ≤ 1.5e-12 here;
        // f32 wall corners and ray directions (6e-8 relative) move the edge
        // by ~6e-8 of the view factor. 1e-6 is 15 × the larger. Measured
        // |got − open| = 0.0135, 0.0077, 0.0120, 1.2e-4: 1.7, 0.8, 2.1 and
        // 0.01 σ, noise.
        assert_within(e.mean, e.stderr, DVec3::splat(open), 1e-6, &format!("wall d={d} h={h}"));
    }
}

/// Same wall under the sun map, against the exact integral of the
/// piecewise-constant map over the unblocked directions (each texel split
/// into 8×8 solid-angle cells so the wall's edge is resolved), seen from
/// where the rays start, `rays.offset` above the floor (as in the view
/// factor test: 0.3 % to 0.6 % of E here).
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
        let he = h - rays.offset;
        let blocked = |l: DVec3| {
            let lx = l.x * side;
            lx > 0.0 && d * l.y / lx < he
        };
        let want = quadrature(&env, DVec3::Y, blocked) / PI;
        let e = estimate(&rays, &env, &floor_point(0.0, 0.0), 4096, 5);
        // Slack: the quadrature's sub-cell error. Against 32×32 cells per
        // texel, 8×8 differs by at most 7.6e-7 of E (measured, both sides,
        // every channel); the edge's misclassified cells fall as 1/SUB, so
        // the 8×8 error is about 4/3 of that: 1.0e-6, × 3 → 3e-6. Measured
        // |got − want| ≤ 0.37 σ.
        assert_within(e.mean, e.stderr, want, 3e-6, &format!("wall on side {side}"));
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
        // 5 σ two-sided Gaussian: 5.7e-7 per point, 1.4e-5 over the 24.
        assert!((luminance(lo.mean) - luminance(hi.mean)).abs() < 5.0 * combined, "point {i}: {lo:?} vs {hi:?}");
    }
    let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
    // Equal per-sample variance: the ratio's expectation is ½ (its Jensen
    // bias, ½·(κ − 1)/(4·256), is 2e-4 at the spread below). Measured: mean
    // 0.5039, spread of one point's ratio 0.0117, so of the mean over 24
    // points 0.0024. Bound ± 4.5 × (1.5 × 0.0024) = ± 0.016: 4.5 σ (6.8e-6
    // two-sided) with σ 1.5 × its measured value (the spread is itself
    // estimated from 24 points, ± 15 %, and sun samples are heavy-tailed).
    assert!((0.484..0.516).contains(&mean), "stderr(4N)/stderr(N) = {mean} over {} points", ratios.len());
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
            // 4.5 σ two-sided Gaussian: 6.8e-6 per pixel, 0.009 expected
            // false outliers over the 1386 pixels.
            if diff.abs() > 4.5 * se + 1e-3 * luminance(want) {
                outliers += 1;
            }
            sum_diff += diff;
            sum_var += se * se;
            sum_want += luminance(want);
        }
        // Measured 0 of 1386 pixels on both maps. The sun's samples are
        // heavy-tailed: beyond 4 σ the sky map has 3 pixels where a Gaussian
        // expects 0.09 (city: 0), so a few beyond 4.5 σ are what another
        // G-buffer's normals may give; bound 3, that measured tail count.
        assert!(outliers <= 3, "{env_name}: {outliers} of {covered} pixels off by > 4.5 σ");
        let mean_se = sum_var.sqrt();
        // 4 σ two-sided Gaussian: 6.3e-5 per map, 1.3e-4 over the two.
        // Measured 1.7 σ (sky) and 0.01 σ (city).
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
