use super::procedural::{box_mesh, cup_mesh, quad_grid, uv_sphere, Facing};
use super::*;
use glam::{Vec2, Vec3};
use std::collections::HashMap;

fn tri(mesh: &Mesh, t: usize) -> ([Vec3; 3], [Vec3; 3]) {
    let idx = [0, 1, 2].map(|k| mesh.indices[3 * t + k] as usize);
    (idx.map(|i| Vec3::from(mesh.positions[i])), idx.map(|i| Vec3::from(mesh.normals[i])))
}

/// Every triangle's geometric normal agrees with all three stored normals.
fn assert_winding_matches_normals(mesh: &Mesh) {
    for t in 0..mesh.triangle_count() {
        let ([a, b, c], normals) = tri(mesh, t);
        let face = (b - a).cross(c - a);
        assert!(face.length() > 1e-9, "{} triangle {t} is degenerate", mesh.name);
        for n in normals {
            assert!(face.dot(n) > 0.0, "{} triangle {t}: face {face} vs normal {n}", mesh.name);
        }
    }
}

/// A closed, consistently wound surface uses every edge once in each
/// direction. Vertices are matched by position (boxes duplicate them).
fn assert_closed(mesh: &Mesh) {
    let key = |p: Vec3| (p * 1e5).round().as_ivec3().to_array();
    let mut edges: HashMap<([i32; 3], [i32; 3]), i32> = HashMap::new();
    for t in 0..mesh.triangle_count() {
        let (p, _) = tri(mesh, t);
        for k in 0..3 {
            let (a, b) = (key(p[k]), key(p[(k + 1) % 3]));
            *edges.entry((a, b)).or_default() += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        assert_eq!(count, 1, "{}: edge {a:?}->{b:?} used {count} times", mesh.name);
        assert_eq!(edges.get(&(b, a)), Some(&1), "{}: edge {a:?}->{b:?} has no twin", mesh.name);
    }
}

#[test]
fn default_scene_bounds_are_sane() {
    let scene = Scene::default_scene();
    let b = scene.bounds();
    assert!(b.min.is_finite() && b.max.is_finite(), "{b:?}");
    assert!(b.min.y.abs() < 1e-6, "ground at y = 0: {b:?}");
    assert!((b.max.y - 1.5).abs() < 1e-5, "the wall is the tallest object: {b:?}");
    assert!((b.extent().x - 8.0).abs() < 1e-5 && (b.extent().z - 8.0).abs() < 1e-5);

    let objects = Scene { instances: scene.instances[1..].to_vec(), ..scene.clone() };
    let ob = objects.bounds();
    assert!(ob.min.y.abs() < 1e-6, "objects rest on the ground: {ob:?}");
    let across = ob.extent().x.max(ob.extent().z);
    assert!((3.0..5.0).contains(&across), "objects span {across} m");
}

#[test]
fn default_scene_triangle_counts() {
    let scene = Scene::default_scene();
    let counts: Vec<(&str, usize)> = scene.meshes.iter().map(|m| (m.name.as_str(), m.triangle_count())).collect();
    // From the generators' parameters (procedural.rs), two triangles a quad:
    // the ground a 16 × 16 grid; the cup an outer and an inner box without
    // tops (5 faces each) and a rim of 4; the stack two boxes; the wall one;
    // the 48 × 24 sphere one triangle per segment in each polar band and two
    // in each of the 22 bands between.
    let want = [
        ("ground", 2 * 16 * 16),
        ("cup", 2 * (5 + 5 + 4)),
        ("box_stack", 2 * 2 * 6),
        ("thin_wall", 2 * 6),
        ("sphere", 48 * (2 + 2 * 22)),
    ];
    assert_eq!(counts, want);
    let total: usize = want.iter().map(|(_, n)| n).sum();
    assert_eq!(scene.triangle_count(), total);
    assert_eq!(scene.world_triangles().len(), total);
    assert_eq!(scene.instances.len(), scene.meshes.len());
}

#[test]
fn default_scene_normals_are_unit_and_match_winding() {
    let scene = Scene::default_scene();
    for mesh in &scene.meshes {
        assert_eq!(mesh.normals.len(), mesh.positions.len(), "{}", mesh.name);
        assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.positions.len()));
        for n in &mesh.normals {
            assert!((Vec3::from(*n).length() - 1.0).abs() < 1e-5, "{}: {n:?}", mesh.name);
        }
        assert_winding_matches_normals(mesh);
    }
    for inst in &scene.instances {
        assert!(!inst.flips_winding());
        assert_eq!(inst.base_color[3], 1.0);
    }
}

#[test]
fn solid_objects_are_closed() {
    let scene = Scene::default_scene();
    for mesh in scene.meshes.iter().filter(|m| m.name != "ground") {
        assert_closed(mesh);
    }
    assert_closed(&box_mesh("room", Vec3::ONE, Vec3::splat(2.0), Facing::Inward));
}

#[test]
fn inward_box_faces_its_centre() {
    let center = Vec3::new(1.0, 2.0, 3.0);
    let room = box_mesh("room", center, Vec3::new(3.0, 2.0, 1.0), Facing::Inward);
    assert_eq!(room.triangle_count(), 12);
    assert_winding_matches_normals(&room);
    for t in 0..room.triangle_count() {
        let (p, n) = tri(&room, t);
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        assert!(n[0].dot(center - centroid) > 0.0, "triangle {t} faces away from the centre");
    }
}

#[test]
fn single_quad_and_sphere_helpers() {
    let quad = quad_grid("quad", Vec2::new(2.0, 4.0), [1, 1]);
    assert_eq!(quad.triangle_count(), 2);
    assert_winding_matches_normals(&quad);
    let b = Aabb::from_points(quad.positions.iter().map(|p| Vec3::from(*p)));
    assert_eq!((b.min, b.max), (Vec3::new(-1.0, 0.0, -2.0), Vec3::new(1.0, 0.0, 2.0)));

    let sphere = uv_sphere("s", 2.0, 3, 2);
    assert_eq!(sphere.triangle_count(), 6);
    let sphere = uv_sphere("s", 2.0, 16, 8);
    assert_winding_matches_normals(&sphere);
    assert_closed(&sphere);
    for (p, n) in sphere.positions.iter().zip(&sphere.normals) {
        let p = Vec3::from(*p);
        assert!((p.length() - 2.0).abs() < 1e-5);
        assert!((p / 2.0 - Vec3::from(*n)).length() < 1e-5);
    }
    let cup = cup_mesh("cup", Vec3::new(1.0, 0.5, 2.0), 0.1);
    assert_winding_matches_normals(&cup);
}

#[test]
fn world_triangles_follow_instances_and_mirroring() {
    let quad = quad_grid("quad", Vec2::ONE, [1, 1]);
    let scene = Scene {
        name: "mirror".into(),
        meshes: vec![quad],
        instances: vec![
            Instance {
                name: "plain".into(),
                mesh: 0,
                transform: Mat4::from_translation(Vec3::new(0.0, 2.0, 0.0)),
                base_color: [1.0; 4],
            },
            Instance {
                name: "upside_down".into(),
                mesh: 0,
                transform: Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0)),
                base_color: [1.0; 4],
            },
        ],
        view: None,
        rig: Default::default(),
    };
    assert!(scene.instances[1].flips_winding());
    let tris = scene.world_triangles();
    assert_eq!(tris.len(), 4);
    for ([a, b, c], inst) in tris {
        let n = scene.instances[inst].normal_matrix() * Vec3::Y;
        assert!((b - a).cross(c - a).dot(n) > 0.0, "instance {inst}");
        let expected_y = if inst == 0 { 2.0 } else { 0.0 };
        assert!([a, b, c].iter().all(|p| p.y == expected_y));
    }
}

#[test]
fn asset_models_load_when_present() {
    for file in ["bunny.glb", "suzanne.glb"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(file);
        if !path.exists() {
            println!("note: {} is absent; skipping its load test", path.display());
            continue;
        }
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let b = scene.bounds();
        println!("{file}: {} triangles, bounds {b:?}", scene.triangle_count());
        assert!(scene.triangle_count() > 0, "{file}");
        assert!(b.min.is_finite() && b.max.is_finite(), "{file}");
        for mesh in &scene.meshes {
            assert_eq!(mesh.normals.len(), mesh.positions.len(), "{file}");
            for n in &mesh.normals {
                assert!((Vec3::from(*n).length() - 1.0).abs() < 1e-4, "{file}: {n:?}");
            }
        }
    }
}

#[test]
fn generated_count_is_bounded_before_anything_is_built() {
    for spec in ["generated:18446744073709551615", "generated:20000001"] {
        let err = Scene::from_spec(spec).expect_err(spec).to_string();
        assert!(err.contains(spec) && err.contains("at most 20000000 triangles"), "{err}");
        assert!(!err.contains("glTF"), "{err}");
    }
    let err = Scene::from_spec("generated:lots").unwrap_err().to_string();
    assert!(err.contains("generated:lots") && err.contains("triangle count") && !err.contains("glTF"), "{err}");
    // The paper's count and the limit itself still build.
    assert!(Scene::from_spec("generated:267000").unwrap().triangle_count() >= 267_000);
    assert!(Scene::from_spec("generated:20000000").unwrap().triangle_count() >= 20_000_000);
}
