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
    let include_dir = dir.to_path_buf();
    options.set_include_callback(move |name, _kind, from, _depth| {
        let p = include_dir.join(name);
        std::fs::read_to_string(&p)
            .map(|content| shaderc::ResolvedInclude { resolved_name: p.display().to_string(), content })
            .map_err(|e| format!("{from}: cannot include {name}: {e}"))
    });
    let name = path.display().to_string();
    compiler
        .compile_into_spirv(&source, kind, &name, "main", Some(&options))
        .map(|a| a.as_binary().to_vec())
        // shaderc reports "file:line: error: ..." lines; keep them as they are.
        .map_err(|e| e.to_string())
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
