//! The GPU voxelizer against the exact f64 CPU reference on real meshes:
//! never a missed voxel, a bounded overestimate, and mips that match bit
//! for bit. The hard cases (voxel-plane triangles, slivers, thin walls,
//! geometry leaving the grid, tiny and huge scale) are in the hard-case
//! suite, src/hard_cases/voxelizer.rs.

mod common;

use dirocc::passes::voxelize::VoxelizerChoice;
use dirocc::renderer::voxelizer::voxelize_on_gpu;
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use dirocc::voxel::compare::{compare, Comparison};
use dirocc::voxel::twin::{mip_down, voxelize};
use dirocc::voxel::VoxelGrid;

fn check(gpu: &dirocc::gpu::Gpu, name: &str, scene: &Scene, grid: VoxelGrid) -> (Comparison, VoxelizerChoice) {
    let cpu = voxelize(scene, &grid);
    let got = voxelize_on_gpu(gpu, &Shaders::embedded(), scene, grid, VoxelizerChoice::Auto).unwrap();
    // Every level is the exact integer average of the one below.
    for k in 1..got.levels.len() {
        let expect = mip_down(&got.levels[k - 1], grid.resolution >> (k - 1));
        assert!(expect == got.levels[k], "{name}: mip {k} differs from the average of mip {}", k - 1);
    }
    assert!(got.levels[0].iter().all(|v| *v == 0 || *v == 255), "{name}: level 0 is binary");
    let out = compare(&cpu, &got.occupancy());
    println!(
        "{name:<28} R={:<3} exact {:>8}  gpu {:>8}  missed {}  extra {:>6.1}%  >1 voxel {}  >2 {}  skipped {}  ({:?}, voxelize {:.2} ms)",
        grid.resolution,
        out.exact,
        out.gpu,
        out.missed,
        100.0 * out.extra_share(),
        out.beyond_one,
        out.far,
        out.skipped,
        got.voxelizer,
        got.timing.pass_ms("voxelize").unwrap_or(f64::NAN),
    );
    assert_eq!(out.missed, 0, "{name}: GPU missed voxels (x, y, z) {:?}", out.first_missed);
    // The other side (a voxelizer that filled the grid passes the line
    // above): nothing more than two voxels out (src/voxel/compare.rs and
    // the hard-case suite say why), few more than one.
    assert_eq!(out.far, 0, "{name}: GPU voxels more than two voxels from the exact set, e.g. {:?}", out.first_far);
    // Measured at most 0.33 % in the hard-case suite (its degenerate
    // triangles): 0.5 %.
    let share = out.beyond_one_share();
    assert!(share <= 0.005, "{name}: {} GPU voxels ({:.2}%) lie two voxels out", out.beyond_one, 100.0 * share);
    (out, got.voxelizer)
}

fn asset(name: &str) -> Scene {
    Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(name)).unwrap()
}

#[test]
fn real_meshes_have_no_missed_voxels() {
    let _l = common::lock();
    let gpu = common::gpu();
    // The overestimate, per mesh: measured on lavapipe (emulated, the path
    // CI runs) 0.102 % (default scene: axis-aligned boxes and spheres),
    // 4.07 % (bunny) and 3.32 % (Suzanne) more voxels than the exact set;
    // bounds 1.25× those. Hardware conservative rasterization may
    // overestimate more (the device's extraPrimitiveOverestimationSize) and
    // has not been measured: 10 % there.
    for (name, scene, r, emulated_bound) in [
        ("default scene", Scene::default_scene(), 256, 0.00128),
        ("bunny", asset("bunny.glb"), 128, 0.051),
        ("suzanne", asset("suzanne.glb"), 128, 0.0415),
    ] {
        let grid = VoxelGrid::enclosing(scene.bounds(), r).unwrap();
        let (o, kind) = check(&gpu, name, &scene, grid);
        let bound = if kind == VoxelizerChoice::Emulated { emulated_bound } else { 0.10 };
        assert!(
            o.extra_share() <= bound,
            "{name} ({kind:?}): overestimate {:.2}% of the exact set, bound {:.2}%",
            100.0 * o.extra_share(),
            100.0 * bound
        );
    }
    common::assert_no_validation_messages(&gpu);
}
