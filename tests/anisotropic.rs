//! The anisotropic voxel pyramid (`--voxel-mips anisotropic`, lavapipe,
//! validation on): its levels against the CPU construction, closed rooms
//! that must let in no sky, and thin pillars against the ray-traced truth,
//! each beside the isotropic pyramid.

mod common;

use common::directional::Base;
use common::{correlation, scene_of, traced_ao};
use dirocc::camera::Camera;
use dirocc::env::EnvMap;
use dirocc::occlusion::Method;
use dirocc::occlusion_core::CoreSettings;
use dirocc::passes::resolve::OutputQuantity;
use dirocc::reference::sampling::Pcg32;
use dirocc::reference::SceneRays;
use dirocc::renderer::voxelizer::{directional_from_coverage_on_gpu, directional_on_gpu};
use dirocc::renderer::{RenderSettings, Renderer, TraceCapture};
use dirocc::scene::procedural::{box_mesh, quad_grid, Facing};
use dirocc::scene::{Mesh, Scene};
use dirocc::shaders::Shaders;
use dirocc::voxel::coverage::level0_f64;
use dirocc::voxel::directional::voxel_depth;
use dirocc::voxel::VoxelMips;
use glam::{DVec3, Vec2, Vec3};

/// A 2^-bits share of voxels set, xorshift-random.
fn random_grid(r: u32, one_in: u64, seed: u64) -> Vec<u8> {
    let mut s = seed;
    (0..r * r * r)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s.is_multiple_of(one_in) as u8
        })
        .collect()
}

/// Voxels where `keep(x, y, z)`.
fn grid_of(r: u32, keep: impl Fn(u32, u32, u32) -> bool) -> Vec<u8> {
    let mut v = Vec::with_capacity((r * r * r) as usize);
    for z in 0..r {
        for y in 0..r {
            for x in 0..r {
                v.push(keep(x, y, z) as u8);
            }
        }
    }
    v
}

/// The GPU's levels for `occupancy`, held to the f64 construction
/// (`common::directional::check_levels_f64`).
fn check_levels(gpu: &dirocc::gpu::Gpu, name: &str, occupancy: &[u8], r: u32, depth: f32) -> Vec<Vec<[f32; 3]>> {
    let (levels, _) = directional_on_gpu(gpu, &Shaders::embedded(), occupancy, r, depth).expect("directional mips");
    common::directional::check_levels_f64(name, Base::Occupancy(occupancy, depth), r, &levels);
    levels
}

#[test]
fn directional_levels_match_the_cpu_construction() {
    let _l = common::lock();
    let gpu = common::gpu();
    for (r, one_in, seed) in [(32, 3, 1u64), (32, 17, 2), (64, 2, 3), (64, 40, 4)] {
        for depth in [voxel_depth(0.0), 0.5, 2.0] {
            check_levels(&gpu, &format!("random {r}³ 1/{one_in}"), &random_grid(r, one_in, seed), r, depth);
        }
    }
    // Walls one voxel thick along each axis, at even and odd offsets.
    for axis in 0..3usize {
        for at in [0u32, 5, 6, 31] {
            for depth in [voxel_depth(0.0), 0.5] {
                let occ = grid_of(32, |x, y, z| [x, y, z][axis] == at);
                let levels = check_levels(&gpu, &format!("wall ⟂ axis {axis} at {at}"), &occ, 32, depth);
                for (k, level) in levels.iter().enumerate() {
                    let side = 32u32 >> (k + 1);
                    let cell = (2u32 << k) as f32;
                    // Face-on: every cell the wall passes through keeps the
                    // voxel's depth across it (opacity 1 − e^−64 = 1 when opaque).
                    for (i, p) in level.iter().enumerate() {
                        let c = [i as u32 % side, i as u32 / side % side, i as u32 / (side * side)];
                        let want = if c[axis] == at >> (k + 1) { depth } else { 0.0 };
                        let got = p[axis] * cell;
                        // An f16 store may round either way: 2^−10 ≈ 1e-3 of the value.
                        assert!(
                            (got - want).abs() <= want * 1e-3,
                            "wall {axis} at {at}, level {}, {c:?}: {got}",
                            k + 1
                        );
                    }
                    // Edge-on at level 1 the wall covers half the cross-section:
                    // transmittance ½ (1 + e^−2depth) across the cell.
                    if k == 0 {
                        let want = -((1.0 + (-2.0 * depth as f64).exp()) / 2.0).ln();
                        for other in (0..3).filter(|&o| o != axis) {
                            let got = level.iter().map(|p| p[other] as f64 * 2.0).fold(0.0, f64::max);
                            // f16 either way (2^−10) and f32 exp/log (as below, 4e-5).
                            assert!(
                                (got - want).abs() <= want * 0.5f64.powi(10) + 4e-5,
                                "edge-on level 1: {got} vs {want}"
                            );
                        }
                    }
                }
                if depth == voxel_depth(0.0) && at == 5 {
                    let edge: Vec<String> = levels
                        .iter()
                        .enumerate()
                        .map(|(k, l)| {
                            let cell = (2u32 << k) as f64;
                            let tau = l.iter().map(|p| p[(axis + 1) % 3] as f64 * cell).fold(0.0, f64::max);
                            format!("L{} {:.3} (coverage {:.3})", k + 1, 1.0 - (-tau).exp(), 0.5f64.powi(k as i32 + 1))
                        })
                        .collect();
                    println!("wall ⟂ {axis} edge-on opacity: {}", edge.join(", "));
                }
            }
        }
    }
    common::assert_no_validation_messages(&gpu);
}

/// A packed coverage texel: faces covered along x, y, z and the facing bits
/// (bit 2a: a piece faced + along axis a, 2a + 1: −).
fn texel(c: [f64; 3], facing: u32) -> u32 {
    let s = dirocc::passes::voxelize::COVERAGE_SCALE as f64;
    let f = c.map(|v| (v * s).round() as u32);
    f[0] | f[1] << 8 | f[2] << 16 | facing << 24
}

/// Level 0 from coverage on the GPU (`voxel_mips_directional_first.comp`)
/// against its f64 twin (src/voxel/coverage.rs: `level0_f64`), on random
/// texels and on a room's inside corner and a box's outside edge; and the
/// levels above against the f64 construction from that level 0.
#[test]
fn level_zero_from_coverage_matches_the_cpu_and_closes_inside_corners() {
    let _l = common::lock();
    let gpu = common::gpu();
    let r = 16usize;
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut random = vec![0u32; r * r * r];
    for t in random.iter_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        // Half the texels empty; the others any sums (up to 3.98 faces) and facings.
        if s.is_multiple_of(2) {
            *t = ((s >> 8) as u32 & 0x00ff_ffff) | (((s >> 40) as u32 & 63) << 24);
        }
    }
    // An inside corner at voxel (8, 4, 8): wall A at x = 8.375 facing −x
    // over z ≤ 8.625, wall B at z = 8.625 facing −z over x ≤ 8.375 (a room
    // at x < 8.375, z < 8.625), each going on into its neighbour towards the
    // other's front. An outside edge at (3, 4, 3): a box at x < 3.25,
    // y < 4.625, its top facing +y and its side facing +x.
    let at = |x: usize, y: usize, z: usize| (z * r + y) * r + x;
    let (xm, zm) = (1 << 1, 1 << 5);
    let mut corners = vec![0u32; r * r * r];
    corners[at(8, 4, 8)] = texel([0.625, 0.0, 0.375], xm | zm);
    corners[at(8, 4, 7)] = texel([1.0, 0.0, 0.0], xm);
    corners[at(7, 4, 8)] = texel([0.0, 0.0, 1.0], zm);
    let (xp, yp) = (1 << 0, 1 << 2);
    corners[at(3, 4, 3)] = texel([0.625, 0.25, 0.0], xp | yp);
    corners[at(2, 4, 3)] = texel([0.0, 1.0, 0.0], yp);
    corners[at(3, 3, 3)] = texel([1.0, 0.0, 0.0], xp);
    for (name, packed) in [("random", &random), ("corners", &corners)] {
        for depth in [voxel_depth(0.0), 4.0] {
            let (levels, _) = directional_from_coverage_on_gpu(&gpu, &Shaders::embedded(), packed, r as u32, depth)
                .expect("directional mips");
            let want = level0_f64(packed, r, depth as f64);
            // An f16 store rounds either way (2^−10 of the value); f32 exp and
            // log add at most 4e-5 in depth (tests/common/directional.rs).
            for (i, (g, w)) in levels[0].iter().zip(&want).enumerate() {
                for a in 0..3 {
                    let d = (g[a] as f64 - w[a]).abs();
                    assert!(
                        d <= w[a] * 0.5f64.powi(10) + 4e-5,
                        "{name} σ {depth}: texel {i} axis {a}: {} vs {}",
                        g[a],
                        w[a]
                    );
                }
            }
            common::directional::check_levels_f64(name, Base::Stored(&levels[0]), r as u32, &levels[1..]);
            if name == "corners" {
                // Closed: the depth of a whole voxel along x and z.
                let inside = levels[0][at(8, 4, 8)];
                let f16 = |want: f32| want * 0.5f32.powi(10) + 4e-5;
                assert!(
                    (inside[0] - depth).abs() <= f16(depth) && (inside[2] - depth).abs() <= f16(depth),
                    "{inside:?}"
                );
                // Open: the edge's partial coverage along x, 1 − ⅝(1 − e^−σ).
                let edge = levels[0][at(3, 4, 3)];
                let want = -(1.0 - 0.625 * (1.0 - (-depth as f64).exp())).ln();
                assert!(
                    (edge[0] as f64 - want).abs() <= want * 0.5f64.powi(10) + 4e-5,
                    "outside edge along x: {} vs {want}",
                    edge[0]
                );
            }
        }
    }
    common::assert_no_validation_messages(&gpu);
}

fn settings_at(
    size: [u32; 2],
    eye: Vec3,
    target: Vec3,
    mips: VoxelMips,
    voxels: u32,
    density: f32,
) -> (CoreSettings, RenderSettings) {
    let cam = Camera { eye, target, up: Vec3::Y, fov_y_deg: 60.0 };
    let mut s = RenderSettings::new(size, cam, OutputQuantity::Irradiance);
    s.frame.cone_density = Some(density);
    (CoreSettings { method: Method::Ao, voxels, voxel_mips: mips, ..CoreSettings::default() }, s)
}

/// The density each pyramid is run at by default.
fn default_density(mips: VoxelMips) -> f32 {
    dirocc::occlusion::TraceParams::default_for(mips).density
}

struct Rendered {
    hdr: Vec<[f32; 4]>,
    capture: TraceCapture,
}

fn render(scene: &Scene, env: &EnvMap, (c, mut s): (CoreSettings, RenderSettings)) -> Rendered {
    let gpu = common::gpu();
    s.capture = true;
    let mut r = Renderer::new(&gpu, &Shaders::embedded(), scene, env, c, s).expect("renderer");
    r.render_frame(true).expect("frame");
    let hdr = r.read_images().unwrap().hdr;
    let capture = r.read_capture().unwrap();
    common::assert_all_finite(&hdr);
    common::assert_all_finite(&capture.trace_visibility);
    common::assert_no_validation_messages(&gpu);
    Rendered { hdr, capture }
}

/// Closed rooms seen from inside under a uniform sky of radiance 1: the
/// truth is E = 0 everywhere. Isotropic values are printed for comparison.
#[test]
fn closed_rooms_let_in_no_sky() {
    let _l = common::lock();
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    // The small room of tests/occlusion.rs: six nested shells (walls ~3 voxels at 64³).
    let shells: Vec<(Mesh, Vec3)> = (0..6)
        .map(|k| (box_mesh("room", Vec3::ZERO, Vec3::splat(1.0 + 0.02 * k as f32), Facing::Inward), Vec3::ZERO))
        .collect();
    // A 4 × 2 × 4 m room of single quads, and a 6 × 3 × 8 m one of 10 cm slabs.
    let quads = scene_of(vec![(
        box_mesh("room", Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 1.0, 2.0), Facing::Inward),
        Vec3::ZERO,
    )]);
    let (hx, hy, hz, t) = (3.0, 1.5, 4.0, 0.05);
    let slab = |c: Vec3, h: Vec3| (box_mesh("slab", c, h, Facing::Outward), Vec3::ZERO);
    let slabs = vec![
        slab(Vec3::new(0.0, -t, 0.0), Vec3::new(hx + t, t, hz + t)),
        slab(Vec3::new(0.0, 2.0 * hy + t, 0.0), Vec3::new(hx + t, t, hz + t)),
        slab(Vec3::new(-hx - t, hy, 0.0), Vec3::new(t, hy + 2.0 * t, hz + t)),
        slab(Vec3::new(hx + t, hy, 0.0), Vec3::new(t, hy + 2.0 * t, hz + t)),
        slab(Vec3::new(0.0, hy, -hz - t), Vec3::new(hx + 2.0 * t, hy + 2.0 * t, t)),
        slab(Vec3::new(0.0, hy, hz + t), Vec3::new(hx + 2.0 * t, hy + 2.0 * t, t)),
    ];
    let rooms = [
        ("small shells 2 m, 64³", scene_of(shells), Vec3::new(0.5, 0.3, 0.6), Vec3::new(-0.8, -0.6, -0.9), 64),
        ("single quads 4×2×4 m, 256³", quads.clone(), Vec3::new(0.9, 1.2, 1.1), Vec3::new(-1.5, 0.3, -1.6), 256),
        ("single quads 4×2×4 m, 128³", quads, Vec3::new(-1.2, 0.6, 0.8), Vec3::new(1.8, 1.7, -1.9), 128),
        ("10 cm slabs 6×3×8 m, 256³", scene_of(slabs), Vec3::new(1.5, 1.0, 2.5), Vec3::new(-2.9, 0.4, -3.9), 256),
    ];
    for (name, scene, eye, target, voxels) in &rooms {
        // Isotropic at its default σ; anisotropic at its default σ and with
        // opaque voxels (σ = 0).
        let runs = [
            (VoxelMips::Isotropic, default_density(VoxelMips::Isotropic)),
            (VoxelMips::Anisotropic, default_density(VoxelMips::Anisotropic)),
            (VoxelMips::Anisotropic, 0.0),
        ];
        let mut leak = Vec::new();
        for (mips, density) in runs {
            let f = render(scene, &env, settings_at([96, 64], *eye, *target, mips, *voxels, density));
            let geometry: Vec<&[f32; 4]> = f.hdr.iter().filter(|p| p[3] == 1.0).collect();
            assert_eq!(geometry.len(), 96 * 64, "{name}: the camera sees only walls");
            let max = geometry.iter().flat_map(|p| p[..3].iter()).fold(0.0f32, |m, v| m.max(*v)) as f64;
            let mean = geometry.iter().map(|p| p[0] as f64).sum::<f64>() / geometry.len() as f64;
            println!("closed room {name}, {mips:?} σ = {density}: E/(πL) mean {mean:.4}, max {max:.4}");
            leak.push((mean, max));
        }
        let [(iso, _), (aniso, _), (opaque, opaque_max)] = leak[..] else { unreachable!() };
        // Measured (mean, max) with level 0 from the face coverage: opaque
        // voxels ≤ 0.67 %, ≤ 6.0 % (the 10 cm slab room, whose worst pixels
        // lie near its corners: two slabs' faces there cover parts of a
        // voxel's faces, which the inside-corner rule closes only where each
        // surface goes on in front of the other); the default σ = 4 lets in
        // ≤ 1.31 % (single quads at 128³; e^−4 per wall crossed), ≤ 0.070 of
        // what the isotropic pyramid does (which lets in ≥ 4.3 %). Bounds:
        // 1.25× those. A tracer that returns V ≡ 0 passes all three: the
        // open room below is their control.
        assert!(opaque <= 0.0085 && opaque_max <= 0.075, "{name}: opaque voxels let in {opaque} (worst {opaque_max})");
        assert!(aniso <= 0.0165, "{name}: the anisotropic pyramid lets in {aniso} of the sky");
        assert!(aniso <= 1.25 * 0.070 * iso, "{name}: anisotropic {aniso} against isotropic {iso}");
    }
}

/// The control the closed rooms need (a tracer that returns V ≡ 0 passes
/// them): the 4 × 2 × 4 m room of single quads with its ceiling taken
/// away, under the same sky, at the default settings. Its walls and floor
/// see the sky through the opening, and the traced AO at the trace pixels
/// must follow the ray-traced AO there.
#[test]
fn the_quad_room_without_its_ceiling_lets_in_what_the_truth_does() {
    let _l = common::lock();
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    let mut room = box_mesh("room", Vec3::new(0.0, 1.0, 0.0), Vec3::new(2.0, 1.0, 2.0), Facing::Inward);
    let ceiling = |t: &[u32]| t.iter().all(|&i| room.positions[i as usize][1] == 2.0);
    room.indices = room.indices.chunks(3).filter(|t| !ceiling(t)).flatten().copied().collect();
    let scene = scene_of(vec![(room, Vec3::ZERO)]);
    let rays = SceneRays::new(&scene);
    let mips = VoxelMips::Anisotropic;
    let settings = settings_at([96, 64], Vec3::new(0.9, 1.2, 1.1), Vec3::new(-1.5, 0.3, -1.6), mips, 128, 4.0);
    assert_eq!(default_density(mips), 4.0, "the control runs at the default σ");
    let c = render(&scene, &env, settings).capture;
    let mut rng = Pcg32::new(9, 1);
    let (mut got, mut truth) = (Vec::new(), Vec::new());
    for (i, pw) in c.trace_position.iter().enumerate().step_by(5).filter(|(_, pw)| pw[3] > 0.5) {
        let n = c.trace_normal[i];
        let p = DVec3::new(pw[0] as f64, pw[1] as f64, pw[2] as f64);
        let n = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize();
        truth.push(traced_ao(&rays, p, n, 1024, &mut rng));
        got.push(c.trace_visibility[i][0] as f64);
    }
    let count = got.len() as f64;
    let bias = got.iter().zip(&truth).map(|(g, t)| g - t).sum::<f64>() / count;
    let mean_truth = truth.iter().sum::<f64>() / count;
    let r = correlation(&got, &truth);
    println!("open room: {count} points, mean truth {mean_truth:.4}, bias {bias:+.4}, correlation {r:.4}");
    // Measured: 299 points, mean truth 0.383, bias −0.079 (the tracer's dark
    // bias, issue 27), correlation 0.882. V ≡ 0 is −0.383 off and V ≡ 1
    // +0.617. Bounds: half the points, 1.25× the bias, 0.9× the correlation.
    assert!(count >= 150.0 && mean_truth > 0.1, "{count} points seeing {mean_truth} of the sky: no control");
    assert!(bias.abs() <= 1.25 * 0.079, "the traced AO is off the truth by {bias:+} on average");
    assert!(r >= 0.9 * 0.882, "the traced AO does not follow the truth (correlation {r})");
}

/// A floor beside a row of thin pillars (2 cm square, 1.2 m tall, 12 cm
/// apart) under a uniform sky: cone-traced AO on the floor in front of the
/// row against ray-traced AO at the same points, for both pyramids.
#[test]
fn thin_pillars_against_the_ray_traced_truth() {
    let _l = common::lock();
    let env = EnvMap::constant(64, 32, [1.0; 3]);
    let mut parts = vec![(quad_grid("floor", Vec2::splat(6.0), [4, 4]), Vec3::ZERO)];
    for k in -10..=10 {
        let pillar = box_mesh("pillar", Vec3::new(0.0, 0.6, 0.0), Vec3::new(0.01, 0.6, 0.01), Facing::Outward);
        parts.push((pillar, Vec3::new(0.12 * k as f32, 0.0, 0.0)));
    }
    let scene = scene_of(parts);
    let rays = SceneRays::new(&scene);
    let (eye, target) = (Vec3::new(0.2, 1.0, 1.6), Vec3::new(0.0, 0.0, 0.3));
    let mut errors = Vec::new();
    let scan: Vec<(VoxelMips, f32)> = match std::env::var("PILLAR_SCAN") {
        Ok(_) => [VoxelMips::Isotropic, VoxelMips::Anisotropic]
            .into_iter()
            .flat_map(|m| [0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0].map(|d| (m, d)))
            .collect(),
        Err(_) => vec![
            (VoxelMips::Isotropic, default_density(VoxelMips::Isotropic)),
            (VoxelMips::Anisotropic, default_density(VoxelMips::Anisotropic)),
        ],
    };
    for (mips, density) in scan {
        let f = render(&scene, &env, settings_at([128, 96], eye, target, mips, 128, density));
        let c = &f.capture;
        let mut rng = Pcg32::new(5, 1);
        let (mut sum_abs, mut bias, mut count, mut occluded) = (0.0, 0.0, 0, 0);
        let (mut got_all, mut truth_all) = (Vec::new(), Vec::new());
        for (i, pw) in c.trace_position.iter().enumerate().step_by(3) {
            let n = c.trace_normal[i];
            let (p, n) = (
                DVec3::new(pw[0] as f64, pw[1] as f64, pw[2] as f64),
                DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64),
            );
            // Floor points 5 to 60 cm in front of the row, inside it sideways.
            if pw[3] < 0.5 || n.y < 0.99 || p.y.abs() > 1e-3 || !(0.05..0.6).contains(&p.z) || p.x.abs() > 1.0 {
                continue;
            }
            let truth = traced_ao(&rays, p, n.normalize(), 2048, &mut rng);
            let got = c.trace_visibility[i][0] as f64;
            sum_abs += (got - truth).abs();
            bias += got - truth;
            count += 1;
            occluded += (truth < 0.9) as usize;
            got_all.push(got);
            truth_all.push(truth);
        }
        assert!(count >= 100 && occluded >= 50, "{mips:?}: {count} floor samples, {occluded} occluded");
        let (mean_abs, bias) = (sum_abs / count as f64, bias / count as f64);
        let r = correlation(&got_all, &truth_all);
        println!(
            "pillars {mips:?} (σ = {density}): {count} points, mean |AO − truth| {mean_abs:.4}, bias {bias:+.4}, \
             correlation {r:.4}"
        );
        // The error bounds below cannot tell a tracer that misses the pillars
        // (V ≡ 1 is 0.106 from the truth here, inside them); the correlation
        // can: measured 0.972 (isotropic) and 0.973 (anisotropic), a constant
        // has none (NaN fails too). Bound: 0.9, 0.93× the measured.
        assert!(r >= 0.9, "{mips:?}: the traced AO does not follow the truth (correlation {r})");
        errors.push(mean_abs);
    }
    let closer = if errors[1] < errors[0] { "anisotropic" } else { "isotropic" };
    println!("pillars: the {closer} pyramid is closer to the truth ({:.4} vs {:.4})", errors[0], errors[1]);
    // Measured 0.177 (isotropic, σ = 0.5) and 0.258 (anisotropic, σ = 4),
    // both dark (bias = −error: issue 27):
    // pillars under half a voxel (2 cm in 4.7 cm voxels) are filled whole by
    // the conservative voxelization, and a low σ is what thins them; the
    // sweep's 256³ pillars scene ranks the pyramids the other way (README).
    // Tolerance: measured × 1.4.
    assert!(errors[0] <= 0.25, "isotropic pillars off by {}", errors[0]);
    assert!(errors[1] <= 0.36, "anisotropic pillars off by {}", errors[1]);
}
