//! The GPU voxelizer against the exact f64 CPU reference: never a missed
//! voxel, a bounded overestimate, and mips that match bit for bit.

mod common;

use dirocc::passes::voxelize::VoxelizerChoice;
use dirocc::scene::{Instance, Mesh, Scene};
use dirocc::shaders::Shaders;
use dirocc::voxel::reference::{mip_down, voxelize};
use dirocc::voxel::run::voxelize_on_gpu;
use dirocc::voxel::VoxelGrid;
use glam::{Mat4, Quat, Vec3};

struct Outcome {
    exact: usize,
    gpu: usize,
    missed: usize,
    skipped: usize,
    /// GPU voxels with no exact voxel among their 26 neighbours, and those
    /// with none within two voxels (see `check`).
    beyond_one: usize,
    far: usize,
}

impl Outcome {
    fn extra_share(&self) -> f64 {
        (self.gpu - (self.exact - self.missed)) as f64 / self.exact.max(1) as f64
    }
}

fn check(gpu: &dirocc::gpu::Gpu, name: &str, scene: &Scene, grid: VoxelGrid) -> Outcome {
    let cpu = voxelize(scene, &grid);
    let got = voxelize_on_gpu(gpu, &Shaders::embedded(), scene, grid, VoxelizerChoice::Auto).unwrap();
    let occ = got.occupancy();
    let mut missed = Vec::new();
    for (i, (c, g)) in cpu.occupied.iter().zip(&occ).enumerate() {
        if *c == 1 && *g == 0 {
            missed.push(i);
        }
    }
    // Every level is the exact integer average of the one below.
    for k in 1..got.levels.len() {
        let expect = mip_down(&got.levels[k - 1], grid.resolution >> (k - 1));
        assert!(expect == got.levels[k], "{name}: mip {k} differs from the average of mip {}", k - 1);
    }
    assert!(got.levels[0].iter().all(|v| *v == 0 || *v == 255), "{name}: level 0 is binary");
    let r = grid.resolution as usize;
    let beyond_one = beyond(&cpu.occupied, &occ, r, 1);
    let far = beyond(&cpu.occupied, &occ, r, 2);
    let out = Outcome {
        exact: cpu.count(),
        gpu: occ.iter().filter(|v| **v != 0).count(),
        missed: missed.len(),
        skipped: cpu.skipped_degenerate,
        beyond_one: beyond_one.len(),
        far: far.len(),
    };
    let first: Vec<(usize, usize, usize)> = missed.iter().take(5).map(|i| (i % r, (i / r) % r, i / (r * r))).collect();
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
    assert_eq!(out.missed, 0, "{name}: GPU missed voxels (x, y, z) {first:?}");
    // The other side: a voxelizer that filled the grid would pass the line
    // above. The emulated voxelizer writes, in each pixel column whose
    // closed square the triangle may touch, the plane's depth range over
    // the whole square (voxelize.frag): one voxel of widening across the
    // dominant axis, and along it up to |∂z/∂x| + |∂z/∂y| ≤ 2 voxels beyond
    // where the triangle crosses the square. So no extra voxel lies more
    // than two voxels (Chebyshev) from the exact set; the count between one
    // and two is printed and bounded by the callers.
    let far: Vec<_> = far.iter().take(5).map(|i| (i % r, (i / r) % r, i / (r * r))).collect();
    assert_eq!(out.far, 0, "{name}: GPU voxels more than two voxels from the exact set, e.g. {far:?}");
    // Measured at most 2 of 740 (0.27 %, the degenerate triangles; 1 of
    // 1907 on a thin wall, 0 elsewhere; lavapipe, emulated, 2026-12-16):
    // bounded at 0.5 %, about twice that.
    let share = out.beyond_one as f64 / out.gpu.max(1) as f64;
    assert!(share <= 0.005, "{name}: {} GPU voxels ({:.2}%) lie two voxels out", out.beyond_one, 100.0 * share);
    out
}

/// The overestimate of one case against its bound (stated at the call,
/// with what was measured).
fn assert_extra(name: &str, o: &Outcome, bound: f64) {
    assert!(o.extra_share() <= bound, "{name}: overestimate {:.1}% > {:.1}%", 100.0 * o.extra_share(), 100.0 * bound);
}

/// Indices of voxels set in `gpu` with no voxel of `exact` within `radius`
/// voxels on every axis (`[z][y][x]` grids of side `r`).
fn beyond(exact: &[u8], gpu: &[u8], r: usize, radius: i64) -> Vec<usize> {
    let near = |i: usize| {
        let (x, y, z) = ((i % r) as i64, ((i / r) % r) as i64, (i / (r * r)) as i64);
        let inside = |v: i64| (0..r as i64).contains(&v);
        let span = || -radius..=radius;
        span().any(|dz| {
            span().any(|dy| {
                span().any(|dx| {
                    let (a, b, c) = (x + dx, y + dy, z + dz);
                    inside(a) && inside(b) && inside(c) && exact[((c * r as i64 + b) * r as i64 + a) as usize] != 0
                })
            })
        })
    };
    (0..gpu.len()).filter(|&i| gpu[i] != 0 && exact[i] == 0 && !near(i)).collect()
}

fn single(name: &str, mesh: Mesh, transform: Mat4) -> Scene {
    Scene {
        name: name.into(),
        meshes: vec![mesh],
        instances: vec![Instance { name: name.into(), mesh: 0, transform, base_color: [1.0; 4] }],
        view: None,
    }
}

fn soup(name: &str, tris: &[[Vec3; 3]]) -> Scene {
    let positions: Vec<[f32; 3]> = tris.iter().flat_map(|t| t.map(|p| p.to_array())).collect();
    let indices = (0..positions.len() as u32).collect();
    single(name, Mesh::new(name, positions, indices), Mat4::IDENTITY)
}

/// A grid whose voxel coordinates are world + 1 (voxel size 1, origin −1).
fn unit_grid(r: u32) -> VoxelGrid {
    let g = VoxelGrid { origin: [-1.0; 3], voxel_size: 1.0, resolution: r };
    g
}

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

fn asset(name: &str) -> Scene {
    Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(name)).unwrap()
}

#[test]
fn real_meshes_have_no_missed_voxels() {
    let _l = common::lock();
    let gpu = common::gpu();
    for (name, scene, r) in [
        ("default scene", Scene::default_scene(), 256),
        ("bunny", asset("bunny.glb"), 128),
        ("suzanne", asset("suzanne.glb"), 128),
    ] {
        let grid = VoxelGrid::enclosing(scene.bounds(), r).unwrap();
        let o = check(&gpu, name, &scene, grid);
        // Measured on lavapipe (emulated): default scene 0.1 %, bunny 4.1 %,
        // Suzanne 3.3 % more voxels than the exact set.
        assert!(o.extra_share() < 0.10, "{name}: overestimate {:.1}% of the exact set", 100.0 * o.extra_share());
    }
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn hard_cases_have_no_missed_voxels() {
    let _l = common::lock();
    let gpu = common::gpu();
    let grid = unit_grid(64);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let quad = |o: Vec3, u: Vec3, v: Vec3| [[o, o + u, o + u + v], [o, o + u + v, o + v]];

    // Axis-aligned quads exactly on voxel planes (integers in voxel space) and on voxel centres.
    let mut tris = Vec::new();
    for (i, axis) in [Vec3::X, Vec3::Y, Vec3::Z].iter().enumerate() {
        let (u, v) = (Vec3::new(axis.y, axis.z, axis.x) * 20.0, Vec3::new(axis.z, axis.x, axis.y) * 13.0);
        tris.extend(quad(*axis * (9.0 + i as f32) + Vec3::splat(3.0), u, v));
        tris.extend(quad(*axis * (30.5 + i as f32) + Vec3::splat(3.5), u, v));
    }
    let o = check(&gpu, "quads on planes and centres", &soup("quads", &tris), grid);
    // Measured 0.0 % (the exact set already holds both neighbours of a
    // plane); 1 % leaves room for a hardware rasterizer's rounding.
    assert_extra("quads", &o, 0.01);

    // One-voxel-thin walls at arbitrary tilts.
    for i in 0..3 {
        let rot = Quat::from_euler(glam::EulerRot::XYZ, rng.f() * 6.3, rng.f() * 6.3, rng.f() * 6.3);
        let mesh = dirocc::scene::procedural::box_mesh(
            "wall",
            Vec3::ZERO,
            Vec3::new(15.0, 10.0, 0.5),
            dirocc::scene::procedural::Facing::Outward,
        );
        let scene = single("wall", mesh, Mat4::from_rotation_translation(rot, rng.v(25.0, 35.0)));
        let o = check(&gpu, &format!("thin wall, tilt {i}"), &scene, grid);
        // Measured 6.4 %, 4.5 %, 4.8 %: bounded at 1.5 × the largest.
        assert_extra("thin wall", &o, 0.10);
    }

    // Long slivers (width 1e-3 voxel) in random directions.
    let slivers: Vec<[Vec3; 3]> = (0..40)
        .map(|_| {
            let a = rng.v(5.0, 55.0);
            let d = (rng.v(-1.0, 1.0)).normalize_or(Vec3::X) * 40.0;
            let side = d.any_orthonormal_vector() * 1e-3;
            [a, a + d * 0.9 + side, a + d]
        })
        .map(|t| t.map(|p| p.clamp(Vec3::splat(1.0), Vec3::splat(61.0))))
        .collect();
    let o = check(&gpu, "long slivers", &soup("slivers", &slivers), grid);
    // Measured 21.1 % (a 1e-3-voxel sliver has few exact voxels per
    // column the conservative test lets through): 1.5 × that.
    assert_extra("long slivers", &o, 0.32);

    // Near-degenerate and zero-area triangles: the latter skipped and counted.
    let mut tris = Vec::new();
    for _ in 0..20 {
        // Integer coordinates keep these exactly collinear in f32.
        let a = rng.v(5.0, 55.0).round();
        let d = rng.v(-4.0, 4.0).round();
        tris.push([a, a + d, a + 2.0 * d]); // collinear: zero area
        tris.push([a, a, a]); // a point
        tris.push([a, a + d, a + 2.0 * d + d.any_orthonormal_vector() * 1e-4]); // near-degenerate
    }
    let o = check(&gpu, "degenerate triangles", &soup("degenerate", &tris), grid);
    assert_eq!(o.skipped, 40, "collinear and point triangles are skipped");
    // Measured 44.2 % of a small exact set (513 voxels): 1.5 × that.
    assert_extra("degenerate triangles", &o, 0.66);

    // Triangles partly and wholly outside the grid; one huge triangle spanning it.
    let mut tris = vec![[Vec3::new(-40.0, 10.0, 20.0), Vec3::new(30.0, 10.5, 25.0), Vec3::new(10.0, 80.0, 30.0)]];
    tris.push([Vec3::new(100.0, 100.0, 100.0), Vec3::new(120.0, 100.0, 100.0), Vec3::new(100.0, 130.0, 100.0)]);
    tris.push([Vec3::new(-200.0, -200.0, 5.0), Vec3::new(400.0, -150.0, 60.0), Vec3::new(-100.0, 400.0, 20.0)]);
    let o = check(&gpu, "outside and huge", &soup("outside", &tris), grid);
    // Measured 0.2 %: large triangles leave few edge voxels; bounded at 1 %.
    assert_extra("outside and huge", &o, 0.01);
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn tiny_huge_and_empty_scenes() {
    let _l = common::lock();
    let gpu = common::gpu();
    let bunny = asset("bunny.glb");
    for scale in [1e-3f32, 1e4] {
        let mut s = bunny.clone();
        for inst in &mut s.instances {
            inst.transform = Mat4::from_scale(Vec3::splat(scale)) * inst.transform;
        }
        let grid = VoxelGrid::enclosing(s.bounds(), 64).unwrap();
        let o = check(&gpu, &format!("bunny at scale {scale:e}"), &s, grid);
        // Measured 5.5 % at both scales (the same as at scale 1): 1.5 × that.
        assert_extra("scaled bunny", &o, 0.085);
    }
    let empty = Scene { name: "empty".into(), meshes: vec![], instances: vec![], view: None };
    let grid = VoxelGrid::enclosing(empty.bounds(), 32).unwrap();
    let got = voxelize_on_gpu(&gpu, &Shaders::embedded(), &empty, grid, VoxelizerChoice::Auto).unwrap();
    assert!(got.levels.iter().all(|l| l.iter().all(|v| *v == 0)), "empty scene → all-zero grid");
    assert_eq!(got.levels.last().unwrap().len(), 1, "mips go down to 1³");
    common::assert_no_validation_messages(&gpu);
}
