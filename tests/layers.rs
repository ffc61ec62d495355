//! The layers of `src/` and the direction of their imports (design.md §1):
//! commands → application support → host renderer → core → passes →
//! graph → GPU and the CPU-side model → base. Every top-level module of
//! `src/` has a layer here; a module may use `crate::` paths of its own
//! layer or below, never above, and no set of top-level modules imports
//! itself round a circle. Reads the sources as text (every `crate::NAME`
//! path outside comments, test code included), so it needs no build
//! information and fails on the first upward import a change adds.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each top-level module of `src/`, by layer (higher imports lower).
const LAYERS: &[(u32, &[&str])] = &[
    (7, &["commands"]),
    (6, &["app", "accuracy", "viewer", "reference", "hard_cases"]),
    (5, &["renderer"]),
    (4, &["occlusion_core"]),
    (3, &["passes", "scene_gpu"]),
    (2, &["graph", "profile"]),
    (1, &["gpu", "shaders", "scene", "env", "camera", "hemisphere", "occlusion", "voxel", "npy"]),
    (0, &["error", "shader_constants", "shader_source", "shader_compile", "provenance"]),
];

fn layer_of(module: &str) -> Option<u32> {
    LAYERS.iter().find(|(_, ms)| ms.contains(&module)).map(|(l, _)| *l)
}

/// Text without `//` comments (doc comments name modules of any layer).
fn code(text: &str) -> String {
    text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The top-level modules a source text names through `crate::`, including
/// those inside `crate::{a, b::c}` groups.
fn imports(text: &str) -> BTreeSet<String> {
    let code = code(text);
    let mut found = BTreeSet::new();
    let ident = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
    for (i, _) in code.match_indices("crate::") {
        if code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue; // `dirocc_crate::`, not ours
        }
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            for item in group.split(',') {
                let name = ident(item.trim());
                if !name.is_empty() {
                    found.insert(name);
                }
            }
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// (importing module, imported module) → the files that make the edge.
fn edges() -> BTreeMap<(String, String), Vec<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut edges: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().and_then(|e| e.to_str()) != Some("rs") {
                continue;
            }
            let rel = path.strip_prefix(&src).unwrap().to_string_lossy().into_owned();
            let top = rel.split('/').next().unwrap().trim_end_matches(".rs").to_string();
            if top == "lib" || top == "main" {
                continue;
            }
            for m in imports(&std::fs::read_to_string(&path).unwrap()) {
                if m != top {
                    edges.entry((top.clone(), m)).or_default().push(rel.clone());
                }
            }
        }
    }
    edges
}

#[test]
fn every_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&src).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().trim_end_matches(".rs").to_string();
        if name != "lib" && name != "main" && layer_of(&name).is_none() {
            missing.push(name);
        }
    }
    assert!(missing.is_empty(), "give these modules of src/ a layer in tests/layers.rs: {missing:?}");
}

#[test]
fn imports_point_down() {
    let edges = edges();
    // The reader sees the imports that hold the tree together (a reader
    // that found none would pass anything).
    for (from, to) in [("passes", "graph"), ("graph", "gpu"), ("commands", "app"), ("occlusion_core", "passes")] {
        assert!(edges.contains_key(&(from.into(), to.into())), "{from} → {to} not found");
    }
    let mut upward = Vec::new();
    for ((from, to), files) in &edges {
        let (Some(a), Some(b)) = (layer_of(from), layer_of(to)) else { continue };
        if b > a {
            upward.push(format!("{from} (layer {a}) imports {to} (layer {b}) in {}", files.join(", ")));
        }
    }
    assert!(upward.is_empty(), "imports that point up:\n{}", upward.join("\n"));
}

#[test]
fn no_import_circles() {
    let edges = edges();
    let modules: BTreeSet<&str> = edges.keys().flat_map(|(a, b)| [a.as_str(), b.as_str()]).collect();
    let next = |m: &str| -> Vec<&str> { edges.keys().filter(|(a, _)| a == m).map(|(_, b)| b.as_str()).collect() };
    // A circle through `start`: a path from one of its imports back to it.
    let mut circles = Vec::new();
    for &start in &modules {
        let mut path = vec![start];
        let mut seen = BTreeSet::new();
        fn walk<'a>(
            at: &'a str,
            start: &str,
            next: &dyn Fn(&str) -> Vec<&'a str>,
            path: &mut Vec<&'a str>,
            seen: &mut BTreeSet<&'a str>,
        ) -> bool {
            for n in next(at) {
                if n == start {
                    return true;
                }
                if seen.insert(n) {
                    path.push(n);
                    if walk(n, start, next, path, seen) {
                        return true;
                    }
                    path.pop();
                }
            }
            false
        }
        if walk(start, start, &next, &mut path, &mut seen) {
            path.push(start);
            circles.push(path.join(" → "));
        }
    }
    assert!(circles.is_empty(), "import circles:\n{}", circles.join("\n"));
}

/// The reader's own cases: groups, nested paths, comments and other
/// crates' names.
#[test]
fn the_reader_finds_crate_paths() {
    let text = "use crate::{gpu::Gpu, graph};\nuse crate::passes::x; // crate::commands\nlet a = my_crate::app;";
    let found: Vec<String> = imports(text).into_iter().collect();
    assert_eq!(found, ["gpu", "graph", "passes"]);
}
