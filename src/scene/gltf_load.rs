//! glTF 2.0 (.glb / .gltf) import into per-object meshes and instances.

use super::mesh::{smooth_normals, unit_or_fallback};
use super::rig::{Node, Rig};
use super::{Instance, Mesh, Scene, SceneError};
use glam::{Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::{Mode, Semantic};
use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// Required extensions we can load correctly by ignoring them: they only
/// change materials or lights, never geometry.
fn is_tolerated_extension(name: &str) -> bool {
    name.starts_with("KHR_materials_") || name == "KHR_texture_transform" || name == "KHR_lights_punctual"
}

pub(super) fn load(path: &Path) -> Result<Scene, SceneError> {
    if let Some(what) = crate::error::not_a_regular_file(path, "a glTF file") {
        return Err(SceneError::NotAFile { path: path.to_path_buf(), what });
    }
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io { path: path.to_path_buf(), source })?;
    // The gltf crate indexes buffers with file-provided offsets and has
    // `unreachable!` arms for invalid enums; a bad file must stay an error.
    catch_unwind(AssertUnwindSafe(|| parse(path, &bytes))).unwrap_or_else(|payload| {
        let reason = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        Err(SceneError::Parse { path: path.to_path_buf(), reason: format!("decoder panicked: {reason}") })
    })
}

fn parse(path: &Path, bytes: &[u8]) -> Result<Scene, SceneError> {
    let parse_error = |e: gltf::Error| SceneError::Parse { path: path.to_path_buf(), reason: e.to_string() };
    // JSON (RFC 8259 §8.1) lets a parser ignore a UTF-8 byte order mark,
    // which editors write; serde refused it ("expected value at line 1").
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(bytes).map_err(parse_error)?;

    // The crate's validation rejects every required extension with a bare
    // "unsupported"; we name the extension, and drop the tolerated ones
    // before validating so they do not fail it.
    let mut json = document.into_json();
    if let Some(ext) = json.extensions_required.iter().find(|e| !is_tolerated_extension(e)) {
        return Err(SceneError::UnsupportedExtension { path: path.to_path_buf(), extension: ext.clone() });
    }
    json.extensions_required.clear();
    check_position_indices(path, &json)?;
    let document = gltf::Document::from_json(json).map_err(parse_error)?;

    let buffers = buffers_of(path, &document, blob)?;

    let gltf_scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| SceneError::NoScene { path: path.to_path_buf() })?;

    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string());
    let mut builder = Builder {
        path,
        buffers: &buffers,
        scene: Scene { name, meshes: Vec::new(), instances: Vec::new(), view: None, rig: Rig::default() },
        mesh_slots: HashMap::new(),
        skipped: 0,
    };

    // Iterative depth-first walk with a visited set: the format forbids
    // cycles and shared children, but nothing in the parser enforces it.
    // Pushing in reverse keeps instances in file order.
    let mut visited = vec![false; document.nodes().len()];
    let mut stack: Vec<(gltf::Node, Mat4)> = gltf_scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let bad_node = |reason: &str| SceneError::BadNode {
            path: path.to_path_buf(),
            node: node.index(),
            reason: reason.to_string(),
        };
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(bad_node("reached twice; the node hierarchy is not a tree"));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(bad_node("transform is not finite"));
        }
        if let Some(mesh) = node.mesh() {
            builder.add_instances(&node, &mesh, world)?;
        }
        if builder.scene.view.is_none() {
            builder.scene.view = node.camera().and_then(|c| view_of(&c, world));
        }
        let first_child = stack.len();
        stack.extend(node.children().map(|c| (c, world)));
        stack[first_child..].reverse();
    }

    builder.scene.rig.nodes = rig_nodes(path, &document)?;
    builder.scene.rig.animations = super::animation::read(&document, &buffers)
        .map_err(|reason| SceneError::BadAnimation { path: path.to_path_buf(), reason })?;
    if builder.skipped > 0 {
        log::warn!(
            "scene {}: skipped {} non-triangle-list primitive instance(s) (points, lines, strips or fans)",
            path.display(),
            builder.skipped
        );
    }
    check_geometry(path, &builder.scene, builder.skipped)?;
    Ok(builder.scene)
}

/// Every node of the file with its parent, for posing animated scenes.
/// Nodes off the scene are in it too, so the hierarchy is checked a tree
/// here again: a node that is its own ancestor off the scene made the
/// posing walk climb for ever (an 8 GiB allocation, then abort).
fn rig_nodes(path: &Path, document: &gltf::Document) -> Result<Vec<Node>, SceneError> {
    let mut nodes: Vec<Node> = document
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            Node {
                name: n.name().map(str::to_string).unwrap_or_else(|| format!("node{}", n.index())),
                parent: None,
                matrix: Mat4::from_cols_array_2d(&n.transform().matrix()),
                translation: Vec3::from(t),
                rotation: glam::Quat::from_array(r),
                scale: Vec3::from(s),
            }
        })
        .collect();
    let bad_node =
        |node: usize, reason: &str| SceneError::BadNode { path: path.to_path_buf(), node, reason: reason.to_string() };
    for n in document.nodes() {
        for c in n.children() {
            if nodes[c.index()].parent.replace(n.index()).is_some() {
                return Err(bad_node(c.index(), "is the child of two nodes; the node hierarchy is not a tree"));
            }
        }
    }
    // With one parent each, climbing from every node meets a cycle if there
    // is one. Each node is climbed through once (`Done` stops the climb),
    // so this is linear in the nodes even for one deep chain.
    #[derive(Clone, Copy, PartialEq)]
    enum Climb {
        Unseen,
        OnPath,
        Done,
    }
    let mut state = vec![Climb::Unseen; nodes.len()];
    for start in 0..nodes.len() {
        let mut path = Vec::new();
        let mut node = Some(start);
        while let Some(n) = node.filter(|&n| state[n] != Climb::Done) {
            if state[n] == Climb::OnPath {
                return Err(bad_node(start, "is its own ancestor; the node hierarchy is not a tree"));
            }
            state[n] = Climb::OnPath;
            path.push(n);
            node = nodes[n].parent;
        }
        path.into_iter().for_each(|n| state[n] = Climb::Done);
    }
    Ok(nodes)
}

/// Every primitive's POSITION names an existing accessor. The crate's
/// validation indexes the accessor list with it unchecked (a panic that
/// only the loader's `catch_unwind` stopped; tests/fuzz_corpus).
fn check_position_indices(path: &Path, json: &gltf::json::Root) -> Result<(), SceneError> {
    let positions = gltf::json::validation::Checked::Valid(Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let Some(index) = primitive.attributes.get(&positions) else { continue };
            if index.value() >= json.accessors.len() {
                return Err(SceneError::BadPrimitive {
                    path: path.to_path_buf(),
                    mesh: m,
                    primitive: p,
                    reason: format!("POSITION names accessor {}, the file has {}", index.value(), json.accessors.len()),
                });
            }
        }
    }
    Ok(())
}

/// Checks, with overflow-checked arithmetic, that an accessor's elements
/// lie where the crate's reader will look for them, before it reads: the
/// reader computes `offset + stride · (count − 1) + size` wrapping, asserts
/// (panics) on a stride shorter than an element, and yields `count` zeros
/// for a sparse accessor without a view, so a count of 2^32 − 1 made the
/// collect ask for 51 GB and abort (tests/fuzz_corpus). `buffer_bytes`:
/// all buffers' lengths; an accessor may not hold more data than that.
fn check_accessor(accessor: &gltf::Accessor, buffer_bytes: usize) -> Result<(), String> {
    let (count, size) = (accessor.count(), accessor.size());
    if count == 0 {
        // glTF requires at least 1; an empty accessor is read as empty
        // (and a mesh with nothing in it is refused as such later).
        return Ok(());
    }
    if count.checked_mul(size).is_none_or(|bytes| bytes > buffer_bytes) {
        return Err(format!(
            "claims {count} elements of {size} bytes, more than the file's {buffer_bytes} bytes of buffers"
        ));
    }
    if let Some(view) = accessor.view() {
        check_elements(&view, accessor.offset(), count, size).map_err(|e| format!("data {e}"))?;
    }
    if let Some(sparse) = accessor.sparse() {
        let n = sparse.count();
        if n == 0 || n > count {
            return Err(format!("has {n} sparse values for {count} elements"));
        }
        let (indices, values) = (sparse.indices(), sparse.values());
        check_elements(&indices.view(), indices.offset(), n, indices.index_type().size())
            .map_err(|e| format!("sparse indices {e}"))?;
        check_elements(&values.view(), values.offset(), n, size).map_err(|e| format!("sparse values {e}"))?;
    }
    Ok(())
}

/// `count` elements of `size` bytes at `offset` in `view`, `stride` apart,
/// end within the view.
fn check_elements(view: &gltf::buffer::View, offset: usize, count: usize, size: usize) -> Result<(), String> {
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!("stride {stride} is shorter than its {size}-byte elements"));
    }
    let end = (count - 1).checked_mul(stride).and_then(|n| n.checked_add(offset)).and_then(|n| n.checked_add(size));
    match end {
        Some(end) if end <= view.length() => Ok(()),
        _ => Err(format!(
            "({count} × {size} bytes, stride {stride}, at offset {offset}) run past its {}-byte buffer view",
            view.length()
        )),
    }
}

/// A file without a triangle used to render the bare sky with exit 0, and
/// one whose triangles all sit in one point has no extent to frame or to
/// voxelize: both are refused, saying what the file held instead.
/// (Procedural scenes are built, not loaded, and are not checked here.)
fn check_geometry(path: &Path, scene: &Scene, skipped: usize) -> Result<(), SceneError> {
    let triangles = scene.world_triangles();
    if triangles.is_empty() {
        let reason = if skipped > 0 {
            format!("its {skipped} primitive instance(s) are points, lines, strips or fans, which are not loaded")
        } else if scene.instances.is_empty() {
            "the scene places no mesh".to_string()
        } else {
            "its meshes have no indices or vertices".to_string()
        };
        return Err(SceneError::NoTriangles { path: path.to_path_buf(), reason });
    }
    let bounds = super::Aabb::from_points(triangles.iter().flat_map(|(t, _)| *t));
    if (bounds.max - bounds.min).max_element() == 0.0 {
        return Err(SceneError::Degenerate { path: path.to_path_buf(), triangles: triangles.len(), at: bounds.min });
    }
    check_resolvable(path, scene, bounds)?;
    // Lines and points draw nothing: a scene of only those rendered bare
    // sky, exit 0. An area below 1e-12 of the bounds' square is none (f32
    // positions hold ~1e-7 of the extent, so a real triangle is far above).
    let extent = (bounds.max - bounds.min).length_squared() as f64;
    let has_area = |t: &[glam::Vec3; 3]| {
        let [a, b, c] = t.map(|p| p.as_dvec3());
        (b - a).cross(c - a).length() / 2.0 > 1e-12 * extent
    };
    if !triangles.iter().any(|(t, _)| has_area(t)) {
        return Err(SceneError::NoArea { path: path.to_path_buf(), triangles: triangles.len() });
    }
    Ok(())
}

/// A scene below `MIN_SCENE_EXTENT`, or far smaller than its distance
/// from the origin (`MIN_SCENE_EXTENT_RATIO`), is more than f32 positions
/// resolve: refused, naming the node of the smallest scale (the likely
/// culprit) with its scale and place. A node scaled by 1e-5 at the origin
/// is fine (the framing camera comes as close as it needs).
fn check_resolvable(path: &Path, scene: &Scene, bounds: super::Aabb) -> Result<(), SceneError> {
    use crate::camera::{MIN_SCENE_EXTENT, MIN_SCENE_EXTENT_RATIO};
    let extent = (bounds.max - bounds.min).max_element();
    let reach = bounds.min.abs().max(bounds.max.abs()).max_element();
    let reason = if extent < MIN_SCENE_EXTENT {
        format!(
            "its bounds {:?}..{:?} span {extent:e}, below the {MIN_SCENE_EXTENT:e} the renderer resolves; scale it up",
            bounds.min.to_array(),
            bounds.max.to_array()
        )
    } else if extent < reach * MIN_SCENE_EXTENT_RATIO {
        format!(
            "its bounds {:?}..{:?} span {extent:e}, less than 1/{} of their distance from the origin ({reach:e}): \
             f32 positions there cannot resolve the voxel grid's cells; move it to the origin",
            bounds.min.to_array(),
            bounds.max.to_array(),
            (1.0 / MIN_SCENE_EXTENT_RATIO).round()
        )
    } else {
        return Ok(());
    };
    let scale = |m: &Mat4| m.determinant().abs().cbrt();
    let smallest = scene.instances.iter().min_by(|a, b| scale(&a.transform).total_cmp(&scale(&b.transform)));
    let (node, scale, at) =
        smallest.map(|i| (i.name.clone(), scale(&i.transform), i.transform.w_axis.truncate())).unwrap_or_default();
    Err(SceneError::Unresolvable { path: path.to_path_buf(), reason, node, scale, at })
}

/// Every buffer and image URI names a file inside the asset's folder (no
/// absolute path, `file:` URI or `..` above it: a scene must not read
/// `/etc/passwd` as vertex data), and every buffer file is there. Images
/// are not read today; they follow the same rule so that what loads does
/// not change once they are. `data:` URIs are inline. Returns each
/// buffer's file (None: the GLB chunk or a `data:` URI).
fn check_uris(path: &Path, document: &gltf::Document) -> Result<Vec<Option<PathBuf>>, SceneError> {
    let folder = path.parent().unwrap_or(Path::new(""));
    // Resolved once for every buffer (`leaves_folder`).
    let real_folder = std::fs::canonicalize(if folder.as_os_str().is_empty() { Path::new(".") } else { folder }).ok();
    let mut files = Vec::new();
    for buffer in document.buffers() {
        files.push(None);
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let what = format!("buffer {}", buffer.index());
            let Some(relative) = relative_file(path, &what, uri)? else { continue };
            let file = folder.join(relative);
            let missing = |what: String| SceneError::MissingBuffer {
                path: path.to_path_buf(),
                index: buffer.index(),
                uri: uri.to_string(),
                file: file.clone(),
                what,
            };
            if let Some(what) = crate::error::not_a_regular_file(&file, "a buffer file") {
                return Err(missing(what));
            }
            if !file.exists() {
                return Err(missing("does not exist".to_string()));
            }
            // The URI is checked by its spelling above; a symbolic link (the
            // file or a folder on the way) may still lead out of the folder.
            if let Some(real) = leaves_folder(real_folder.as_deref(), &file) {
                return Err(SceneError::BadUri {
                    path: path.to_path_buf(),
                    what,
                    uri: uri.to_string(),
                    reason: format!(
                        "resolves through a symbolic link to {}, outside the asset's folder",
                        real.display()
                    ),
                });
            }
            files[buffer.index()] = Some(file);
        }
    }
    for image in document.images() {
        if let gltf::image::Source::Uri { uri, .. } = image.source() {
            relative_file(path, &format!("image {}", image.index()), uri)?;
        }
    }
    Ok(files)
}

/// Where `file` really is, when that is outside `real_folder` (the asset's
/// folder, resolved; None when inside, or when either cannot be resolved:
/// the read then fails with its own error).
fn leaves_folder(real_folder: Option<&Path>, file: &Path) -> Option<PathBuf> {
    let real = std::fs::canonicalize(file).ok()?;
    (!real.starts_with(real_folder?)).then_some(real)
}

/// The buffers of `document`, once every URI passed `check_uris`.
pub(super) fn buffers_of(
    path: &Path,
    document: &gltf::Document,
    blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, SceneError> {
    let files = check_uris(path, document)?;
    read_buffers(document, &files, blob).map_err(|reason| SceneError::Buffers { path: path.to_path_buf(), reason })
}

/// The decoded relative path a URI names, `None` for a `data:` URI, or why
/// it may not be read: it leaves the asset's folder.
fn relative_file(path: &Path, what: &str, uri: &str) -> Result<Option<std::path::PathBuf>, SceneError> {
    let refuse = |reason: &str| SceneError::BadUri {
        path: path.to_path_buf(),
        what: what.to_string(),
        uri: uri.to_string(),
        reason: reason.to_string(),
    };
    if uri.starts_with("data:") {
        return Ok(None);
    }
    if uri.starts_with("file:") {
        return Err(refuse("file: URIs name files anywhere; give a path relative to the asset's folder"));
    }
    let decoded = percent_decode(uri).ok_or_else(|| refuse("does not decode to UTF-8"))?;
    let relative = std::path::PathBuf::from(decoded);
    let mut depth = 0i64;
    for part in relative.components() {
        match part {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::ParentDir => depth -= 1,
            std::path::Component::CurDir => {}
            _ => return Err(refuse("is an absolute path; give a path relative to the asset's folder")),
        }
        if depth < 0 {
            return Err(refuse("leaves the asset's folder (`..` above it)"));
        }
    }
    Ok(Some(relative))
}

/// Every buffer's bytes, as glTF §3.6 places them: the GLB's binary chunk,
/// a base64 `data:` URI, or a file beside the asset (`files`, as
/// `check_uris` resolved them). Written here rather than taken from the gltf
/// crate's `import` feature, which also builds its image decoders (about a
/// tenth of a cold build) for textures dirocc never reads. Each buffer is
/// at least its declared `byteLength` and is padded to 4 bytes, as the
/// crate did.
fn read_buffers(
    document: &gltf::Document,
    files: &[Option<PathBuf>],
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, String> {
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let index = buffer.index();
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => {
                blob.take().ok_or_else(|| format!("buffer {index} is the GLB's binary chunk, which the file lacks"))?
            }
            gltf::buffer::Source::Uri(uri) => match &files[index] {
                Some(file) => std::fs::read(file).map_err(|e| format!("buffer {index}: {}: {e}", file.display()))?,
                None => {
                    let data = uri.strip_prefix("data:").unwrap_or(uri);
                    let encoded = data.split_once(";base64,").map(|(_, e)| e).unwrap_or(data);
                    base64_decode(encoded).map_err(|e| format!("buffer {index}: data URI: {e}"))?
                }
            },
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {index} holds {} bytes, fewer than its byteLength {}",
                data.len(),
                buffer.length()
            ));
        }
        while data.len() % 4 != 0 {
            data.push(0);
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// Standard base64 (RFC 4648 §4) with its `=` padding; anything else is
/// refused with the first bad position.
fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let value = |c: u8| -> Option<u32> {
        match c {
            b'A'..=b'Z' => Some((c - b'A') as u32),
            b'a'..=b'z' => Some((c - b'a') as u32 + 26),
            b'0'..=b'9' => Some((c - b'0') as u32 + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    };
    let bytes = text.as_bytes();
    if !bytes.len().is_multiple_of(4) {
        return Err(format!("base64 of {} characters, not a multiple of 4", bytes.len()));
    }
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for (q, quad) in bytes.chunks_exact(4).enumerate() {
        let last = q + 1 == bytes.len() / 4;
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && !last) {
            return Err(format!("base64 padding at character {}", q * 4 + 4 - pad));
        }
        let mut n = 0u32;
        for (k, &c) in quad[..4 - pad].iter().enumerate() {
            let v = value(c).ok_or_else(|| format!("base64: {:?} at character {}", c as char, q * 4 + k))?;
            n |= v << (18 - 6 * k);
        }
        out.extend_from_slice(&n.to_be_bytes()[1..4 - pad]);
    }
    Ok(out)
}

/// `%XX` escapes decoded, as the glTF loader decodes relative URIs before
/// opening them (so `%2e%2e/` is checked as the `../` it opens); a `%`
/// that starts no escape stays, as there. `None`: not UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let escape = bytes.get(i + 1..i + 3).and_then(|h| u8::from_str_radix(std::str::from_utf8(h).ok()?, 16).ok());
        if let (b'%', Some(byte)) = (bytes[i], escape) {
            out.push(byte);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// A perspective camera at `world`; orthographic ones and degenerate
/// placements are skipped (the default framing applies).
fn view_of(camera: &gltf::Camera, world: Mat4) -> Option<super::SceneView> {
    let gltf::camera::Projection::Perspective(p) = camera.projection() else {
        log::warn!("camera {}: orthographic cameras are not supported; framing the scene instead", camera.index());
        return None;
    };
    let forward = world.transform_vector3(-Vec3::Z).normalize_or_zero();
    let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
    let fov_y_deg = p.yfov().to_degrees();
    let usable = forward != Vec3::ZERO && up != Vec3::ZERO && fov_y_deg > 0.0 && fov_y_deg < 180.0;
    usable.then(|| super::SceneView { eye: world.transform_point3(Vec3::ZERO), forward, up, fov_y_deg })
}

struct Builder<'a> {
    path: &'a Path,
    buffers: &'a [Vec<u8>],
    scene: Scene,
    /// (glTF mesh, primitive) -> index into `scene.meshes`, so nodes that
    /// share a glTF mesh share our mesh too.
    mesh_slots: HashMap<(usize, usize), usize>,
    skipped: usize,
}

impl Builder<'_> {
    fn add_instances(&mut self, node: &gltf::Node, mesh: &gltf::Mesh, world: Mat4) -> Result<(), SceneError> {
        let node_name = node.name().map(str::to_string).unwrap_or_else(|| format!("node{}", node.index()));
        let several = mesh.primitives().len() > 1;
        for primitive in mesh.primitives() {
            if primitive.mode() != Mode::Triangles {
                self.skipped += 1;
                continue;
            }
            let key = (mesh.index(), primitive.index());
            let slot = match self.mesh_slots.get(&key) {
                Some(&slot) => slot,
                None => {
                    let m = self.read_primitive(mesh, &primitive)?;
                    self.scene.meshes.push(m);
                    self.mesh_slots.insert(key, self.scene.meshes.len() - 1);
                    self.scene.meshes.len() - 1
                }
            };
            let name = if several { format!("{node_name}#{}", primitive.index()) } else { node_name.clone() };
            self.scene.rig.instance_node.push(node.index());
            self.scene.instances.push(Instance {
                name,
                mesh: slot,
                transform: world,
                base_color: primitive.material().pbr_metallic_roughness().base_color_factor(),
            });
        }
        Ok(())
    }

    fn read_primitive(&self, mesh: &gltf::Mesh, primitive: &gltf::Primitive) -> Result<Mesh, SceneError> {
        let bad = |reason: String| SceneError::BadPrimitive {
            path: self.path.to_path_buf(),
            mesh: mesh.index(),
            primitive: primitive.index(),
            reason,
        };
        let is_f32_vec3 = |semantic: &Semantic| {
            primitive
                .get(semantic)
                .is_some_and(|a| a.data_type() == DataType::F32 && a.dimensions() == Dimensions::Vec3)
        };
        if !is_f32_vec3(&Semantic::Positions) {
            return Err(bad("POSITION is missing or not float VEC3".to_string()));
        }
        let buffer_bytes = self.buffers.iter().map(|b| b.len()).sum();
        let checked = |what: &str, accessor: Option<gltf::Accessor>| match accessor {
            Some(a) => check_accessor(&a, buffer_bytes).map_err(|e| bad(format!("{what} accessor {}: {e}", a.index()))),
            None => Ok(()),
        };
        checked("POSITION", primitive.get(&Semantic::Positions))?;
        if is_f32_vec3(&Semantic::Normals) {
            checked("NORMAL", primitive.get(&Semantic::Normals))?;
        }
        if let Some(indices) = primitive.indices() {
            // The reader has an `unreachable!` for any other type.
            let integer = matches!(indices.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
            if !integer || indices.dimensions() != Dimensions::Scalar {
                return Err(bad(format!(
                    "indices are {:?} {:?}, not unsigned integer scalars",
                    indices.data_type(),
                    indices.dimensions()
                )));
            }
            checked("index", Some(indices))?;
        }
        let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|d| &d[..]));
        // An empty accessor is read as nothing, never through the reader
        // (whose `count − 1` would wrap; see `check_accessor`).
        let is_empty = |semantic: &Semantic| primitive.get(semantic).is_none_or(|a| a.count() == 0);
        let positions: Vec<[f32; 3]> = match is_empty(&Semantic::Positions) {
            true => Vec::new(),
            false => reader
                .read_positions()
                .ok_or_else(|| bad("POSITION data lies outside its buffer".to_string()))?
                .collect(),
        };
        if let Some(i) = positions.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(bad(format!("position {i} is not finite")));
        }

        let indices: Vec<u32> = match primitive.indices() {
            Some(a) if a.count() == 0 => Vec::new(),
            Some(_) => reader
                .read_indices()
                .ok_or_else(|| bad("index data lies outside its buffer".to_string()))?
                .into_u32()
                .collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if !indices.len().is_multiple_of(3) {
            return Err(bad(format!("{} indices do not form whole triangles", indices.len())));
        }
        if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(bad(format!("index {i} is out of range for {} vertices", positions.len())));
        }

        let file_normals: Option<Vec<[f32; 3]>> = (is_f32_vec3(&Semantic::Normals) && !is_empty(&Semantic::Normals))
            .then(|| reader.read_normals().map(Iterator::collect))
            .flatten()
            .filter(|n: &Vec<[f32; 3]>| n.len() == positions.len());
        let normals = merge_normals(file_normals, &positions, &indices);

        let base = mesh.name().map(str::to_string).unwrap_or_else(|| format!("mesh{}", mesh.index()));
        let name = if mesh.primitives().len() > 1 { format!("{base}#{}", primitive.index()) } else { base };
        Ok(Mesh { name, positions, normals, indices })
    }
}

/// Stored normals, normalized; where one is zero or not finite, the
/// computed smooth normal takes its place (computed only when needed).
fn merge_normals(file: Option<Vec<[f32; 3]>>, positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let Some(file) = file else {
        return smooth_normals(positions, indices);
    };
    let usable = |n: &[f32; 3]| {
        let len = Vec3::from(*n).length();
        len > 1e-6 && len.is_finite()
    };
    if file.iter().all(usable) {
        return file.iter().map(|n| unit_or_fallback(Vec3::from(*n))).collect();
    }
    let smooth = smooth_normals(positions, indices);
    file.iter().zip(smooth).map(|(n, s)| if usable(n) { unit_or_fallback(Vec3::from(*n)) } else { s }).collect()
}

#[cfg(test)]
mod buffer_tests {
    use super::base64_decode;

    /// RFC 4648 §10's vectors, and the malformed inputs refused by position.
    #[test]
    fn base64_decodes_the_rfc_vectors_and_refuses_the_rest() {
        for (text, bytes) in [
            ("", ""),
            ("Zg==", "f"),
            ("Zm8=", "fo"),
            ("Zm9v", "foo"),
            ("Zm9vYg==", "foob"),
            ("Zm9vYmE=", "fooba"),
            ("Zm9vYmFy", "foobar"),
        ] {
            assert_eq!(base64_decode(text).unwrap(), bytes.as_bytes(), "{text}");
        }
        assert_eq!(base64_decode("/+A=").unwrap(), [0xff, 0xe0]);
        for bad in ["Zg=", "Zg", "Z===", "Zg==Zm9v", "Zm9$", "Zm 9v"] {
            assert!(base64_decode(bad).is_err(), "{bad:?} accepted");
        }
    }
}

#[cfg(test)]
#[path = "gltf_tests.rs"]
mod tests;
