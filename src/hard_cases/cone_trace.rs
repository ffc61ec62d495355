//! The cone tracer (`cone_trace.glsl`) where its guard and its marching are
//! pressed hardest, under a uniform sky, against the analytic visibility
//! and against its f64 twin (`occlusion::twin`) on the same voxels:
//! grazing normals on a lone tilted plane (nothing may occlude), faces on
//! voxel planes at the grid's border (nothing may occlude), a closed room
//! (everything must), and an empty scene.

use super::traced::{against_twin, render, settings};
use super::{Case, Check, Ctx};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::scene::procedural::{box_mesh, quad_grid, scene_of, Facing};
use crate::scene::Scene;
use glam::{Mat4, Quat, Vec2, Vec3};

const AREA: &str = "cone tracing";

pub fn cases() -> Vec<Case> {
    vec![
        Case::new(AREA, "grazing normals: a lone tilted plane", grazing),
        Case::new(AREA, "faces on voxel planes at the grid border", on_voxel_planes),
        Case::new(AREA, "a closed room", closed_room),
        Case::new(AREA, "an empty scene", empty),
    ]
}

fn sky() -> EnvMap {
    EnvMap::constant(64, 32, [1.0; 3])
}

/// The twin's worst difference: measured 3.6e-4 in the closed room (0 on
/// the open cases), × 2.8: the 1e-3 tests/occlusion.rs holds the default
/// scene to.
const TWIN: f64 = 1e-3;

/// 1 − AO where nothing occludes: a cone that meets no occupied voxel
/// keeps transmittance exactly 1, and the cone-weighted mean of ones is 1
/// up to f32 rounding (~1e-7); the trace tile is R16G16B16A16_SNORM
/// (`passes::cone_trace::VISIBILITY_FORMAT`), whose store may round to a
/// neighbouring step (Vulkan allows it): one step 1/32767 = 3.05e-5, plus
/// 1e-6 for the f32 mean. Measured 0. Any self-occlusion the guard let
/// through, even one voxel's, exceeds it.
const UNOCCLUDED: f64 = 1.0 / 32767.0 + 1e-6;

/// An 8 m plane tilted 23° about an oblique axis, seen from 8° above it:
/// every cone near the horizon marches along the plane's own voxels, and
/// nothing else is there, so AO = 1 everywhere.
fn grazing(ctx: &Ctx) -> Result<Vec<Check>> {
    let tilt = Quat::from_axis_angle(Vec3::new(1.0, 0.0, 0.6).normalize(), 23f32.to_radians());
    let plane = quad_grid("plane", Vec2::splat(8.0), [8, 8]);
    let scene = scene_of("tilted plane", vec![(plane, Mat4::from_quat(tilt))]);
    let (n, along) = (tilt * Vec3::Y, tilt * Vec3::X);
    let eye = n * (3.5 * 8f32.to_radians().tan()) - along * 3.5;
    let t = render(ctx, &scene, &sky(), settings([96, 64], eye, along * 1.5, 64))?;
    let cmp = against_twin(&t, |_, _| true)?;
    let worst = cmp.ao.iter().map(|a| 1.0 - a).fold(0.0, f64::max);
    let mean = cmp.ao.iter().map(|a| 1.0 - a).sum::<f64>() / cmp.ao.len().max(1) as f64;
    Ok(vec![
        t.finite,
        Check::at_least("trace pixels on the plane", cmp.pixels as f64, 500.0),
        // Measured 0: the guard lifts every cone clear of the plane's own
        // voxels. Bound: one snorm16 step (`UNOCCLUDED`).
        Check::at_most("worst 1 − AO (analytic 0)", worst, UNOCCLUDED),
        Check::at_most("mean 1 − AO", mean, UNOCCLUDED),
        Check::at_most("worst |GPU − twin| (AO, V_i)", cmp.worst, TWIN),
    ])
}

/// A lone box: the grid puts its bounds, the box's faces, exactly on the
/// voxel planes 1 and R − 1, so each face occupies the voxels outside it
/// too (closed boxes), one of them the grid's border layer. The box is
/// convex and alone: AO = 1 on every face.
fn on_voxel_planes(ctx: &Ctx) -> Result<Vec<Check>> {
    let cube = box_mesh("cube", Vec3::ZERO, Vec3::splat(0.8), Facing::Outward);
    let scene = scene_of("cube", vec![(cube, Mat4::IDENTITY)]);
    let t = render(ctx, &scene, &sky(), settings([96, 64], Vec3::new(2.4, 2.0, 3.1), Vec3::ZERO, 64))?;
    let g = t.capture.grid;
    // How far the faces are from a voxel plane (f32 grid arithmetic).
    let corners = [glam::DVec3::splat(0.8), glam::DVec3::splat(-0.8)];
    let off_plane =
        corners.iter().map(|c| g.to_voxel(*c)).map(|v| (v - v.round()).abs().max_element()).fold(0.0, f64::max);
    let cmp = against_twin(&t, |_, _| true)?;
    let worst = cmp.ao.iter().map(|a| 1.0 - a).fold(0.0, f64::max);
    Ok(vec![
        t.finite,
        // Measured 4.8e-7 voxel (the f32 origin and size): the case holds
        // only if the faces really lie on the planes; 1e-4 is argued, far
        // below anything the tracer resolves.
        Check::at_most("faces' distance from a voxel plane (voxels)", off_plane, 1e-4),
        Check::at_least("trace pixels on the cube", cmp.pixels as f64, 300.0),
        // Measured 0, as on the tilted plane: the same `UNOCCLUDED`.
        Check::at_most("worst 1 − AO (analytic 0)", worst, UNOCCLUDED),
        Check::at_most("worst |GPU − twin| (AO, V_i)", cmp.worst, TWIN),
    ])
}

/// Six nested shells (walls about three voxels thick) around the camera:
/// every cone ends in a wall, E → 0.
fn closed_room(ctx: &Ctx) -> Result<Vec<Check>> {
    let shells = (0..6)
        .map(|k| (box_mesh("room", Vec3::ZERO, Vec3::splat(1.0 + 0.02 * k as f32), Facing::Inward), Mat4::IDENTITY));
    let scene = scene_of("closed room", shells.collect());
    let t = render(ctx, &scene, &sky(), settings([64, 48], Vec3::new(0.5, 0.3, 0.6), Vec3::new(-0.8, -0.6, -0.9), 64))?;
    let geometry: Vec<&[f32; 4]> = t.images.hdr.iter().filter(|p| p[3] == 1.0).collect();
    let max = geometry.iter().flat_map(|p| p[..3].iter()).fold(0.0f32, |m, v| m.max(*v)) as f64;
    let mean = geometry.iter().map(|p| p[0] as f64).sum::<f64>() / geometry.len().max(1) as f64;
    let cmp = against_twin(&t, |_, _| true)?;
    Ok(vec![
        t.finite,
        Check::at_least("pixels on the walls (all of them)", geometry.len() as f64, (64 * 48) as f64),
        // Measured 0.073 and 0.045 (σ = 0.5 density, 64³): × 1.37 and × 1.4.
        Check::at_most("largest E/(πL) (analytic 0)", max, 0.1),
        Check::at_most("mean E/(πL)", mean, 0.063),
        Check::at_most("worst |GPU − twin| (AO, V_i)", cmp.worst, TWIN),
    ])
}

/// No triangles (an engine's empty level: the API takes it, the CLI's
/// loader refuses such a file): the frame is the sky, E = L exactly on the
/// background, V = 1 everywhere; the voxelizer writes an empty grid, and
/// the tracer's twin sees V = 1 on it.
fn empty(ctx: &Ctx) -> Result<Vec<Check>> {
    use crate::hemisphere::{spread_normals, ConeSet, SectorLayout};
    use crate::occlusion::twin::trace_pixel;
    let scene = Scene { name: "empty".into(), meshes: vec![], instances: vec![], view: None, rig: Default::default() };
    let t = render(ctx, &scene, &sky(), settings([32, 24], Vec3::new(0.0, 1.0, 3.0), Vec3::ZERO, 32))?;
    let background = t.images.hdr.iter().filter(|p| p[3] == 0.0).count();
    let sky_error =
        t.images.hdr.iter().flat_map(|p| p[..3].iter()).map(|v| (*v as f64 - 1.0).abs()).fold(0.0, f64::max);
    let not_one = t.capture.visibility.iter().filter(|v| v[0] != 1.0).count();
    let grid = t.capture.grid;
    // Either pyramid: the voxel image's levels (isotropic: all of them), or
    // the anisotropic pyramid's own.
    let c = &t.capture;
    let set = c.voxel_levels.iter().flatten().filter(|v| **v != 0).count()
        + c.directional_levels.iter().flatten().filter(|v| v.iter().any(|m| *m != 0.0)).count();
    let levels = match c.directional_levels.is_empty() {
        true => c.voxel_levels.iter().filter(|l| !l.is_empty()).count(),
        false => c.directional_levels.iter().filter(|l| !l.is_empty()).count(),
    };
    let pyramid = c.pyramid();
    let cones = ConeSet::new(15).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, 3).map_err(Error::Invalid)?;
    let (mut worst, trace) = (0.0f64, t.trace());
    for n in spread_normals(32, 0xe4_7e) {
        let v = trace_pixel(&pyramid, &grid, &cones, &layout, &trace, glam::DVec3::ZERO, n, &[]);
        worst = v.sectors.iter().chain([&v.ao]).fold(worst, |m, x| m.max((1.0 - x).abs()));
    }
    Ok(vec![
        t.finite,
        Check::at_least("background pixels (all of them)", background as f64, (32 * 24) as f64),
        Check::at_most("worst |E − L| on the sky", sky_error, 0.0),
        Check::at_most("pixels with V ≠ 1", not_one as f64, 0.0),
        Check::at_most("voxels set, any level", set as f64, 0.0),
        Check::at_most(
            "|levels − log2 R − 1| (mips down to 1³)",
            (levels as f64 - grid.mip_levels() as f64).abs(),
            0.0,
        ),
        Check::at_most("worst |1 − V| of the twin on the empty grid", worst, 0.0),
    ])
}
