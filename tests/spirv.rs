//! The committed SPIR-V (`shaders/spirv/`) is exactly what the shader
//! compiler makes of `shaders/` and `src/shared.rs` today: every file
//! recompiled and compared byte for byte, the recorded source hash equal to
//! the sources', and no `.spv` without its shader. Needs the feature
//! `shader-compiler` (CI runs it); the default build checks the hash alone
//! (`build.rs`). Refresh with
//! `cargo run --release --features shader-compiler --example build_spirv`.

use dirocc::shader_compile::{compile_all, spv_bytes};
use dirocc::shader_source::{source_hash, SPIRV_DIR, SPIRV_HASH_FILE};
use std::path::Path;

#[test]
fn committed_spirv_is_what_the_compiler_makes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shaders = root.join("shaders");
    let committed = root.join(SPIRV_DIR);
    let compiled = compile_all(&shaders).unwrap_or_else(|e| panic!("{e}"));
    assert!(compiled.len() >= 20, "only {} shaders compiled", compiled.len());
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
    for entry in std::fs::read_dir(&committed).expect("shaders/spirv").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".spv") && !expected.contains(&name) {
            stale.push(format!("{name}: no shader of that name"));
        }
    }
    let recorded = std::fs::read_to_string(committed.join(SPIRV_HASH_FILE)).unwrap_or_default();
    let hash = source_hash(&shaders).expect("source hash");
    if recorded.trim() != hash {
        stale.push(format!("{SPIRV_HASH_FILE}: records {:?}, sources hash to {hash}", recorded.trim()));
    }
    assert!(
        stale.is_empty(),
        "shaders/spirv/ is stale (refresh: cargo run --release --features shader-compiler --example build_spirv):\n{}",
        stale.join("\n")
    );
}
