//! glTF inputs: a small valid document that exercises what the loader reads
//! (interleaved attributes with a byte stride, u8/u16/u32 indices, a sparse
//! accessor, a node hierarchy with matrix and TRS transforms, a camera, a
//! material, a tolerated required extension), in three containers (.glb,
//! .gltf with a .bin beside it, .gltf with a `data:` URI), and mutations of
//! its JSON tree, its binary data and the container bytes.

use super::harness::{mutate_bytes, Rng};
use serde_json::{json, Value};

/// Which container a case is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    Glb,
    GltfWithBin,
    GltfDataUri,
}

/// The sidecar buffer's file name, beside the .gltf.
pub const SIDECAR: &str = "fuzz.bin";

/// The binary buffer: 4 interleaved position+normal vertices (stride 24),
/// u16, u32 and u8 indices, then a sparse accessor's u16 index and value.
pub fn seed_bin() -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        bin.extend(p.iter().chain(&[0.0, 0.0, 1.0]).flat_map(|v| v.to_le_bytes()));
    }
    bin.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes())); // 96..108
    bin.extend([0u32, 2, 3].iter().flat_map(|i| i.to_le_bytes())); // 108..120
    bin.extend([0u8, 1, 2, 0]); // 120..123, padded
    bin.extend(1u16.to_le_bytes()); // 124..126
    bin.extend([0, 0]);
    bin.extend([1.0f32, 0.0, 1.0].iter().flat_map(|v| v.to_le_bytes())); // 128..140
    bin
}

pub fn seed_json(bin_len: usize) -> Value {
    json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "extensionsRequired": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"children": [1, 2], "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0.5,0,0,1]},
            {"mesh": 0, "translation": [0, 0, -1], "rotation": [0, 0.38268343, 0, 0.9238795], "scale": [2, 2, 2]},
            {"mesh": 1, "children": [3]},
            {"camera": 0, "translation": [0, 0, 5]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1, 1]}}],
        "meshes": [
            {"name": "quad", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]},
            {"primitives": [
                {"attributes": {"POSITION": 0}, "indices": 3},
                {"attributes": {"POSITION": 5}, "indices": 4},
                {"attributes": {"POSITION": 0}, "mode": 1}
            ]}
        ],
        "buffers": [{"byteLength": bin_len}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 24, "target": 34962},
            {"buffer": 0, "byteOffset": 96, "byteLength": 12, "target": 34963},
            {"buffer": 0, "byteOffset": 108, "byteLength": 12},
            {"buffer": 0, "byteOffset": 120, "byteLength": 3},
            {"buffer": 0, "byteOffset": 124, "byteLength": 2},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12}
        ],
        "accessors": [
            {"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5125, "count": 3, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5121, "count": 3, "type": "SCALAR"},
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 1],
             "sparse": {"count": 1, "indices": {"bufferView": 4, "componentType": 5123},
                        "values": {"bufferView": 5}}}
        ]
    })
}

/// A binary glTF: 12-byte header, JSON chunk (space padded), BIN chunk
/// (zero padded), lengths little-endian.
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |bytes: &[u8], with: u8| {
        let mut v = bytes.to_vec();
        v.resize(bytes.len().div_ceil(4) * 4, with);
        v
    };
    let (json, bin) = (pad(json, b' '), pad(bin, 0));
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

/// Standard base64 with padding, for `data:` URIs.
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            let sextet = (n >> (18 - 6 * k)) & 63;
            out.push(if k <= chunk.len() { ABC[sextet as usize] as char } else { '=' });
        }
    }
    out
}

/// The files of one case: the main file's bytes and, for `GltfWithBin`,
/// the sidecar's.
pub struct Files {
    pub main: Vec<u8>,
    pub sidecar: Option<Vec<u8>>,
}

/// Writes `json` and `bin` in `container`, pointing buffer 0 at the data
/// (unless a mutation already replaced or removed buffer 0's entry).
pub fn assemble(container: Container, mut json: Value, bin: Vec<u8>) -> Files {
    let buffer0 = json.pointer_mut("/buffers/0").filter(|b| b.is_object());
    match container {
        Container::Glb => Files { main: glb(&to_bytes(&json), &bin), sidecar: None },
        Container::GltfWithBin => {
            if let Some(b) = buffer0 {
                b.as_object_mut().unwrap().entry("uri").or_insert(Value::from(SIDECAR));
            }
            Files { main: to_bytes(&json), sidecar: Some(bin) }
        }
        Container::GltfDataUri => {
            if let Some(b) = buffer0 {
                let uri = format!("data:application/octet-stream;base64,{}", base64(&bin));
                b.as_object_mut().unwrap().entry("uri").or_insert(Value::from(uri));
            }
            Files { main: to_bytes(&json), sidecar: None }
        }
    }
}

fn to_bytes(json: &Value) -> Vec<u8> {
    serde_json::to_vec(json).expect("a JSON value serializes")
}

/// Numbers that break size and index arithmetic in glTF fields.
fn interesting_number(rng: &mut Rng) -> Value {
    match rng.below(24) {
        0 => json!(0),
        1 => json!(1),
        2 => json!(-1),
        3 => json!(3),
        4 => json!(4),
        5 => json!(12),
        6 => json!(24),
        7 => json!(255),
        8 => json!(256),
        9 => json!(65535),
        10 => json!(i32::MAX),
        11 => json!(1u64 << 31),
        12 => json!(u32::MAX),
        13 => json!(1u64 << 32),
        14 => json!(1u64 << 53),
        15 => json!(u64::MAX),
        16 => json!(i64::MIN),
        17 => json!(1e20),
        18 => json!(1e308),
        19 => json!(-1e308),
        20 => json!(0.5),
        21 => json!(u64::MAX / 12 + 1),
        22 => json!(5126),
        _ => json!(rng.below(200)),
    }
}

/// A value of another type than most fields expect.
fn other_type(rng: &mut Rng) -> Value {
    match rng.below(8) {
        0 => Value::Null,
        1 => json!(true),
        2 => json!("x"),
        3 => json!(""),
        4 => json!([]),
        5 => json!({}),
        6 => json!([1, 2, 3]),
        _ => json!({"a": 1}),
    }
}

/// Fields the loader's arithmetic depends on, as JSON paths ('*' = any
/// element of the array there).
const TARGETS: &[&str] = &[
    "accessors/*/count",
    "accessors/*/byteOffset",
    "accessors/*/bufferView",
    "accessors/*/componentType",
    "accessors/*/type",
    "accessors/*/sparse/count",
    "accessors/*/sparse/indices/byteOffset",
    "accessors/*/sparse/indices/bufferView",
    "accessors/*/sparse/indices/componentType",
    "accessors/*/sparse/values/byteOffset",
    "accessors/*/sparse/values/bufferView",
    "bufferViews/*/buffer",
    "bufferViews/*/byteOffset",
    "bufferViews/*/byteLength",
    "bufferViews/*/byteStride",
    "buffers/*/byteLength",
    "nodes/*/mesh",
    "nodes/*/camera",
    "nodes/*/children/*",
    "nodes/*/matrix/*",
    "nodes/*/translation/*",
    "nodes/*/rotation/*",
    "nodes/*/scale/*",
    "meshes/*/primitives/*/attributes/POSITION",
    "meshes/*/primitives/*/attributes/NORMAL",
    "meshes/*/primitives/*/indices",
    "meshes/*/primitives/*/mode",
    "meshes/*/primitives/*/material",
    "scene",
    "scenes/*/nodes/*",
    "cameras/*/perspective/yfov",
];

/// The JSON pointer of `template` with each '*' replaced by a random
/// existing index (`None` when an array on the way is missing or empty).
fn resolve(json: &Value, template: &str, rng: &mut Rng) -> Option<String> {
    let mut at = json;
    let mut pointer = String::new();
    for part in template.split('/') {
        let key = if part == "*" { rng.below(at.as_array()?.len().max(1)).to_string() } else { part.to_string() };
        pointer.push('/');
        pointer.push_str(&key);
        at = match at {
            Value::Array(a) => a.get(key.parse::<usize>().ok()?)?,
            Value::Object(o) => match o.get(&key) {
                Some(v) => v,
                // A missing last field is set (added) as it is.
                None => return Some(pointer),
            },
            _ => return None,
        };
    }
    Some(pointer)
}

/// Sets the value at `pointer`, adding the last key to its object when it
/// is not there.
fn set(json: &mut Value, pointer: &str, value: Value) {
    if let Some(slot) = json.pointer_mut(pointer) {
        *slot = value;
        return;
    }
    let (parent, key) = pointer.rsplit_once('/').unwrap_or(("", pointer));
    if let Some(Value::Object(o)) = json.pointer_mut(parent) {
        o.insert(key.to_string(), value);
    }
}

/// Every JSON pointer in the document down to a depth of 12 (a glTF's
/// fields lie within 7; below that is what deep-nesting edits made, and
/// walking 2000 levels costs depth² in pointer text).
fn all_pointers(json: &Value, prefix: String, out: &mut Vec<String>) {
    if prefix.matches('/').count() < 12 {
        match json {
            Value::Array(a) => a.iter().enumerate().for_each(|(i, v)| all_pointers(v, format!("{prefix}/{i}"), out)),
            Value::Object(o) => o.iter().for_each(|(k, v)| all_pointers(v, format!("{prefix}/{k}"), out)),
            _ => {}
        }
    }
    out.push(prefix);
}

fn delete(json: &mut Value, pointer: &str) {
    let Some((parent, key)) = pointer.rsplit_once('/') else { return };
    match json.pointer_mut(parent) {
        Some(Value::Object(o)) => {
            o.remove(key);
        }
        Some(Value::Array(a)) => {
            if let Some(i) = key.parse::<usize>().ok().filter(|i| *i < a.len()) {
                a.remove(i);
            }
        }
        _ => {}
    }
}

/// `value` wrapped in `depth` arrays or objects.
fn nested(value: Value, depth: usize, objects: bool) -> Value {
    // Built by hand: `json!` would serialize `v` again at every level.
    (0..depth).fold(value, |v, _| {
        if objects {
            Value::Object(std::iter::once(("a".to_string(), v)).collect())
        } else {
            Value::Array(vec![v])
        }
    })
}

/// One edit of the JSON tree.
pub fn mutate_json(rng: &mut Rng, json: &mut Value) {
    let op = rng.below(9);
    edit_json(rng, json, op);
}

/// Edit number `op` (0..9) of the JSON tree.
pub fn edit_json(rng: &mut Rng, json: &mut Value, op: usize) {
    // Any node of the tree, for the edits that are not aimed at a field.
    let any = |json: &Value, rng: &mut Rng| {
        let mut pointers = Vec::new();
        all_pointers(json, String::new(), &mut pointers);
        rng.pick(&pointers).clone()
    };
    match op {
        0 | 1 => {
            if let Some(p) = resolve(json, pick_target(rng), rng) {
                let v = interesting_number(rng);
                set(json, &p, v);
            }
        }
        2 => {
            if let Some(p) = resolve(json, pick_target(rng), rng) {
                let v = other_type(rng);
                set(json, &p, v);
            }
        }
        3 => {
            // Deleting a field the loader needs (a bufferView, a count) or
            // any other key.
            let at = if rng.chance(2) { resolve(json, pick_target(rng), rng) } else { Some(any(json, rng)) };
            if let Some(at) = at {
                delete(json, &at);
            }
        }
        4 => {
            let at = any(json, rng);
            let v = if rng.chance(2) { interesting_number(rng) } else { other_type(rng) };
            set(json, &at, v);
        }
        5 => {
            // Deep nesting, below and beyond serde_json's recursion limit (128).
            let at = any(json, rng);
            let depth = *rng.pick(&[8usize, 64, 120, 127, 200, 2000]);
            // Around a leaf, not the subtree there: nesting a copy of the
            // document inside itself grows each further edit's cost.
            let v = nested(interesting_number(rng), depth, rng.chance(2));
            set(json, &at, v);
        }
        6 => {
            // Cycles and shared children in the node tree.
            let n = json["nodes"].as_array().map_or(0, Vec::len).max(1);
            let (a, b) = (rng.below(n), rng.below(n + 1));
            if let Some(children) = json.pointer_mut(&format!("/nodes/{a}")).and_then(Value::as_object_mut) {
                children.insert("children".into(), json!([b, a]));
            }
        }
        7 => {
            // Long arrays: many nodes, children or primitives (a few
            // hundred: enough to pass any small fixed table, cheap to load).
            let which = *rng.pick(&["/nodes", "/meshes/0/primitives", "/accessors", "/scenes/0/nodes"]);
            if let Some(Value::Array(a)) = json.pointer_mut(which) {
                if let Some(first) = a.first().cloned() {
                    a.extend(std::iter::repeat_n(first, 300));
                }
            }
        }
        _ => {
            // A duplicate of another element of the same array.
            let at = any(json, rng);
            if let Some(Value::Array(a)) = json.pointer_mut(at.rsplit_once('/').map_or("", |p| p.0)) {
                if let Some(v) = a.get(rng.below(a.len())).cloned() {
                    a.push(v);
                }
            }
        }
    }
}

/// One fuzz case: the seed in a random container, 1–4 JSON edits, and now
/// and then byte mutations of the binary buffer or of the finished file.
pub fn case(rng: &mut Rng, container: Container) -> Files {
    let mut bin = seed_bin();
    let mut json = seed_json(bin.len());
    for _ in 0..1 + rng.below(4) {
        mutate_json(rng, &mut json);
    }
    if rng.chance(4) {
        for _ in 0..1 + rng.below(3) {
            mutate_bytes(rng, &mut bin);
        }
    }
    let mut files = assemble(container, json, bin);
    if rng.chance(4) {
        for _ in 0..1 + rng.below(3) {
            mutate_bytes(rng, &mut files.main);
        }
    }
    files
}

/// One of `TARGETS` (a copied `&str`, not a reference to one).
fn pick_target(rng: &mut Rng) -> &'static str {
    rng.pick::<&str>(TARGETS)
}
