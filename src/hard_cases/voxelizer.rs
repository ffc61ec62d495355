//! The GPU voxelizer against the exact f64 set (`voxel::twin`), both
//! ways (`voxel::compare`): no exact voxel missed, no voxel set more than
//! two voxels from the exact set, few more than one, and a bounded
//! overestimate; mips are the integer average of the level below.

use super::{Case, Check, Ctx};
use crate::error::Result;
use crate::passes::voxelize::VoxelizerChoice;
use crate::renderer::voxelizer::voxelize_on_gpu;
use crate::scene::procedural::{box_mesh, scene_of, triangle_soup, uv_sphere, Facing};
use crate::scene::Scene;
use crate::voxel::compare::compare;
use crate::voxel::twin::{mip_down, voxelize};
use crate::voxel::VoxelGrid;
use glam::{Mat4, Quat, Vec3};

const AREA: &str = "voxelizer";

/// Tilts of the thin wall about +X, degrees: axis-aligned, small, the
/// diagonals and nearly vertical.
const TILTS: [f32; 7] = [0.0, 5.0, 22.5, 45.0, 60.0, 80.0, 89.0];

pub fn cases() -> Vec<Case> {
    let mut v = vec![
        // Measured 0 extra on the emulated path, the one lavapipe runs (it
        // lacks VK_EXT_conservative_rasterization): the exact set already
        // holds both neighbours of a plane. Held to that 0 on either path:
        // both run the same geometry and fragment shaders, and the fragment
        // shader's exact closed-square edge tests and clamped depth range
        // decide every voxel (`passes::voxelize`: "the fragment shader's
        // exact edge tests remove the surplus"); the hardware rasterizer's
        // overestimation (≤ 0.0625 px extra) only adds fragments those tests
        // discard. Not measured on a hardware path (no such device here).
        Case::new(AREA, "quads on voxel planes", |c| quads(c, 0.0, 0.0)),
        // Measured 0 extra (a centre plane touches one voxel layer, which
        // the widening keeps within); the same 0, for the same reason.
        Case::new(AREA, "quads through voxel centres", |c| quads(c, 0.5, 0.0)),
        Case::new(AREA, "slivers 1e-3 voxel wide", slivers),
        Case::new(AREA, "zero-area and near-degenerate triangles", degenerate),
    ];
    for tilt in TILTS {
        v.push(Case::new(AREA, format!("0.4-voxel wall tilted {tilt}°"), move |c| wall(c, tilt)));
    }
    v.push(Case::new(AREA, "triangles partly outside the grid", partly_outside));
    v.push(Case::new(AREA, "triangles wholly outside the grid", wholly_outside));
    for scale in [1e-3f32, 1e4] {
        v.push(Case::new(AREA, format!("scene at scale {scale:e}"), move |c| scaled(c, scale)));
    }
    v
}

/// A grid whose voxel coordinates are world + 1 (voxel size 1, origin −1).
fn unit_grid(r: u32) -> VoxelGrid {
    VoxelGrid { origin: [-1.0; 3], voxel_size: 1.0, resolution: r }
}

/// The comparison's checks. `extra` bounds the overestimate (GPU voxels
/// beyond the exact set over its size); `min_exact` keeps a case from
/// passing on an empty set.
fn checks(ctx: &Ctx, scene: &Scene, grid: VoxelGrid, extra: f64, min_exact: usize) -> Result<Vec<Check>> {
    let exact = voxelize(scene, &grid);
    let got = voxelize_on_gpu(&ctx.gpu, &ctx.shaders, scene, grid, VoxelizerChoice::Auto)?;
    let c = compare(&exact, &got.occupancy());
    let bad_mips = (1..got.levels.len())
        .filter(|&k| mip_down(&got.levels[k - 1], grid.resolution >> (k - 1)) != got.levels[k])
        .count();
    let non_binary = got.levels[0].iter().filter(|v| **v != 0 && **v != 255).count();
    Ok(vec![
        Check::at_least("exact voxels", c.exact as f64, min_exact as f64),
        Check::at_most(format!("missed voxels{}", first(&c.first_missed)), c.missed as f64, 0.0),
        // The emulated voxelizer writes, per pixel column the triangle may
        // touch, the plane's depth range over the whole square: one voxel
        // of widening across the dominant axis and up to two along it. So
        // nothing lies more than two voxels out (design: voxelize.frag).
        Check::at_most(format!("voxels > 2 out{}", first(&c.first_far)), c.far as f64, 0.0),
        // Measured at most 0.33 % (the degenerate triangles; 0 on every
        // other case): bounded at 0.5 %, 1.5 × that.
        Check::at_most("share of voxels > 1 out", c.beyond_one_share(), 0.005),
        Check::at_most("overestimate (extra / exact)", c.extra_share(), extra),
        Check::at_most("mips not the average below, or level 0 not binary", (bad_mips + non_binary) as f64, 0.0),
    ])
}

/// The first few voxels of a failure, for the table ("" when none).
fn first(voxels: &[[usize; 3]]) -> String {
    if voxels.is_empty() {
        String::new()
    } else {
        format!(" (first {voxels:?})")
    }
}

fn quads(ctx: &Ctx, offset: f32, extra: f64) -> Result<Vec<Check>> {
    let quad = |o: Vec3, u: Vec3, v: Vec3| [[o, o + u, o + u + v], [o, o + u + v, o + v]];
    let mut tris = Vec::new();
    for (i, axis) in [Vec3::X, Vec3::Y, Vec3::Z].iter().enumerate() {
        let (u, v) = (Vec3::new(axis.y, axis.z, axis.x) * 20.0, Vec3::new(axis.z, axis.x, axis.y) * 13.0);
        // Integer voxel coordinates (world + 1) put the quad on a plane.
        let at = *axis * (8.0 + 7.0 * i as f32 + offset) + Vec3::splat(3.0 + offset);
        tris.extend(quad(at, u, v));
    }
    checks(ctx, &triangle_soup("quads", &tris), unit_grid(32), extra, 3 * 20 * 13)
}

/// A deterministic stream of uniforms in [0, 1) (xorshift).
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.f(), self.f(), self.f()) * (hi - lo) + Vec3::splat(lo)
    }
}

fn slivers(ctx: &Ctx) -> Result<Vec<Check>> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let tris: Vec<[Vec3; 3]> = (0..40)
        .map(|_| {
            let a = rng.v(5.0, 55.0);
            let d = rng.v(-1.0, 1.0).normalize_or(Vec3::X) * 40.0;
            let side = d.any_orthonormal_vector() * 1e-3;
            [a, a + d * 0.9 + side, a + d].map(|p| p.clamp(Vec3::splat(1.0), Vec3::splat(61.0)))
        })
        .collect();
    // Measured 20.3 %: a sliver 1e-3 voxel wide has few exact voxels per
    // column the widening lets through. Bound 1.5 × that.
    checks(ctx, &triangle_soup("slivers", &tris), unit_grid(64), 0.30, 500)
}

fn degenerate(ctx: &Ctx) -> Result<Vec<Check>> {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut tris = Vec::new();
    for _ in 0..20 {
        // Integer coordinates keep these exactly collinear in f32.
        let a = rng.v(5.0, 55.0).round();
        let d = rng.v(-4.0, 4.0).round().max(Vec3::ONE);
        tris.push([a, a + d, a + 2.0 * d]); // collinear: zero area
        tris.push([a, a, a]); // a point
        tris.push([a, a + d, a + 2.0 * d + d.any_orthonormal_vector() * 1e-4]); // near-degenerate
    }
    let scene = triangle_soup("degenerate", &tris);
    let skipped = voxelize(&scene, &unit_grid(64)).skipped_degenerate;
    // Measured 47.9 % of a small exact set (407 voxels): 1.4 × that.
    let mut c = checks(ctx, &scene, unit_grid(64), 0.67, 20)?;
    // Both sides: the 40 zero-area triangles are skipped, no other is.
    c.push(Check::at_most("|skipped − 40 zero-area|", (skipped as f64 - 40.0).abs(), 0.0));
    Ok(c)
}

/// A wall 30 × 20 voxels and 0.4 voxel thick, tilted about +X (then turned
/// 17° about +Y so no face but the untilted one is axis-aligned).
fn wall(ctx: &Ctx, tilt_deg: f32) -> Result<Vec<Check>> {
    let mesh = box_mesh("wall", Vec3::ZERO, Vec3::new(15.0, 10.0, 0.2), Facing::Outward);
    let turn = if tilt_deg == 0.0 { Quat::IDENTITY } else { Quat::from_rotation_y(17f32.to_radians()) };
    let rot = turn * Quat::from_rotation_x(tilt_deg.to_radians());
    let scene = scene_of("wall", vec![(mesh, Mat4::from_rotation_translation(rot, Vec3::new(31.3, 30.7, 32.1)))]);
    // Measured 0 (0°) to 2.9 % (22.5°) over the tilts: 4.4 %, 1.5 × the largest.
    checks(ctx, &scene, unit_grid(64), 0.044, 600)
}

fn partly_outside(ctx: &Ctx) -> Result<Vec<Check>> {
    let tris = [
        [Vec3::new(-40.0, 10.0, 20.0), Vec3::new(30.0, 10.5, 25.0), Vec3::new(10.0, 80.0, 30.0)],
        // One huge triangle spanning the whole grid and beyond.
        [Vec3::new(-200.0, -200.0, 5.0), Vec3::new(400.0, -150.0, 60.0), Vec3::new(-100.0, 400.0, 20.0)],
    ];
    // Measured 0.23 %: large triangles leave few edge voxels; 1.5 × that.
    checks(ctx, &triangle_soup("outside", &tris), unit_grid(64), 0.0035, 1000)
}

/// Triangles beyond every face of the grid, and one crossing no voxel
/// though its bounding box overlaps the grid's: nothing may be set.
fn wholly_outside(ctx: &Ctx) -> Result<Vec<Check>> {
    let tris = [
        [Vec3::new(100.0, 10.0, 10.0), Vec3::new(120.0, 10.0, 10.0), Vec3::new(100.0, 30.0, 10.0)],
        [Vec3::new(10.0, -50.0, 10.0), Vec3::new(20.0, -50.0, 10.0), Vec3::new(10.0, -50.0, 30.0)],
        [Vec3::new(10.0, 10.0, 64.5), Vec3::new(30.0, 10.0, 64.5), Vec3::new(10.0, 30.0, 64.5)],
        // The plane x + y = 70 misses the grid's corner (x + y ≤ 2·(R−1) = 62 in world).
        [Vec3::new(70.0, 0.0, 5.0), Vec3::new(0.0, 70.0, 5.0), Vec3::new(35.0, 35.0, 40.0)],
    ];
    let scene = triangle_soup("outside", &tris);
    let got = voxelize_on_gpu(&ctx.gpu, &ctx.shaders, &scene, unit_grid(32), VoxelizerChoice::Auto)?;
    let exact = voxelize(&scene, &unit_grid(32)).count();
    let set = got.levels.iter().flatten().filter(|v| **v != 0).count();
    Ok(vec![
        Check::at_most("exact voxels (the f64 set)", exact as f64, 0.0),
        Check::at_most("GPU voxels set, any level", set as f64, 0.0),
    ])
}

/// A sphere resting on a box, scaled: the grid follows the scene, so the
/// voxel set must not depend on the scale (compared with scale 1).
fn scaled(ctx: &Ctx, scale: f32) -> Result<Vec<Check>> {
    let scene = |scale: f32| {
        let s = Mat4::from_scale(Vec3::splat(scale));
        scene_of(
            "scaled",
            vec![
                (box_mesh("base", Vec3::new(0.0, 0.25, 0.0), Vec3::new(1.0, 0.25, 0.7), Facing::Outward), s),
                (uv_sphere("ball", 0.5, 32, 16), s * Mat4::from_translation(Vec3::new(0.2, 1.0, 0.1))),
            ],
        )
    };
    let gpu_set = |scene: &Scene| -> Result<Vec<u8>> {
        let grid = VoxelGrid::enclosing(scene.bounds(), 64).map_err(crate::error::Error::Invalid)?;
        Ok(voxelize_on_gpu(&ctx.gpu, &ctx.shaders, scene, grid, VoxelizerChoice::Auto)?.occupancy())
    };
    let (at_scale, at_one) = (scene(scale), scene(1.0));
    let grid = VoxelGrid::enclosing(at_scale.bounds(), 64).map_err(crate::error::Error::Invalid)?;
    // Measured 12.4 % at both scales (the sphere's curved surface at 64³): 1.5 × that.
    let mut c = checks(ctx, &at_scale, grid, 0.19, 2000)?;
    let (a, b) = (gpu_set(&at_scale)?, gpu_set(&at_one)?);
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    // Measured 0 at both scales (emulated path, lavapipe), and held to it.
    // f32 grid arithmetic at another scale (another driver's vertex f32,
    // FMA) could move a face lying on a voxel plane (the box's, here) by
    // an ulp and with it a whole layer, ~4 % of the set: no small share
    // would cover that, so a difference is a finding, not noise.
    c.push(Check::at_most("voxels differing from scale 1, over the set", differ as f64 / c[0].measured.max(1.0), 0.0));
    Ok(c)
}
