//! Refreshes the committed SPIR-V: compiles every shader of each folder in
//! `shader_source::COMMITTED_SPIRV` as the build does
//! (`src/shader_compile.rs`) and writes its `spirv/` folder with the hash
//! of the sources it was built from. Run it after editing a shader or
//! `src/shader_constants.rs`:
//!
//! ```text
//! cargo run --release --features shader-compiler --example build_spirv
//! ```
//!
//! Stale `.spv` files (of shaders that no longer exist) are removed;
//! nothing is written for a folder unless every shader in it compiles.

use dirocc::shader_compile::{compile_all, spv_bytes};
use dirocc::shader_source::{source_hash, COMMITTED_SPIRV, SPIRV_HASH_FILE};
use std::path::Path;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (sources, spirv) in COMMITTED_SPIRV {
        if let Err(e) = refresh(&root.join(sources), &root.join(spirv)) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}

fn refresh(sources: &Path, out: &Path) -> Result<(), String> {
    let hash = source_hash(sources)?;
    let compiled = compile_all(sources)?;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let keep: Vec<String> = compiled.iter().map(|(f, _)| format!("{f}.spv")).collect();
    for entry in std::fs::read_dir(out).map_err(|e| format!("{}: {e}", out.display()))?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".spv") && !keep.contains(&name) {
            std::fs::remove_file(entry.path()).map_err(|e| format!("{}: {e}", entry.path().display()))?;
            println!("removed {}", entry.path().display());
        }
    }
    let mut changed = 0;
    for (f, words) in &compiled {
        let path = out.join(format!("{f}.spv"));
        let bytes = spv_bytes(words);
        if std::fs::read(&path).ok().as_deref() != Some(bytes.as_slice()) {
            std::fs::write(&path, &bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            changed += 1;
        }
    }
    let hash_path = out.join(SPIRV_HASH_FILE);
    std::fs::write(&hash_path, format!("{hash}\n")).map_err(|e| format!("{}: {e}", hash_path.display()))?;
    println!("{}: {} shaders, {changed} changed; built from {hash}", out.display(), compiled.len());
    Ok(())
}
