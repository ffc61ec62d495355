//! The light cones' empty-space jump (CPU twin; the GPU tracer against the
//! twin is tests/occlusion.rs and tests/anisotropic.rs): it skips empty
//! space, never an occupied voxel, and moves a shadow only by where the
//! samples after a jump fall.

use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::reference::{trace_pixel_counted, TraceSetup, VoxelPyramid};
use dirocc::occlusion::TraceParams;
use dirocc::voxel::reference::mip_down;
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
    VoxelPyramid {
        resolution: R,
        levels: levels.into_iter().map(|l| l.iter().map(|&b| b as f32 / 255.0).collect()).collect(),
        directional: None,
    }
}

/// The light's visibility and samples from a floor point at voxel (4.5, 2, 4.5)
/// (normal +y) toward a 0.5° light along `dir`, with and without the jump.
fn light(p: &VoxelPyramid, dir: DVec3) -> [(f64, u32, u32); 2] {
    let grid = VoxelGrid { origin: [0.0; 3], voxel_size: 1.0, resolution: R };
    let cones = ConeSet::new(9).unwrap();
    let layout = SectorLayout::new(&cones, 1).unwrap();
    let params = TraceParams::default_for(VoxelMips::Isotropic);
    let world = DVec3::new(4.5, 2.0, 4.5);
    let lights = [(dir.normalize(), 0.5f64.to_radians())];
    [true, false].map(|jump| {
        let setup = TraceSetup { voxels: p, grid: &grid, cones: &cones, layout: &layout, params: &params };
        let (v, s) = trace_pixel_counted(&setup, world, DVec3::Y, &lights, jump);
        (v.lights[0], s.lights[0].samples, s.lights[0].jumps)
    })
}

#[test]
fn jump_skips_empty_space_and_keeps_a_lone_voxel() {
    let dir = DVec3::new(1.0, 1.3, 0.9).normalize();
    // Empty grid: the light is visible either way, in fewer samples (a box
    // test after every JUMP_EVERY samples).
    let [(v_jump, n_jump, jumps), (v_march, n_march, _)] = light(&pyramid(&[]), dir);
    println!("empty: jump V {v_jump} in {n_jump} samples ({jumps} jumps), march V {v_march} in {n_march}");
    assert_eq!((v_jump, v_march), (1.0, 1.0));
    assert!(jumps > 0 && n_jump * 2 < n_march, "{n_jump} samples with the jump, {n_march} without");
    // One opaque voxel on the light's axis, 30 voxels out: the jump must not skip it.
    let start = DVec3::new(4.5, 2.0, 4.5) + DVec3::Y * 2.0;
    let at = start + dir * 30.0;
    let voxel = [at.x as u32, at.y as u32, at.z as u32];
    let [(v_jump, n_jump, _), (v_march, n_march, _)] = light(&pyramid(&[voxel]), dir);
    println!("one voxel at {voxel:?}: jump V {v_jump} ({n_jump} samples), march V {v_march} ({n_march})");
    assert!(v_march < 0.9, "the voxel should shadow the light: V {v_march}");
    assert!(v_jump < 0.9, "the jump skipped the occupied voxel: V {v_jump} (without: {v_march})");
    assert!((v_jump - v_march).abs() < 0.1, "the jump moved V from {v_march} to {v_jump}");
}
