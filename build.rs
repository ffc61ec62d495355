//! Embeds the SPIR-V of every shader in `shaders/` and the provenance a
//! profile records (design.md §6): the git commit the binary was built
//! from, whether the sources differed from it, and the hash of the shader
//! sources.
//!
//! The SPIR-V is committed under `shaders/spirv/` with the hash of the
//! sources it was built from, so a build needs no shader compiler: this
//! script only checks that hash against the sources and refuses a stale
//! set by name. With the feature `shader-compiler` it compiles `shaders/`
//! itself (`src/shader_compile.rs`, shared with `--shader-dir`), embeds
//! that, and warns when the committed set differs.

#[cfg(feature = "shader-compiler")]
#[path = "src/shader_compile.rs"]
mod shader_compile;
#[path = "src/shader_constants.rs"]
#[allow(dead_code)]
mod shader_constants;
#[path = "src/shader_source.rs"]
#[allow(dead_code)]
mod shader_source;

use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What the dirty check compares against the commit (and what reruns this
/// script): the inputs of the binary, not the docs or tests.
const BUILD_INPUTS: [&str; 5] = ["src", "shaders", "build.rs", "Cargo.toml", "Cargo.lock"];

/// The command that refreshes the committed SPIR-V.
const REFRESH: &str = "cargo run --release --features shader-compiler --example build_spirv";

fn main() {
    let dir = Path::new("shaders");
    for input in BUILD_INPUTS {
        println!("cargo:rerun-if-changed={input}");
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let hash = shader_source::source_hash(dir).unwrap_or_else(|e| panic!("{e}"));
    println!("cargo:rustc-env=DIROCC_SHADER_SOURCE_HASH={hash}");
    embed_git();
    let files = shader_source::shader_files(dir).unwrap_or_else(|e| panic!("{e}"));
    let committed = committed_hash();
    #[cfg(feature = "shader-compiler")]
    {
        if committed.as_deref() != Some(hash.as_str()) {
            println!("cargo:warning=shaders/spirv/ was not built from these sources; this build embeds its own compile (refresh with `{REFRESH}`)");
        }
        compile_shaders(dir, &files, &hash, &out);
    }
    #[cfg(not(feature = "shader-compiler"))]
    {
        if committed.as_deref() != Some(hash.as_str()) {
            panic!(
                "{}/ was built from other shader sources than shaders/ and src/shader_constants.rs hold now \
                 (recorded {}, sources {hash}): refresh it with `{REFRESH}`, \
                 or build with `--features shader-compiler` to compile the shaders in this build",
                shader_source::SPIRV_DIR,
                committed.as_deref().unwrap_or("nothing"),
            );
        }
        let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
        let spirv = root.join(shader_source::SPIRV_DIR);
        let paths: Vec<PathBuf> = files.iter().map(|f| spirv.join(format!("{f}.spv"))).collect();
        if let Some(missing) = paths.iter().find(|p| !p.is_file()) {
            panic!("{} is missing: refresh shaders/spirv/ with `{REFRESH}`", missing.display());
        }
        write_table(&files, &paths, &out);
    }
}

/// The source hash recorded beside the committed SPIR-V, if any.
fn committed_hash() -> Option<String> {
    let path = Path::new(shader_source::SPIRV_DIR).join(shader_source::SPIRV_HASH_FILE);
    std::fs::read_to_string(path).ok().map(|s| s.trim().to_string())
}

/// `shaders.rs` in OUT_DIR: the table of (file name, SPIR-V bytes).
fn write_table(files: &[String], paths: &[PathBuf], out: &Path) {
    let mut table = String::from("pub const EMBEDDED: &[(&str, &[u8])] = &[\n");
    for (f, p) in files.iter().zip(paths) {
        let _ = writeln!(table, "    ({f:?}, include_bytes!({:?})),", p.display().to_string());
    }
    table.push_str("];\n");
    std::fs::write(out.join("shaders.rs"), table).expect("write shaders.rs");
}

/// Compiles `shaders/` into OUT_DIR (feature `shader-compiler`). Edits
/// under src/ rerun this script (for the dirty flag); the SPIR-V is rebuilt
/// only when what it is compiled from changed: the sources, the compile
/// options, or this script's build (a new shaderc).
#[cfg(feature = "shader-compiler")]
fn compile_shaders(dir: &Path, files: &[String], hash: &str, out: &Path) {
    let paths: Vec<PathBuf> = files.iter().map(|f| out.join(format!("{f}.spv"))).collect();
    let script = std::env::current_exe().and_then(std::fs::metadata).and_then(|m| m.modified());
    let options = std::fs::read_to_string("src/shader_compile.rs").unwrap_or_default();
    let key = format!("{hash}\n{script:?}\n{options}");
    let key_path = out.join("shaders.key");
    let fresh = std::fs::read_to_string(&key_path).ok().as_deref() == Some(key.as_str());
    if !(fresh && out.join("shaders.rs").exists() && paths.iter().all(|p| p.exists())) {
        let compiled = shader_compile::compile_all(dir).unwrap_or_else(|errors| {
            for line in errors.lines().filter(|l| !l.trim().is_empty()) {
                println!("cargo:warning={line}");
            }
            panic!("shader compilation failed:\n{errors}");
        });
        for ((_, words), p) in compiled.iter().zip(&paths) {
            std::fs::write(p, shader_compile::spv_bytes(words)).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
        std::fs::write(&key_path, key).expect("write shaders.key");
    }
    write_table(files, &paths, out);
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
