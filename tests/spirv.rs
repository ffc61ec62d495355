//! The committed SPIR-V (`shaders/spirv/`, `examples/shaders/spirv/`) is
//! exactly what the shader compiler makes of its sources and
//! `src/shader_constants.rs` today: every file recompiled and compared byte for byte,
//! the recorded source hash equal to the sources', and no `.spv` without
//! its shader. Needs the feature `shader-compiler` (CI runs it); the
//! default build checks dirocc's hash alone (`build.rs`). Refresh with
//! `cargo run --release --features shader-compiler --example build_spirv`.

use dirocc::shader_compile::{compile_all, spv_bytes};
use dirocc::shader_source::{source_hash, COMMITTED_SPIRV, SPIRV_HASH_FILE};
use std::path::Path;

/// What differs between the SPIR-V committed in `committed` and a fresh
/// compile of `sources`.
fn stale(sources: &Path, committed: &Path) -> Vec<String> {
    let compiled = compile_all(sources).unwrap_or_else(|e| panic!("{e}"));
    assert!(!compiled.is_empty(), "{}: no shaders", sources.display());
    let mut stale = Vec::new();
    for (f, words) in &compiled {
        let path = committed.join(format!("{f}.spv"));
        match std::fs::read(&path) {
            Ok(bytes) if bytes == spv_bytes(words) => {}
            Ok(bytes) => stale.push(format!("{f}: {} committed bytes, {} compiled", bytes.len(), words.len() * 4)),
            Err(e) => stale.push(format!("{}: {e}", path.display())),
        }
    }
    let expected: Vec<String> = compiled.iter().map(|(f, _)| format!("{f}.spv")).collect();
    for entry in std::fs::read_dir(committed).expect("committed SPIR-V folder").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".spv") && !expected.contains(&name) {
            stale.push(format!("{name}: no shader of that name"));
        }
    }
    let recorded = std::fs::read_to_string(committed.join(SPIRV_HASH_FILE)).unwrap_or_default();
    let hash = source_hash(sources).expect("source hash");
    if recorded.trim() != hash {
        stale.push(format!("{SPIRV_HASH_FILE}: records {:?}, sources hash to {hash}", recorded.trim()));
    }
    stale
}

#[test]
fn committed_spirv_is_what_the_compiler_makes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = Vec::new();
    for (sources, committed) in COMMITTED_SPIRV {
        all.extend(stale(&root.join(sources), &root.join(committed)).into_iter().map(|s| format!("{committed}/{s}")));
    }
    assert!(
        all.is_empty(),
        "committed SPIR-V is stale (refresh: cargo run --release --features shader-compiler --example build_spirv):\n{}",
        all.join("\n")
    );
}

/// The check has teeth: one flipped byte in a copy of the committed set is
/// reported by file name.
#[test]
fn a_changed_byte_is_found() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let copy = std::env::temp_dir().join(format!("dirocc-spirv-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&copy);
    std::fs::create_dir_all(&copy).unwrap();
    for entry in std::fs::read_dir(root.join("examples/shaders/spirv")).unwrap().flatten() {
        std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
    }
    let victim = copy.join("host_gbuffer.frag.spv");
    let mut bytes = std::fs::read(&victim).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&victim, bytes).unwrap();
    let found = stale(&root.join("examples/shaders"), &copy);
    std::fs::remove_dir_all(&copy).unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].starts_with("host_gbuffer.frag:"), "{found:?}");
}
