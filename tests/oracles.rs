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
        // The light's cap must lie wholly above this face's horizon, sun·n >
        // sin α (α its half-angle, 0.0241 rad here): then every cap ray has
        // cos > 0 and is seen. Below that some or all of the cap's 16 rays
        // are dropped, and with none left the visibility is 0 by definition.
        // Here sun·n = 0.74 and 0.38: both faces are checked.
        let light = &extraction.lights[0];
        let sun_up = DVec3::from(light.direction).dot(n) > light.half_angle().sin();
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
    // Measured 0.0454, 0.0104, 0.00268 at 64³/128³/512³ (f64 rays, fixed
    // seeds: the same on every host up to libm and f32 voxelizer rounding);
    // 3 × the 512³ value, still under the 128³ one.
    assert!(errors[2] < 0.008, "at 512³: {errors:?}");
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
            worst = worst.max((a - b).abs());
            partial += (*b > 0.02 && *b < 0.98) as usize;
        }
    }
    assert!(partial >= 5, "the points must see partly occluded cells ({partial})");
    // Binomial noise of both estimates: the sector oracle counts the
    // cosine samples falling in the cell, n = 6000·w/π ≥ 189 (the smallest
    // cell's cosine share w/π is 3.15 %; the largest 13.0 %, n = 778), the
    // cone cells 400. At v = ½ (the largest variance) σ ≤ √(¼/189 + ¼/400)
    // = 0.0441; 0.12 = 2.7 σ of that worst case (two-sided 6.5e-3 per
    // comparison; cells nearer 0 or 1 or larger have a smaller σ, so the
    // realised rate is lower). Measured worst 0.087 = 2.0 σ, over 24
    // partly occluded cells. Seeds are fixed: the value is deterministic.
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
    let opts = dirocc::accuracy::decompose::DecomposeOptions {
        spp: 16,
        seed: 3,
        cone_rays: 8,
        baselines: vec![dirocc::occlusion::Method::None],
        specular_roughness: vec![],
        specular_spp: 0,
    };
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
    // Measured (lighting, sectors): rRMSE 0.0236, 0.0234 → bound 0.03,
    // 1.27 ×; bias −3.3e-3, −2.9e-3 → bound 0.01, 3 × (the GPU frame: another
    // driver's f32 order and rasterization).
    for name in ["lighting", "sectors"] {
        let s = d.stages.iter().find(|s| s.name == name).unwrap();
        let e = dirocc::accuracy::metrics::compare(&s.image, &none);
        assert!(e.bias.abs() < 0.01 && e.rrmse < 0.03, "{name} vs none: {e:?}");
    }
    // The baseline is that `none` frame, scored against the same truth.
    let [(method, baseline)] = &d.baselines[..] else { panic!("one baseline asked, {} given", d.baselines.len()) };
    let direct = dirocc::accuracy::metrics::compare(&none, &d.truth.mean);
    assert_eq!(*method, dirocc::occlusion::Method::None);
    assert_eq!((baseline.rrmse, baseline.bias, baseline.pixels), (direct.rrmse, direct.bias, direct.pixels));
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
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("rows.json")).unwrap()).unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(r["error"]["rrmse"].as_f64().unwrap().is_finite() && r["frame_ms"].as_f64().unwrap() > 0.0, "{r}");
    }
    check_csv(&std::fs::read_to_string(out.join("rows.csv")).unwrap(), &rows);
    let f64_of = |r: &serde_json::Value, path: &[&str]| path.iter().fold(r, |v, k| &v[*k]).as_f64().unwrap();
    let row = |method: &str| rows.iter().find(|r| r["method"] == method).unwrap();
    // Each plot holds its series where its own axes say the rows' values
    // are: the Pareto plot one point per method at (frame ms, rRMSE %); the
    // plots against N the one multi row at (N, rRMSE) and (N, frame ms).
    let pareto = Svg::read(&out.join("pareto-default-city.svg"));
    // The method colours of src/accuracy/figures.rs (METHOD_COLOURS).
    for (method, fill) in [("ao", "#E6781E"), ("multi", "#2850C8")] {
        let r = row(method);
        let at = [f64_of(r, &["frame_ms"]), 100.0 * f64_of(r, &["error", "rrmse"])];
        pareto.assert_point(fill, at, method);
        assert!(pareto.texts.iter().any(|t| t.text == method), "pareto: no legend entry {method}");
    }
    let multi = row("multi");
    let n = f64_of(multi, &["sectors"]);
    for (file, value) in
        [("error-vs-n.svg", f64_of(multi, &["error", "rrmse"])), ("time-vs-n.svg", f64_of(multi, &["frame_ms"]))]
    {
        let svg = Svg::read(&out.join(file));
        assert_eq!(svg.circles.len(), 1, "{file}: one point, the multi row: {:?}", svg.circles);
        svg.assert_point(&svg.circles[0].fill.clone(), [n, value], "multi");
        assert!(svg.texts.iter().any(|t| t.text == "default / city"), "{file}: no legend entry for the case");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## default / city") && report.contains("| stage |"), "{report}");
    assert!(report.contains("Specular occlusion") && report.contains("| 0.25 |"), "no specular table: {report}");
    a.decompose = false;
    dirocc::accuracy::sweep::run(a).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("rows.jsonl")).unwrap().lines().count(),
        2,
        "resumed sweep re-ran rows"
    );
}

/// rows.csv parsed: the header's columns, then per row as many fields, the
/// numbers finite and equal to rows.json's (to the digits the CSV prints).
fn check_csv(csv: &str, rows: &[serde_json::Value]) {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let passes = ["gbuffer", "gbuffer_downsample", "cone_trace", "upsample", "resolve", "tonemap"];
    let mut wanted: Vec<String> =
        "scene,env,method,axis,value,sectors,cones,voxels,trace_scale,cone_step,cone_density,\
                                   voxel_mips,voxel_filter,sector_map,max_lights,lights,frame_ms"
            .split(',')
            .map(String::from)
            .collect();
    wanted.extend(passes.iter().map(|p| format!("{p}_ms")));
    wanted.extend("rrmse,rel_mean_abs,rel_max_abs,bias,flip,pixels".split(',').map(String::from));
    assert_eq!(header, wanted, "rows.csv columns");
    let body: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(body.len(), rows.len(), "one CSV line per JSON row:\n{csv}");
    for (fields, row) in body.iter().zip(rows) {
        assert_eq!(fields.len(), header.len(), "{fields:?}");
        let field = |name: &str| fields[header.iter().position(|h| *h == name).unwrap()];
        let number = |name: &str| {
            let v: f64 = field(name).parse().unwrap_or_else(|_| panic!("{name} = {:?} is not a number", field(name)));
            assert!(v.is_finite(), "{name} = {v}");
            v
        };
        for text in ["scene", "env", "method", "axis", "voxel_mips", "voxel_filter", "sector_map"] {
            assert_eq!(field(text), row[text].as_str().unwrap(), "{text}");
        }
        for int in ["sectors", "cones", "voxels", "max_lights", "lights"] {
            assert_eq!(number(int), row[int].as_f64().unwrap(), "{int}");
        }
        for real in ["trace_scale", "cone_step", "cone_density"] {
            assert_eq!(number(real), row[real].as_f64().unwrap(), "{real}");
        }
        // Printed with 3 decimals (times) and 5 (errors): within half the last digit.
        let close = |name: &str, want: f64, half_digit: f64| {
            let got = number(name);
            assert!((got - want).abs() <= half_digit * (1.0 + 1e-9), "{name}: CSV {got}, JSON {want}");
        };
        close("frame_ms", row["frame_ms"].as_f64().unwrap(), 5e-4);
        for p in passes {
            close(&format!("{p}_ms"), row["passes"][p].as_f64().unwrap(), 5e-4);
        }
        for e in ["rrmse", "rel_mean_abs", "rel_max_abs", "bias"] {
            close(e, row["error"][e].as_f64().unwrap(), 5e-6);
        }
        close("flip", row["flip"].as_f64().unwrap(), 5e-6);
        assert_eq!(number("pixels"), row["error"]["pixels"].as_f64().unwrap(), "pixels");
    }
}

#[derive(Debug)]
struct SvgCircle {
    cx: f64,
    cy: f64,
    fill: String,
}

#[derive(Debug)]
struct SvgText {
    x: f64,
    y: f64,
    anchor: String,
    text: String,
}

/// The parts of a plotters SVG a check needs: circles (the points) and
/// texts (tick labels, legend).
struct Svg {
    name: String,
    circles: Vec<SvgCircle>,
    texts: Vec<SvgText>,
}

impl Svg {
    fn read(path: &std::path::Path) -> Svg {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(text.trim_start().starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{}", path.display());
        let attr = |tag: &str, key: &str| -> String {
            let from = tag.find(&format!(" {key}=\"")).unwrap_or_else(|| panic!("no {key} in {tag}")) + key.len() + 3;
            tag[from..].split('"').next().unwrap().to_string()
        };
        let num = |tag: &str, key: &str| attr(tag, key).parse::<f64>().unwrap();
        let (mut circles, mut texts) = (Vec::new(), Vec::new());
        for (i, _) in text.match_indices('<') {
            let tag = &text[i..i + text[i..].find('>').unwrap() + 1];
            if tag.starts_with("<circle ") {
                circles.push(SvgCircle { cx: num(tag, "cx"), cy: num(tag, "cy"), fill: attr(tag, "fill") });
            } else if tag.starts_with("<text ") {
                let body = &text[i + tag.len()..];
                let content = body[..body.find("</text>").unwrap()].trim().to_string();
                texts.push(SvgText {
                    x: num(tag, "x"),
                    y: num(tag, "y"),
                    anchor: attr(tag, "text-anchor"),
                    text: content,
                });
            }
        }
        Svg { name: path.file_name().unwrap().to_string_lossy().into_owned(), circles, texts }
    }

    /// value = a + b·pixel from the numeric tick labels along one axis (x:
    /// labels centred under the axis; y: labels right-aligned beside it),
    /// from the first and last tick, and the pixel spacing per unit.
    fn axis(&self, horizontal: bool) -> (f64, f64) {
        let ticks: Vec<(f64, f64)> = self
            .texts
            .iter()
            .filter(|t| t.anchor == if horizontal { "middle" } else { "end" })
            .filter_map(|t| t.text.parse::<f64>().ok().map(|v| (if horizontal { t.x } else { t.y }, v)))
            .collect();
        assert!(ticks.len() >= 3, "{}: {} tick labels on the {} axis", self.name, ticks.len(), horizontal);
        let (first, last) = (ticks[0], ticks[ticks.len() - 1]);
        let b = (last.1 - first.1) / (last.0 - first.0);
        (first.1 - b * first.0, b)
    }

    /// The first circle filled `fill` (the series are drawn before their
    /// legend) lies at `at` through the tick labels' scale. plotters rounds
    /// the point and both ticks to whole pixels (±0.5 px each): read at t
    /// of the first-to-last tick span, the point is off by at most
    /// 0.5 + 0.5·(|1 − t| + |t|) px, 1.2 px for t ≤ 1.2 (the data end at
    /// 1/1.1 of the axis, the last tick within a tick step of its end);
    /// bound 1.5 px.
    fn assert_point(&self, fill: &str, at: [f64; 2], what: &str) {
        let c =
            self.circles.iter().find(|c| c.fill == fill).unwrap_or_else(|| panic!("{}: no {fill} point", self.name));
        for (k, (px, horizontal)) in [(c.cx, true), (c.cy, false)].into_iter().enumerate() {
            let (a, b) = self.axis(horizontal);
            let value = a + b * px;
            let off = (value - at[k]).abs() / b.abs();
            println!(
                "{} {what}: coordinate {k} at {px} px reads {value:.4}, the row has {:.4}: {off:.2} px off",
                self.name, at[k]
            );
            assert!(
                off <= 1.5,
                "{} {what}: coordinate {k} at {px} px reads {value}, the row has {} ({off:.2} px off)",
                self.name,
                at[k]
            );
        }
    }
}
