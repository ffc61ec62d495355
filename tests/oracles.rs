//! The oracles that split the error by stage, and the sweep end to end.

mod common;

use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::TraceParams;
use dirocc::reference::oracle::Oracles;
use dirocc::reference::sampling::Pcg32;
use dirocc::reference::voxel_rays::VoxelRays;
use dirocc::reference::{EnvSampler, Reference, SceneRays, Surface};
use dirocc::scene::{procedural, Instance, Mesh, Scene};
use dirocc::voxel::VoxelGrid;
use glam::{DVec3, Mat4, Vec3};

fn scene_of(parts: Vec<(Mesh, Mat4)>) -> Scene {
    let mut scene =
        Scene { name: "test".into(), meshes: Vec::new(), instances: Vec::new(), view: None, rig: Default::default() };
    for (i, (mesh, transform)) in parts.into_iter().enumerate() {
        scene.meshes.push(mesh);
        scene.instances.push(Instance { name: format!("part{i}"), mesh: i, transform, base_color: [0.8; 4] });
    }
    scene
}

/// A floor, a box on it and a wall behind: occluders of several sizes.
fn floor_box_wall() -> Scene {
    let floor = procedural::box_mesh(
        "floor",
        Vec3::new(0.0, -0.05, 0.0),
        Vec3::new(2.0, 0.05, 2.0),
        procedural::Facing::Outward,
    );
    let block = procedural::box_mesh(
        "block",
        Vec3::new(0.3, 0.25, 0.0),
        Vec3::new(0.2, 0.25, 0.4),
        procedural::Facing::Outward,
    );
    let wall =
        procedural::box_mesh("wall", Vec3::new(-0.6, 0.6, 0.0), Vec3::new(0.05, 0.6, 1.5), procedural::Facing::Outward);
    scene_of(vec![(floor, Mat4::IDENTITY), (block, Mat4::IDENTITY), (wall, Mat4::IDENTITY)])
}

/// `floor_box_wall` under a uniform sky, with 15 cones in N sectors.
struct Bench {
    scene: Scene,
    rays: SceneRays,
    sky: EnvSampler,
    cones: ConeSet,
    layout: SectorLayout,
}

impl Bench {
    fn new(sectors: usize) -> Bench {
        let scene = floor_box_wall();
        let cones = ConeSet::new(15).unwrap();
        Bench {
            rays: SceneRays::new(&scene),
            sky: EnvSampler::new(&dirocc::env::EnvMap::constant(32, 16, [1.0; 3])),
            layout: SectorLayout::new(&cones, sectors).unwrap(),
            cones,
            scene,
        }
    }

    fn oracles<'a>(&'a self, voxels: Option<(&'a VoxelRays, TraceParams)>, cone_rays: u32, cells: bool) -> Oracles<'a> {
        Oracles {
            reference: Reference { rays: &self.rays, env: &self.sky },
            residual: &self.sky,
            cones: &self.cones,
            layout: &self.layout,
            lights: &[],
            voxels,
            cone_rays,
            cells,
        }
    }
}

/// Nothing occludes a point on top of a lone box facing up or sideways:
/// every oracle's visibility is exactly 1 (the ratio estimators' property
/// the `sectors` stage relies on to equal `none`).
#[test]
fn every_oracle_is_one_where_nothing_occludes() {
    let b = procedural::box_mesh("b", Vec3::ZERO, Vec3::splat(0.5), procedural::Facing::Outward);
    let scene = scene_of(vec![(b, Mat4::IDENTITY)]);
    let env = common::env_asset("sky");
    let extraction = dirocc::env::lights::extract(&env);
    let rays = SceneRays::new(&scene);
    let (full, residual) = (EnvSampler::new(&env), EnvSampler::new(&extraction.residual));
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, 5).unwrap();
    let grid = VoxelGrid::enclosing(scene.bounds(), 64).unwrap();
    let voxels = VoxelRays::new(grid, dirocc::voxel::twin::voxelize(&scene, &grid).occupied);
    let oracles = Oracles {
        reference: Reference { rays: &rays, env: &full },
        residual: &residual,
        cones: &cones,
        layout: &layout,
        lights: &extraction.lights,
        voxels: Some((&voxels, TraceParams::default())),
        cone_rays: 16,
        cells: false,
    };
    assert!(!extraction.lights.is_empty(), "the sky has a sun");
    for (p, n) in [(DVec3::new(0.1, 0.5, -0.2), DVec3::Y), (DVec3::new(0.5, 0.1, 0.3), DVec3::X)] {
        let (o, _) = oracles.pixel(&Surface { position: p, normal: n }, 64, &mut Pcg32::new(1, 2));
        for v in [&o.sector_lit, &o.sector_cos, &o.cones_tri, &o.cones_vox] {
            assert!(v.iter().all(|&x| x == 1.0), "n = {n}: {v:?}");
        }
        // The sun may be below this face's horizon: then its visibility is 0 by definition.
        let sun_up = DVec3::from(extraction.lights[0].direction).dot(n) > 0.05;
        assert!(!sun_up || (o.lights_tri[0] == 1.0 && o.lights_vox[0] == 1.0), "{o:?}");
    }
}

/// The voxel oracle converges to the triangles as the grid refines: the
/// mean |v_vox − v_tri| over cones and floor points falls from 64³ to 512³.
#[test]
fn voxel_oracle_approaches_the_triangles_as_voxels_shrink() {
    let bench = Bench::new(5);
    let points: Vec<Surface> = (0..24)
        .map(|i| {
            let t = i as f64 / 23.0;
            Surface { position: DVec3::new(-0.5 + 1.3 * t, 0.0, -0.6 + 0.9 * t), normal: DVec3::Y }
        })
        .filter(|s| !(s.position.x > 0.1 && s.position.x < 0.5 && s.position.z.abs() < 0.4))
        .collect();
    let mut errors = Vec::new();
    for r in [64u32, 128, 512] {
        let grid = VoxelGrid::enclosing(bench.scene.bounds(), r).unwrap();
        let voxels = VoxelRays::new(grid, dirocc::voxel::twin::voxelize(&bench.scene, &grid).occupied);
        let oracles = bench.oracles(Some((&voxels, TraceParams::default())), 64, false);
        let mut sum = 0.0;
        for (i, s) in points.iter().enumerate() {
            let (o, _) = oracles.pixel(s, 1, &mut Pcg32::new(5, i as u64));
            sum += o.cones_tri.iter().zip(&o.cones_vox).map(|(t, v)| (t - v).abs()).sum::<f64>() / 15.0;
        }
        errors.push(sum / points.len() as f64);
    }
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "mean |v_vox − v_tri| at 64/128/512: {errors:?}");
    assert!(errors[2] < 0.03, "at 512³: {errors:?}");
}

/// With N = K each sector is one cone's cell; drawing the cone oracle's
/// rays over the cells (the cones tiling the hemisphere), its sector
/// values estimate the same integrals as the sector oracle: they agree
/// within their noise at occluded points.
#[test]
fn with_n_equal_k_the_sector_oracle_matches_the_cone_cells() {
    let bench = Bench::new(15);
    let (cones, layout) = (&bench.cones, &bench.layout);
    let oracles = bench.oracles(None, 400, true);
    let (mut worst, mut partial) = (0.0f64, 0);
    for (i, p) in
        [DVec3::new(-0.45, 0.0, 0.2), DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.55, 0.0, 0.5)].iter().enumerate()
    {
        let (o, _) = oracles.pixel(&Surface { position: *p, normal: DVec3::Y }, 6000, &mut Pcg32::new(8, i as u64));
        let cells = layout.sector_visibility(cones, &o.cones_tri);
        for (a, b) in o.sector_cos.iter().zip(&cells) {
            // Binomial noise of both estimates (6000·w/π and 400 samples).
            worst = worst.max((a - b).abs());
            partial += (*b > 0.02 && *b < 0.98) as usize;
        }
    }
    assert!(partial >= 5, "the points must see partly occluded cells ({partial})");
    assert!(worst < 0.12, "sector oracle vs cone cells: worst |Δ| = {worst}");
}

/// On a convex object the `lighting` and `sectors` stages are the multi
/// resolve with visibility 1: they equal the `none` frame (the classic map)
/// up to how the sector maps and light caps split the map.
#[test]
fn sector_stage_with_exact_visibility_one_equals_method_none() {
    let _lock = common::lock();
    let gpu = common::gpu();
    let ball = procedural::uv_sphere("ball", 0.5, 24, 12);
    let scene = scene_of(vec![(ball, Mat4::IDENTITY)]);
    let env = common::env_asset("sky");
    let loaded = |scene: &Scene| {
        let shaders = dirocc::shaders::Shaders::embedded();
        dirocc::app::Loaded::still(gpu.clone(), shaders, scene.clone(), "ball".into(), env.clone())
    };
    let mut args = dirocc::app::RenderArgs::default();
    (args.width, args.height) = (48, 32);
    args.core.sector_map = dirocc::occlusion_core::MapSize([32, 16]);
    args.core.voxels = 64;
    args.eye = Some(Vec3::new(0.0, 0.4, 1.8));
    args.target = Some(Vec3::ZERO);
    let opts = dirocc::accuracy::decompose::DecomposeOptions { spp: 16, seed: 3, cone_rays: 8 };
    let d = dirocc::accuracy::decompose::decompose(&loaded(&scene), &args, &opts).unwrap();
    let mut none_args = args.clone();
    none_args.core.method = dirocc::occlusion::Method::None;
    none_args.frame.output_quantity = dirocc::passes::resolve::OutputQuantity::Irradiance;
    let mut r = loaded(&scene).renderer(&none_args).unwrap();
    r.render_frame(true).unwrap();
    let none = r.read_images().unwrap().hdr;
    for stage in &d.stages {
        common::assert_all_finite(&stage.image);
    }
    // Smooth normals on a faceted sphere: a few rays leave below the facet
    // and see the sphere itself; visibility stays ≥ 0.98 in every stage 1–2.
    for name in ["lighting", "sectors"] {
        let s = d.stages.iter().find(|s| s.name == name).unwrap();
        let e = dirocc::accuracy::metrics::compare(&s.image, &none);
        assert!(e.bias.abs() < 0.02 && e.rrmse < 0.03, "{name} vs none: {e:?}");
    }
    common::assert_no_validation_messages(&gpu);
}

/// A two-row sweep on a tiny frame writes every file, with no NaN, and a
/// second run adds no row.
#[test]
fn two_row_sweep_writes_csv_json_plots_and_report() {
    let _lock = common::lock();
    #[derive(clap::Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: dirocc::accuracy::sweep::SweepArgs,
    }
    let out = common::temp_path("sweep");
    let cache = common::temp_path("sweep-cache");
    let mut w = <Wrapper as clap::Parser>::parse_from([
        "sweep",
        "--scenes",
        "default",
        "--envs",
        "city",
        "--methods",
        "ao,multi",
        "--width",
        "40",
        "--height",
        "24",
        "--spp",
        "8",
        "--frames",
        "2",
        "--validate",
        "--out",
        out.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
    ]);
    let a = &mut w.args;
    a.sectors.clear();
    a.cones.clear();
    a.voxels.clear();
    a.trace_scales.clear();
    a.cone_steps.clear();
    a.guard_steps.clear();
    a.densities.clear();
    a.filters.clear();
    a.sector_maps.clear();
    a.max_lights.clear();
    dirocc::accuracy::sweep::run(a).unwrap();
    let csv = std::fs::read_to_string(out.join("rows.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(!csv.to_lowercase().contains("nan"), "{csv}");
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("rows.json")).unwrap()).unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(r["error"]["rrmse"].as_f64().unwrap().is_finite() && r["frame_ms"].as_f64().unwrap() > 0.0, "{r}");
    }
    for f in ["report.md", "error-vs-n.svg", "time-vs-n.svg", "pareto-default-city.svg"] {
        assert!(out.join(f).metadata().unwrap().len() > 100, "{f}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## default / city") && report.contains("| stage |"), "{report}");
    a.decompose = false;
    dirocc::accuracy::sweep::run(a).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("rows.jsonl")).unwrap().lines().count(),
        2,
        "resumed sweep re-ran rows"
    );
}
