//! Compiles every shader in `shaders/` to SPIR-V and embeds it (see
//! `src/shader_compile.rs`, shared with the runtime `--shader-dir` path),
//! and embeds the provenance a profile records (design.md §6): the git
//! commit the binary was built from, whether the sources differed from it,
//! and the hash of the shader sources.

#[path = "src/shader_compile.rs"]
mod shader_compile;
#[path = "src/shared.rs"]
#[allow(dead_code)]
mod shared;

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What the dirty check compares against the commit (and what reruns this
/// script): the inputs of the binary, not the docs or tests.
const BUILD_INPUTS: [&str; 5] = ["src", "shaders", "build.rs", "Cargo.toml", "Cargo.lock"];

fn main() {
    let dir = Path::new("shaders");
    for input in BUILD_INPUTS {
        println!("cargo:rerun-if-changed={input}");
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let hash = shader_compile::source_hash(dir).unwrap_or_else(|e| panic!("{e}"));
    println!("cargo:rustc-env=DIROCC_SHADER_SOURCE_HASH={hash}");
    embed_git();
    // Edits under src/ rerun this script (for the dirty flag); the SPIR-V
    // is rebuilt only when what it is compiled from changed: the sources,
    // the compile options, or this script's build (a new shaderc).
    let script = std::env::current_exe().and_then(std::fs::metadata).and_then(|m| m.modified());
    let options = std::fs::read_to_string("src/shader_compile.rs").unwrap_or_default();
    let key = format!("{hash}\n{script:?}\n{options}");
    let key_path = out.join("shaders.key");
    if std::fs::read_to_string(&key_path).ok().as_deref() == Some(key.as_str()) && out.join("shaders.rs").exists() {
        return;
    }
    compile_shaders(dir, &out);
    std::fs::write(&key_path, key).expect("write shaders.key");
}

fn compile_shaders(dir: &Path, out: &Path) {
    let files = shader_compile::shader_files(dir).unwrap_or_else(|e| panic!("{e}"));
    let mut table = String::from("pub const EMBEDDED: &[(&str, &[u8])] = &[\n");
    let mut errors = Vec::new();
    for f in &files {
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
}

/// `DIROCC_GIT_COMMIT` (the HEAD commit, or "unknown" outside a git
/// checkout or without git) and `DIROCC_GIT_DIRTY` ("true" when the build
/// inputs differ from that commit, "unknown" when it cannot be told).
fn embed_git() {
    let git = |args: &[&str]| -> Option<String> {
        let out = Command::new("git").args(args).output().ok()?;
        out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "HEAD"]);
    let dirty = commit.as_ref().and_then(|_| {
        let mut args = vec!["diff", "--no-ext-diff", "--quiet", "HEAD", "--"];
        args.extend(BUILD_INPUTS);
        // --quiet: exit 0 = same as HEAD, 1 = differs, anything else = could not tell.
        Command::new("git").args(&args).status().ok()?.code().and_then(|c| match c {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        })
    });
    // A new commit or checkout changes HEAD or the branch it names.
    for name in ["HEAD", "packed-refs"] {
        if let Some(p) = git(&["rev-parse", "--git-path", name]).filter(|p| Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        if let Some(p) = git(&["rev-parse", "--git-path", &branch]).filter(|p| Path::new(p).exists()) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rustc-env=DIROCC_GIT_COMMIT={}", commit.unwrap_or_else(|| "unknown".into()));
    println!("cargo:rustc-env=DIROCC_GIT_DIRTY={}", dirty.map(|d| d.to_string()).unwrap_or_else(|| "unknown".into()));
}
