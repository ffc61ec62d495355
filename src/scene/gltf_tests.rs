use super::super::{Scene, SceneError};
use glam::Vec3;
use std::path::PathBuf;

fn temp_path(tag: &str, ext: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("dirocc-scene-{}-{tag}-{n}.{ext}", std::process::id()))
}

/// One triangle (0,0,0), (1,0,0), (0,1,0) as float positions, then three
/// u16 indices, padded to 44 bytes.
fn triangle_bin() -> Vec<u8> {
    let positions: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let mut bin: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bin.extend_from_slice(bytemuck::cast_slice(&[0u16, 1, 2]));
    bin.resize(44, 0);
    bin
}

const TRIANGLE_DATA: &str = r#""buffers":[{"byteLength":44}],
  "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},
                 {"buffer":0,"byteOffset":36,"byteLength":6}],
  "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                "min":[0,0,0],"max":[1,1,0]},
               {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}]"#;

/// A binary glTF: 12-byte header, JSON chunk (space padded), BIN chunk
/// (zero padded), lengths little-endian.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut json = json.as_bytes().to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

fn load_glb(tag: &str, json: &str, bin: &[u8]) -> (PathBuf, Result<Scene, SceneError>) {
    let path = temp_path(tag, "glb");
    std::fs::write(&path, glb(json, bin)).unwrap();
    let result = Scene::load(&path);
    std::fs::remove_file(&path).ok();
    (path, result)
}

#[test]
fn single_triangle_with_translated_node() {
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
  "nodes":[{{"name":"tri","mesh":0,"translation":[1,2,3]}}],
  "meshes":[{{"name":"m","primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
  {TRIANGLE_DATA}}}"#
    );
    let (_, scene) = load_glb("tri", &json, &triangle_bin());
    let scene = scene.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.triangle_count(), 1);
    assert_eq!((scene.meshes.len(), scene.instances.len()), (1, 1));
    let b = scene.bounds();
    assert_eq!((b.min, b.max), (Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 3.0, 3.0)));
    assert_eq!(scene.instances[0].name, "tri");
    assert_eq!(scene.instances[0].base_color, [1.0; 4]);
    // No NORMAL attribute: computed from the counter-clockwise winding.
    assert_eq!(scene.meshes[0].normals, vec![[0.0, 0.0, 1.0]; 3]);
}

#[test]
fn hierarchy_sharing_mirroring_and_skipped_modes() {
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0,2,3]}}],
  "nodes":[{{"children":[1],"scale":[2,2,2]}},
           {{"name":"child","mesh":0,"translation":[0,0,-1]}},
           {{"name":"mirror","mesh":0,"scale":[-1,1,1]}},
           {{"name":"flat","mesh":1}}],
  "materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.25,1,1]}}}}],
  "meshes":[{{"name":"m0","primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0}},
                                       {{"attributes":{{"POSITION":0}},"mode":1}}]}},
            {{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
  {TRIANGLE_DATA}}}"#
    );
    let (_, scene) = load_glb("tree", &json, &triangle_bin());
    let scene = scene.unwrap_or_else(|e| panic!("{e}"));
    // The line primitive is skipped; both nodes using mesh 0 share one mesh.
    assert_eq!(scene.meshes.len(), 2);
    assert_eq!(scene.instances.len(), 3);
    assert_eq!(scene.triangle_count(), 3);
    assert_eq!(scene.meshes[1].indices, vec![0, 1, 2], "non-indexed primitive");
    assert_eq!(scene.meshes[1].name, "mesh1");

    let by_name = |n: &str| scene.instances.iter().position(|i| i.name == n).unwrap();
    let child = by_name("child#0");
    assert_eq!(scene.instances[child].base_color, [0.5, 0.25, 1.0, 1.0]);
    let world: Vec<_> = scene.world_triangles();
    let (tri, _) = world.iter().find(|(_, i)| *i == child).unwrap();
    assert_eq!(*tri, [Vec3::new(0.0, 0.0, -2.0), Vec3::new(2.0, 0.0, -2.0), Vec3::new(0.0, 2.0, -2.0)]);

    let mirror = by_name("mirror#0");
    assert!(scene.instances[mirror].flips_winding());
    for ([a, b, c], i) in &world {
        let inst = &scene.instances[*i];
        let n = inst.normal_matrix() * Vec3::from(scene.meshes[inst.mesh].normals[0]);
        assert!((*b - *a).cross(*c - *a).dot(n) > 0.0, "{}", inst.name);
    }
}

#[test]
fn external_buffer_next_to_a_gltf_file() {
    let bin_path = temp_path("external", "bin");
    let gltf_path = temp_path("external", "gltf");
    let uri = bin_path.file_name().unwrap().to_string_lossy().into_owned();
    let data = TRIANGLE_DATA.replace(r#""byteLength":44}"#, &format!(r#""byteLength":44,"uri":"{uri}"}}"#));
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],
  "nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],{data}}}"#
    );
    std::fs::write(&bin_path, triangle_bin()).unwrap();
    std::fs::write(&gltf_path, json).unwrap();
    let scene = Scene::load(&gltf_path);
    std::fs::remove_file(&bin_path).ok();
    std::fs::remove_file(&gltf_path).ok();
    let scene = scene.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.triangle_count(), 1);
    assert_eq!(scene.instances[0].name, "node0");
}

/// A `.gltf` saved with a UTF-8 byte order mark loads (it was refused in
/// serde's words: "expected value at line 1 column 1").
#[test]
fn a_byte_order_mark_is_ignored() {
    let path = gltf_with_buffer_uri("bom", "tri.bin", None);
    let mut bytes = b"\xef\xbb\xbf".to_vec();
    bytes.extend(std::fs::read(&path).unwrap());
    std::fs::write(&path, bytes).unwrap();
    assert_eq!(Scene::load(&path).unwrap_or_else(|e| panic!("{e}")).triangle_count(), 1);
}

#[test]
fn required_extensions() {
    let json = |ext: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["{ext}"],"extensionsRequired":["{ext}"],
  "scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],{TRIANGLE_DATA}}}"#
        )
    };
    let (path, result) = load_glb("draco", &json("KHR_draco_mesh_compression"), &triangle_bin());
    let err = result.unwrap_err();
    assert!(matches!(err, SceneError::UnsupportedExtension { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("KHR_draco_mesh_compression") && msg.contains(&path.display().to_string()), "{msg}");

    let (_, result) = load_glb("unlit", &json("KHR_materials_unlit"), &triangle_bin());
    assert_eq!(result.unwrap_or_else(|e| panic!("{e}")).triangle_count(), 1);
}

#[test]
fn bad_files_name_their_path() {
    let missing = temp_path("missing", "glb");
    let err = Scene::load(&missing).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }), "{err}");
    assert!(err.to_string().contains(&missing.display().to_string()), "{err}");

    let text = temp_path("text", "gltf");
    std::fs::write(&text, "this is not glTF").unwrap();
    let err = Scene::load(&text).unwrap_err();
    std::fs::remove_file(&text).ok();
    assert!(matches!(err, SceneError::Parse { .. }), "{err}");
    assert!(err.to_string().contains(&text.display().to_string()), "{err}");

    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],{TRIANGLE_DATA}}}"#
    );
    let truncated = temp_path("truncated", "glb");
    let bytes = glb(&json, &triangle_bin());
    for keep in [bytes.len() - 4, bytes.len() / 2, 16, 5] {
        std::fs::write(&truncated, &bytes[..keep]).unwrap();
        let err = Scene::load(&truncated).expect_err("truncated file loaded");
        assert!(err.to_string().contains(&truncated.display().to_string()), "{err}");
    }
    std::fs::remove_file(&truncated).ok();

    let mut bin = triangle_bin();
    bin[36..38].copy_from_slice(&7u16.to_le_bytes());
    let (path, result) = load_glb("badindex", &json, &bin);
    let err = result.unwrap_err();
    assert!(matches!(err, SceneError::BadPrimitive { .. }), "{err}");
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
}

#[test]
fn node_cycle_is_an_error_not_a_hang() {
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],
  "nodes":[{{"children":[1]}},{{"children":[0],"mesh":0}}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],{TRIANGLE_DATA}}}"#
    );
    let (_, result) = load_glb("cycle", &json, &triangle_bin());
    let err = result.unwrap_err();
    assert!(matches!(err, SceneError::BadNode { .. }), "{err}");
}

/// A node off the scene that is its own child (the scene's walk never meets
/// it): posing the nodes for animation climbed its parent chain for ever
/// (an 8 GiB allocation, then SIGABRT). Refused when loaded, as a node
/// shared by two parents is.
#[test]
fn an_off_scene_cycle_is_an_error_not_an_abort() {
    for (tag, nodes, says) in [
        ("self-child", r#"{"mesh":0},{"children":[1]}"#, "its own ancestor"),
        ("two-cycle", r#"{"mesh":0},{"children":[2]},{"children":[1]}"#, "its own ancestor"),
        ("two-parents", r#"{"mesh":0},{"children":[3]},{"children":[3]},{}"#, "child of two nodes"),
    ] {
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{nodes}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],{TRIANGLE_DATA}}}"#
        );
        let (path, result) = load_glb(tag, &json, &triangle_bin());
        let err = result.unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, SceneError::BadNode { .. }) && msg.contains(says), "{tag}: {msg}");
        assert!(msg.contains(&path.display().to_string()), "{tag}: {msg}");
    }
}

#[test]
fn paths_that_are_not_regular_files_are_refused_up_front() {
    let dir = temp_path("dir", "glb");
    std::fs::create_dir_all(&dir).unwrap();
    let err = Scene::load(&dir).unwrap_err().to_string();
    std::fs::remove_dir(&dir).ok();
    assert_eq!(err, format!("scene {}: is a directory, not a glTF file", dir.display()));

    let err = Scene::load(std::path::Path::new("/dev/null")).unwrap_err().to_string();
    assert_eq!(err, "scene /dev/null: is not a regular file (a character device)");
}

/// A `.gltf` whose buffer 0 has `uri`, in its own folder under the temp dir.
fn gltf_with_buffer_uri(tag: &str, uri: &str, image_uri: Option<&str>) -> PathBuf {
    let dir = temp_path(tag, "d");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tri.bin"), triangle_bin()).unwrap();
    let data = TRIANGLE_DATA.replace(r#""byteLength":44}"#, &format!(r#""byteLength":44,"uri":"{uri}"}}"#));
    let images = image_uri.map(|u| format!(r#""images":[{{"uri":"{u}"}}],"#)).unwrap_or_default();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],{images}
  "nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],{data}}}"#
    );
    let path = dir.join("scene.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// Buffer and image URIs may not leave the asset's folder: the loader used
/// to read `/etc/passwd` (or any `../` path) as vertex data.
#[test]
fn uris_that_leave_the_asset_folder_are_refused() {
    for uri in
        ["../../../../etc/passwd", "/etc/passwd", "file:///etc/passwd", "%2e%2e/%2e%2e/etc/passwd", "a/../../x.bin"]
    {
        let path = gltf_with_buffer_uri("escape", uri, None);
        let err = Scene::load(&path).unwrap_err();
        assert!(matches!(err, SceneError::BadUri { .. }), "{uri}: {err}");
        let msg = err.to_string();
        assert!(msg.contains(&path.display().to_string()) && msg.contains(uri) && msg.contains("buffer 0"), "{msg}");
    }
    let path = gltf_with_buffer_uri("image-escape", "tri.bin", Some("../../textures/wood.png"));
    let msg = Scene::load(&path).unwrap_err().to_string();
    assert!(msg.contains("image 0") && msg.contains("../../textures/wood.png"), "{msg}");

    // Inside the folder, however spelled, loads.
    for uri in ["tri.bin", "./tri.bin", "tri%2Ebin"] {
        let path = gltf_with_buffer_uri("inside", uri, Some("tex/a.png"));
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{uri}: {e}"));
        assert_eq!(scene.triangle_count(), 1, "{uri}");
    }
}

/// A buffer file that is a symbolic link out of the folder, or sits in a
/// linked folder that leads out, is refused: the loader read `/etc/passwd`
/// through such a link as vertex data, exit 0. A link that stays inside
/// loads.
#[cfg(unix)]
#[test]
fn buffer_links_that_leave_the_asset_folder_are_refused() {
    use std::os::unix::fs::symlink;
    let outside = temp_path("outside", "d");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("tri.bin"), triangle_bin()).unwrap();
    let path = gltf_with_buffer_uri("link-file", "link.bin", None);
    symlink(outside.join("tri.bin"), path.with_file_name("link.bin")).unwrap();
    let path_dir = gltf_with_buffer_uri("link-dir", "sub/tri.bin", None);
    symlink(&outside, path_dir.with_file_name("sub")).unwrap();
    for (p, uri) in [(&path, "link.bin"), (&path_dir, "sub/tri.bin")] {
        let err = Scene::load(p).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, SceneError::BadUri { .. }) && msg.contains("outside the asset's folder"), "{msg}");
        assert!(msg.contains(uri) && msg.contains(&p.display().to_string()), "{msg}");
    }
    let inside = gltf_with_buffer_uri("link-inside", "same.bin", None);
    symlink(inside.with_file_name("tri.bin"), inside.with_file_name("same.bin")).unwrap();
    assert_eq!(Scene::load(&inside).unwrap_or_else(|e| panic!("{e}")).triangle_count(), 1);
}

#[test]
fn a_missing_buffer_file_is_named_with_its_gltf() {
    let path = gltf_with_buffer_uri("missing-buffer", "gone.bin", None);
    let err = Scene::load(&path).unwrap_err();
    assert!(matches!(err, SceneError::MissingBuffer { .. }), "{err}");
    let msg = err.to_string();
    let missing = path.with_file_name("gone.bin");
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    assert!(msg.contains(&missing.display().to_string()) && msg.contains("does not exist"), "{msg}");
}

/// Files without a triangle used to load (and render the bare sky with
/// exit 0); a file whose triangles all sit in one point too.
#[test]
fn files_without_triangles_are_refused() {
    let scene_of = |nodes: &str, meshes: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{nodes}],
  "meshes":[{meshes}],{TRIANGLE_DATA}}}"#
        )
    };
    let cases = [
        ("no-mesh", scene_of("{}", r#"{"primitives":[{"attributes":{"POSITION":0}}]}"#), "places no mesh"),
        (
            "points",
            scene_of(r#"{"mesh":0}"#, r#"{"primitives":[{"attributes":{"POSITION":0},"mode":0}]}"#),
            "points, lines",
        ),
        (
            "lines",
            scene_of(r#"{"mesh":0}"#, r#"{"primitives":[{"attributes":{"POSITION":0},"mode":1}]}"#),
            "points, lines",
        ),
    ];
    for (tag, json, why) in cases {
        let (path, result) = load_glb(tag, &json, &triangle_bin());
        let err = result.unwrap_err();
        assert!(matches!(err, SceneError::NoTriangles { .. }), "{tag}: {err}");
        let msg = err.to_string();
        assert!(
            msg.contains(&path.display().to_string()) && msg.contains("no triangles") && msg.contains(why),
            "{msg}"
        );
    }

    // Zero indices: an index accessor of count 0.
    let empty = TRIANGLE_DATA.replace(r#""componentType":5123,"count":3"#, r#""componentType":5123,"count":0"#);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],{empty}}}"#
    );
    let (_, result) = load_glb("zero-indices", &json, &triangle_bin());
    let err = result.unwrap_err();
    assert!(matches!(err, SceneError::NoTriangles { .. }), "{err}");

    // Every vertex in one point: a zero scale collapses the triangle.
    let json =
        scene_of(r#"{"mesh":0,"scale":[0,0,0]}"#, r#"{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}"#);
    let (path, result) = load_glb("point", &json, &triangle_bin());
    let msg = result.unwrap_err().to_string();
    assert!(msg.contains(&path.display().to_string()) && msg.contains("one point"), "{msg}");

    // Every triangle a line: a zero scale on one axis flattens it to a
    // segment (it rendered bare sky, exit 0).
    let json =
        scene_of(r#"{"mesh":0,"scale":[1,0,0]}"#, r#"{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}"#);
    let (path, result) = load_glb("line", &json, &triangle_bin());
    let err = result.unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, SceneError::NoArea { .. }) && msg.contains(&path.display().to_string()), "{msg}");
}

/// A node tree with an animated parent: "arm" (translated, animated LINEAR
/// from x = 1 to x = 3 over 2 s) holds "hand" (the triangle, 2 m up); a
/// third node "fixed" is a scaled matrix node that nothing animates.
fn animated_glb() -> Vec<u8> {
    let mut bin = triangle_bin();
    bin.extend_from_slice(bytemuck::cast_slice(&[0.0f32, 2.0]));
    bin.extend_from_slice(bytemuck::cast_slice(&[1.0f32, 0.0, 0.0, 3.0, 0.0, 0.0]));
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,2]}],
      "nodes":[{"name":"arm","translation":[1,0,0],"children":[1]},
               {"name":"hand","mesh":0,"translation":[0,2,0]},
               {"name":"fixed","mesh":0,"matrix":[2,0,0,0, 0,2,0,0, 0,0,2,0, 0,0,-1,1]}],
      "meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
      "buffers":[{"byteLength":76}],
      "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},
                     {"buffer":0,"byteOffset":36,"byteLength":6},
                     {"buffer":0,"byteOffset":44,"byteLength":32}],
      "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                   {"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"},
                   {"bufferView":2,"byteOffset":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[2]},
                   {"bufferView":2,"byteOffset":8,"componentType":5126,"count":2,"type":"VEC3"}],
      "animations":[{"name":"reach","samplers":[{"input":2,"output":3,"interpolation":"LINEAR"}],
                     "channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}]}]}"#;
    glb(json, &bin)
}

/// A sparse keyframe-time accessor claiming 4e8 times with two stored is
/// refused from its counts, before anything is read (it took 6.1 GB).
#[test]
fn a_sparse_time_accessor_is_refused_by_its_counts() {
    let glb_bytes = animated_glb();
    let json_len = u32::from_le_bytes(glb_bytes[12..16].try_into().unwrap()) as usize;
    let json = std::str::from_utf8(&glb_bytes[20..20 + json_len]).unwrap().trim_end().to_string();
    let sparse = r#"{"componentType":5126,"count":400000000,"type":"SCALAR","min":[0],"max":[2],"sparse":{"count":2,"indices":{"bufferView":1,"componentType":5123},"values":{"bufferView":2}}}"#;
    let json = json.replace(
        r#"{"bufferView":2,"byteOffset":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[2]}"#,
        sparse,
    );
    assert!(json.contains("400000000"));
    let bin_len = glb_bytes.len() - 20 - json_len - 8;
    let (path, result) = load_glb("sparse-times", &json, &glb_bytes[glb_bytes.len() - bin_len..]);
    let msg = result.unwrap_err().to_string();
    assert!(msg.contains(&path.display().to_string()) && msg.contains("of which 2 are stored"), "{msg}");
}

#[test]
fn animations_move_the_instances_below_the_animated_node() {
    use crate::scene::motion::Motion;
    let path = temp_path("animated", "glb");
    std::fs::write(&path, animated_glb()).unwrap();
    let scene = Scene::load(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let names: Vec<&str> = scene.instances.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(names, ["hand", "fixed"]);
    assert!(scene.rig.animates() && scene.rig.duration() == 2.0);
    let motion = Motion::new(&scene, &[]).unwrap();
    assert!(!motion.is_static());
    let at = |t: f32| motion.transforms_at(&scene, t);
    let origin_of = |m: glam::Mat4| m.transform_point3(Vec3::ZERO);
    // The hand follows the arm: x = 1 → 3 over 2 s, clamped after.
    for (t, x) in [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (5.0, 3.0)] {
        let hand = origin_of(at(t)[0]);
        assert!(hand.abs_diff_eq(Vec3::new(x, 2.0, 0.0), 1e-6), "t = {t}: hand at {hand}");
    }
    // Nothing animates the matrix node: it keeps the loaded transform exactly.
    assert_eq!(at(1.3)[1], scene.instances[1].transform);
    assert!(at(0.0)[0].abs_diff_eq(scene.instances[0].transform, 1e-7));
    // --animate by node name moves what lies below the node.
    let spun = Motion::new(&scene, &["arm:spin".parse().unwrap()]).unwrap();
    let quarter = spun.transforms_at(&scene, crate::scene::motion::SPIN_PERIOD_S / 4.0);
    assert!(!quarter[0].abs_diff_eq(at(crate::scene::motion::SPIN_PERIOD_S / 4.0)[0], 1e-3));
    assert_eq!(quarter[1], scene.instances[1].transform);
}

/// glTF 2.0 allows `extras` of any JSON type on every object (§5: "JSON
/// value"); without the gltf crate's `extras` feature anything but an
/// object was refused with serde's words ("expected struct Void").
#[test]
fn extras_of_every_json_type_are_accepted() {
    let data = TRIANGLE_DATA
        .replace(r#""byteLength":44}"#, r#""byteLength":44,"extras":[1,"two",null]}"#)
        .replace(r#""type":"SCALAR"}"#, r#""type":"SCALAR","extras":3.5}"#);
    let json = format!(
        r#"{{"asset":{{"version":"2.0","extras":"exported by hand"}},"extras":true,
  "scenes":[{{"nodes":[0],"extras":null}}],"nodes":[{{"mesh":0,"extras":"a note"}}],
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"extras":{{"k":[1]}}}}],"extras":7}}],
  {data}}}"#
    );
    let (path, result) = load_glb("extras", &json, &triangle_bin());
    let scene = result.unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(scene.world_triangles().len(), 1);
}
