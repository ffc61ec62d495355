//! GLSL → SPIR-V with shaderc (feature `shader-compiler`). Shared verbatim
//! by `build.rs` (which, with the feature, compiles `shaders/` itself
//! instead of embedding the committed SPIR-V), by `--shader-dir` (which
//! compiles from disk at start-up), by `examples/build_spirv.rs` (which
//! refreshes the committed SPIR-V) and by `tests/spirv.rs` (which fails
//! when the committed SPIR-V is not what these options make), so every
//! path sees the same options and includes.

use std::path::Path;

pub fn compile_file(dir: &Path, file: &str) -> Result<Vec<u32>, String> {
    let path = dir.join(file);
    let source = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let kind = match Path::new(file).extension().and_then(|e| e.to_str()) {
        Some("vert") => shaderc::ShaderKind::Vertex,
        Some("frag") => shaderc::ShaderKind::Fragment,
        Some("geom") => shaderc::ShaderKind::Geometry,
        Some("comp") => shaderc::ShaderKind::Compute,
        _ => return Err(format!("{}: unknown shader stage (expected .vert/.frag/.geom/.comp)", path.display())),
    };
    let compiler = shaderc::Compiler::new().ok_or("shaderc: could not create a compiler")?;
    let mut options = shaderc::CompileOptions::new().ok_or("shaderc: could not create options")?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_3 as u32);
    options.set_target_spirv(shaderc::SpirvVersion::V1_6);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    // No debug info: with it the optimizer keeps debug-friendly code and
    // lavapipe's resolve ran 9× slower (measured 2026-12-16), so refusals
    // name bindings by number and kind (names where the SPIR-V kept them).
    options.set_warnings_as_errors();
    // The limits and codes the Rust side shares with the shaders (one source).
    for (name, value) in super::shader_constants::DEFINES {
        options.add_macro_definition(name, Some(&format!("{value}u")));
    }
    let name = path.display().to_string();
    let includes = std::sync::Mutex::new(Includes { chain: vec![name.clone()], count: 0, bytes: 0 });
    let include_dir = dir.to_path_buf();
    options.set_include_callback(move |included, _kind, from, _depth| {
        let mut includes = includes.lock().map_err(|_| "include state poisoned".to_string())?;
        includes.resolve(&include_dir, included, from)
    });
    compiler
        .compile_into_spirv(&source, kind, &name, "main", Some(&options))
        .map(|a| a.as_binary().to_vec())
        // shaderc reports "file:line: error: ..." lines; keep them as they are.
        .map_err(|e| e.to_string())
}

/// Deepest `#include` chain a shader may have: dirocc's own go 3 deep. A
/// shader that included itself went on until 6.2 GB were taken and the
/// process was killed; glslang sets no limit of its own.
pub const MAX_INCLUDE_DEPTH: usize = 32;
/// Most `#include`s resolved, and bytes they hold, in one shader: include
/// guards keep real shaders far below (dirocc's largest: 11 includes, about
/// 90 kB), and a file that includes another twice without guards, over
/// the allowed depth, would otherwise expand 2^32-fold.
pub const MAX_INCLUDES: usize = 4096;
pub const MAX_INCLUDED_BYTES: usize = 16 << 20;

/// The includes of one compile: the chain from the shader to the file
/// being read, and what has been read.
struct Includes {
    chain: Vec<String>,
    count: usize,
    bytes: usize,
}

impl Includes {
    /// `#include "included"` in `from` (the shader or a resolved include),
    /// read from `dir`. glslang reads depth-first, so the chain is the one
    /// up to `from`; a file reached again through its own chain is a cycle
    /// that no include guard stopped (a guarded one never reads it again
    /// past the limit).
    fn resolve(&mut self, dir: &Path, included: &str, from: &str) -> Result<shaderc::ResolvedInclude, String> {
        let at = self.chain.iter().rposition(|c| c == from).unwrap_or(0);
        self.chain.truncate(at + 1);
        let path = dir.join(included);
        let resolved = path.display().to_string();
        let names = |chain: &[String]| chain.iter().map(|c| file_name(c)).collect::<Vec<_>>().join(" → ");
        if self.chain.len() > MAX_INCLUDE_DEPTH {
            return Err(format!(
                "{from}: #include \"{included}\" nests includes deeper than {MAX_INCLUDE_DEPTH}: {} → {included}",
                names(&self.chain)
            ));
        }
        let content = std::fs::read_to_string(&path).map_err(|e| format!("{from}: cannot include {included}: {e}"))?;
        // A file reached again through its own chain loops unless an
        // include guard empties it the second time.
        if let Some(first) = self.chain.iter().position(|c| *c == resolved) {
            if !has_include_guard(&content) {
                return Err(format!(
                    "{from}: #include \"{included}\" forms a cycle: {} → {included}, and {included} has no include \
                     guard (#ifndef NAME, #define NAME before anything else) to stop it",
                    names(&self.chain[first..])
                ));
            }
        }
        self.count += 1;
        self.bytes += content.len();
        if self.count > MAX_INCLUDES || self.bytes > MAX_INCLUDED_BYTES {
            return Err(format!(
                "{from}: #include \"{included}\": {} includes of {} bytes in all, above the limit of \
                 {MAX_INCLUDES} includes or {MAX_INCLUDED_BYTES} bytes (a file included more than once \
                 without an include guard?)",
                self.count, self.bytes
            ));
        }
        self.chain.push(resolved.clone());
        Ok(shaderc::ResolvedInclude { resolved_name: resolved, content })
    }
}

/// Whether `text` opens with `#ifndef NAME` then `#define NAME` (blank
/// lines and `//` comments aside): a classic include guard.
fn has_include_guard(text: &str) -> bool {
    let mut lines = text.lines().map(|l| l.split("//").next().unwrap_or("").trim()).filter(|l| !l.is_empty());
    let word = |line: Option<&str>, directive: &str| {
        line.and_then(|l| l.strip_prefix('#'))
            .map(str::trim_start)
            .and_then(|l| l.strip_prefix(directive))
            .map(str::trim)
            .map(str::to_string)
    };
    match (word(lines.next(), "ifndef"), word(lines.next(), "define")) {
        (Some(a), Some(b)) => !a.is_empty() && b.split_whitespace().next() == Some(a.as_str()),
        _ => false,
    }
}

fn file_name(path: &str) -> &str {
    Path::new(path).file_name().and_then(|n| n.to_str()).unwrap_or(path)
}

/// Every shader of `dir` compiled, by file name (sorted); all the
/// compiler's errors joined when any file fails.
pub fn compile_all(dir: &Path) -> Result<Vec<(String, Vec<u32>)>, String> {
    let files = super::shader_source::shader_files(dir)?;
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for f in files {
        match compile_file(dir, &f) {
            Ok(words) => out.push((f, words)),
            Err(e) => errors.push(e),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors.join("\n"))
    }
}

/// SPIR-V words as the little-endian bytes a `.spv` file holds.
pub fn spv_bytes(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A folder of its own holding `files` (name, text).
    fn shader_dir(tag: &str, files: &[(&str, String)]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("dirocc-includes-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        dir
    }

    const MAIN: &str = "#version 460\nlayout(local_size_x = 1) in;\nvoid main() {}\n";

    /// A compute shader that includes `file` after its `#version`.
    fn including(file: &str) -> String {
        MAIN.replace("\nlayout", &format!("\n#include \"{file}\"\nlayout"))
    }

    /// A shader that includes itself took 6.2 GB before it was killed;
    /// a cycle through two files the same. Both are refused naming the
    /// file and the cycle, as is a chain deeper than the limit.
    #[test]
    fn include_cycles_and_depth_are_refused_naming_the_files() {
        let dir = shader_dir("self", &[("loop.comp", including("loop.comp"))]);
        let err = compile_file(&dir, "loop.comp").unwrap_err();
        assert!(err.contains("forms a cycle: loop.comp → loop.comp, and loop.comp has no include guard"), "{err}");
        assert_eq!(err.matches(": error: ").count(), 1, "one error, not one per level:\n{err}");

        let dir = shader_dir(
            "pair",
            &[
                ("main.comp", including("a.glsl")),
                ("a.glsl", "#include \"b.glsl\"\n".to_string()),
                ("b.glsl", "#include \"a.glsl\"\n".to_string()),
            ],
        );
        let err = compile_file(&dir, "main.comp").unwrap_err();
        assert!(err.contains("forms a cycle: a.glsl → b.glsl → a.glsl"), "{err}");

        // A chain of distinct files one deeper than the limit.
        let mut files: Vec<(String, String)> = (0..=MAX_INCLUDE_DEPTH)
            .map(|i| (format!("d{i}.glsl"), format!("#include \"d{}.glsl\"\n", i + 1)))
            .collect();
        files.push((format!("d{}.glsl", MAX_INCLUDE_DEPTH + 1), String::new()));
        files.push(("deep.comp".into(), including("d0.glsl")));
        let files: Vec<(&str, String)> = files.iter().map(|(n, t)| (n.as_str(), t.clone())).collect();
        let dir = shader_dir("deep", &files);
        let err = compile_file(&dir, "deep.comp").unwrap_err();
        assert!(err.contains(&format!("deeper than {MAX_INCLUDE_DEPTH}")), "{err}");

        // Include guards stop a cycle: that compiles.
        let guarded = "#ifndef G_GLSL\n#define G_GLSL\n#include \"g.glsl\"\n#endif\n".to_string();
        let dir = shader_dir("guarded", &[("g.glsl", guarded), ("main.comp", including("g.glsl"))]);
        compile_file(&dir, "main.comp").unwrap();
    }
}
