//! Refreshes the committed SPIR-V: compiles every shader in `shaders/` as
//! the build does (`src/shader_compile.rs`) and writes `shaders/spirv/`
//! with the hash of the sources it was built from. Run it after editing a
//! shader or `src/shared.rs`:
//!
//! ```text
//! cargo run --release --features shader-compiler --example build_spirv
//! ```
//!
//! Stale `.spv` files (of shaders that no longer exist) are removed;
//! nothing is written unless every shader compiles.

use dirocc::shader_compile::{compile_all, spv_bytes};
use dirocc::shader_source::{source_hash, SPIRV_DIR, SPIRV_HASH_FILE};
use std::path::Path;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shaders = root.join("shaders");
    let out = root.join(SPIRV_DIR);
    let hash = source_hash(&shaders)?;
    let compiled = compile_all(&shaders)?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let keep: Vec<String> = compiled.iter().map(|(f, _)| format!("{f}.spv")).collect();
    for entry in std::fs::read_dir(&out).map_err(|e| format!("{}: {e}", out.display()))?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".spv") && !keep.contains(&name) {
            std::fs::remove_file(entry.path()).map_err(|e| format!("{}: {e}", entry.path().display()))?;
            println!("removed {name}");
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
    println!("{} shaders, {changed} changed; {SPIRV_DIR} built from {hash}", compiled.len());
    Ok(())
}
