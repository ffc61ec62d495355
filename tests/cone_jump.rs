//! The light cones' empty-space jump and early stop (CPU twin; the GPU
//! tracer against the twin is tests/occlusion.rs and tests/anisotropic.rs):
//! the jump skips empty space, never an occupied voxel, and moves a shadow
//! only by where the samples after a jump fall; the stop ends a cone that
//! has left the occupied box for good, and never one still heading into it.

use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::{trace_pixel_counted, TraceSetup, VoxelPyramid};
use dirocc::occlusion::TraceParams;
use dirocc::voxel::twin::mip_down;
use dirocc::voxel::{VoxelGrid, VoxelMips};
use glam::DVec3;

const R: u32 = 64;

/// An isotropic pyramid of level-0 voxels `occupied` (x, y, z), mipped as the GPU does.
fn pyramid(occupied: &[[u32; 3]]) -> VoxelPyramid {
    let mut level = vec![0u8; (R * R * R) as usize];
    for &[x, y, z] in occupied {
        level[((z * R + y) * R + x) as usize] = 255;
    }
    let mut levels = vec![level];
    let mut r = R;
    while r > 1 {
        levels.push(mip_down(levels.last().unwrap(), r));
        r /= 2;
    }
    VoxelPyramid::from_unorm(R, &levels)
}

/// The light's visibility, samples and jumps from a floor point at voxel
/// (4.5, 2, 4.5) (normal +y) toward a 0.5° light along `dir`, with the jump
/// and stop and without either; and whether the first one stopped early.
fn light(p: &VoxelPyramid, dir: DVec3) -> ([(f64, u32, u32); 2], bool) {
    let grid = VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution: R };
    let cones = ConeSet::new(9).unwrap();
    let layout = SectorLayout::new(&cones, 1).unwrap();
    let params = TraceParams::default_for(VoxelMips::Isotropic);
    let world = DVec3::new(4.5, 2.0, 4.5);
    let lights = [(dir.normalize(), 0.5f64.to_radians())];
    let mut stopped = false;
    let runs = [true, false].map(|jump| {
        let setup = TraceSetup { voxels: p, grid: &grid, cones: &cones, layout: &layout, params: &params };
        let (v, s) = trace_pixel_counted(&setup, world, DVec3::Y, &lights, jump);
        stopped |= s.lights[0].stops > 0;
        (v.lights[0], s.lights[0].samples, s.lights[0].jumps)
    });
    (runs, stopped)
}

#[test]
fn jump_skips_empty_space_and_keeps_a_lone_voxel() {
    let dir = DVec3::new(1.0, 1.3, 0.9).normalize();
    // Empty grid: the light is visible either way, and the cone stops at the
    // first box test (there is no occupied box to leave).
    let ([(v_jump, n_jump, _), (v_march, n_march, _)], stopped) = light(&pyramid(&[]), dir);
    println!("empty: jump V {v_jump} in {n_jump} samples, march V {v_march} in {n_march}");
    assert_eq!((v_jump, v_march), (1.0, 1.0));
    // Measured 1 sample against 160 marching: the box test stops at once.
    assert!(stopped && n_jump <= 2, "{n_jump} samples with the stop, {n_march} without");
    // A voxel behind the start, off the light's path: the cone stops once
    // it is past the occupied box (one level-2 cell), still visible.
    let ([(v_jump, n_jump, jumps), (_, n_march, _)], stopped) = light(&pyramid(&[[2, 2, 2]]), dir);
    println!("voxel behind: V {v_jump} in {n_jump} samples ({jumps} jumps, stopped {stopped}), march {n_march}");
    // Measured 6 samples (2 jumps) against 160: bound twice that.
    assert!(v_jump == 1.0 && stopped && n_jump <= 12, "{n_jump} samples, {n_march} without");
    // One opaque voxel on the light's axis, 30 voxels out: neither the jump
    // nor the stop may skip it.
    let start = DVec3::new(4.5, 2.0, 4.5) + DVec3::Y * 2.0;
    let at = start + dir * 30.0;
    let voxel = [at.x as u32, at.y as u32, at.z as u32];
    let ([(v_jump, n_jump, _), (v_march, n_march, _)], _) = light(&pyramid(&[voxel]), dir);
    // The cone is narrower than a voxel there (2 · 30 · tan 0.5° = 0.52), so
    // its samples are level-0 trilinear lookups along the axis and V is a
    // Riemann sum of exp(−σ ∫ a dt): the integral, by fine quadrature of the
    // voxel's trilinear hat along the axis, is the reference.
    let sigma = TraceParams::default_for(VoxelMips::Isotropic).density as f64;
    let want = (-sigma * axis_integral(start, dir, voxel)).exp();
    println!(
        "one voxel at {voxel:?}: jump V {v_jump} ({n_jump} samples), march V {v_march} ({n_march}), quadrature {want}"
    );
    // Measured |V − quadrature| 6.5e-3 marching, 2.5e-3 with the jump (steps
    // of a quarter voxel sample the hat's kinks unevenly), and 9.0e-3
    // between the two: bounds 3× those.
    assert!((v_march - want).abs() <= 3.0 * 6.5e-3, "the voxel's shadow: V {v_march}, quadrature {want}");
    assert!((v_jump - want).abs() <= 3.0 * 2.5e-3, "the jump skipped into the voxel: V {v_jump}, quadrature {want}");
    assert!((v_jump - v_march).abs() <= 3.0 * 9.0e-3, "the jump moved V from {v_march} to {v_jump}");
}

/// ∫ a dt along `start + t·dir`, a the trilinear interpolation of voxel
/// `v` alone (1 at its centre, 0 at its neighbours'), by the midpoint rule
/// in 2^16 steps over the 4 voxels around it (the hat's support).
fn axis_integral(start: DVec3, dir: DVec3, v: [u32; 3]) -> f64 {
    let centre = DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64) + 0.5;
    let t0 = (centre - start).dot(dir);
    let (from, to, n) = (t0 - 2.0, t0 + 2.0, 1 << 16);
    let h = (to - from) / n as f64;
    (0..n)
        .map(|k| {
            let d = (start + dir * (from + (k as f64 + 0.5) * h) - centre).abs();
            (1.0 - d.x).max(0.0) * (1.0 - d.y).max(0.0) * (1.0 - d.z).max(0.0) * h
        })
        .sum()
}
