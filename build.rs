//! Compiles every shader in `shaders/` to SPIR-V and embeds it (see
//! `src/shader_compile.rs`, shared with the runtime `--shader-dir` path).

#[path = "src/shader_compile.rs"]
mod shader_compile;
#[path = "src/shared.rs"]
#[allow(dead_code)]
mod shared;

use std::fmt::Write;
use std::path::{Path, PathBuf};

fn main() {
    let dir = Path::new("shaders");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-changed=src/shader_compile.rs");
    println!("cargo:rerun-if-changed=src/shared.rs");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let files = shader_compile::shader_files(dir).unwrap_or_else(|e| panic!("{e}"));
    let mut table = String::from("pub const EMBEDDED: &[(&str, &[u8])] = &[\n");
    let mut errors = Vec::new();
    for f in &files {
        println!("cargo:rerun-if-changed=shaders/{f}");
        match shader_compile::compile_file(dir, f) {
            Ok(words) => {
                let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                let spv = out.join(format!("{f}.spv"));
                std::fs::write(&spv, bytes).unwrap_or_else(|e| panic!("{}: {e}", spv.display()));
                let _ = writeln!(table, "    ({f:?}, include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{f}.spv\"))),");
            }
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        for line in errors.iter().flat_map(|e| e.lines()).filter(|l| !l.trim().is_empty()) {
            println!("cargo:warning={line}");
        }
        panic!("shader compilation failed:\n{}", errors.join("\n"));
    }
    table.push_str("];\n");
    std::fs::write(out.join("shaders.rs"), table).expect("write shaders.rs");
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        println!("cargo:rerun-if-changed={}", entry.path().display());
    }
}
