//! GLSL → SPIR-V with shaderc. Shared verbatim by `build.rs` (which embeds
//! the SPIR-V in the binary) and by `--shader-dir` (which compiles from disk
//! at start-up), so both paths see the same options and includes.

use std::path::Path;

/// Shader stages by file extension.
pub const EXTENSIONS: [&str; 4] = ["vert", "frag", "geom", "comp"];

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
    for (name, value) in super::shared::DEFINES {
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

/// Every compilable shader file in `dir`, sorted.
pub fn shader_files(dir: &Path) -> Result<Vec<String>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| Path::new(f).extension().and_then(|e| e.to_str()).map(|e| EXTENSIONS.contains(&e)).unwrap_or(false))
        .collect();
    files.sort();
    Ok(files)
}

/// FNV-1a (64 bit) of every file in `dir` (sorted by name; name, length and
/// bytes of each, so a rename or a moved byte changes it) and of the shared
/// defines: what a shader build reads. The profile records it, for the
/// embedded shaders (hashed by `build.rs`) and for `--shader-dir` alike, so
/// two profiles say whether they ran the same shader sources.
pub fn source_hash(dir: &Path) -> Result<String, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files: Vec<std::path::PathBuf> =
        entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    let mut h = Fnv1a::default();
    for path in files {
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        h.write(name.as_bytes());
        h.write(&(bytes.len() as u64).to_le_bytes());
        h.write(&bytes);
    }
    for (name, value) in super::shared::DEFINES {
        h.write(name.as_bytes());
        h.write(&value.to_le_bytes());
    }
    Ok(format!("fnv1a64:{:016x}", h.0))
}

/// FNV-1a, 64 bits: content keys (shader sources, the sector-map cache).
pub(crate) struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    pub(crate) fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ *b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
}
