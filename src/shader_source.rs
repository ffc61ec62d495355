//! What a shader build reads, without a compiler: the shader files of a
//! folder and the hash of their sources. `build.rs` includes this file on
//! its own (to check the committed SPIR-V against the sources), and so do
//! the library (the profile's `settings.shaders`, content keys) and
//! `shader_compile` (the optional compiler).

use std::path::Path;

/// Shader stages by file extension.
pub const EXTENSIONS: [&str; 4] = ["vert", "frag", "geom", "comp"];

/// Where the SPIR-V built from `shaders/` is committed, relative to the
/// crate root, and the file there that records the hash of the sources it
/// was built from.
pub const SPIRV_DIR: &str = "shaders/spirv";
pub const SPIRV_HASH_FILE: &str = "SOURCE_HASH";

/// Every folder of GLSL whose SPIR-V is committed, and where: dirocc's own
/// shaders, and the example host's G-buffer (`examples/engine_integration.rs`).
/// `examples/build_spirv.rs` refreshes them all; `tests/spirv.rs` checks them.
pub const COMMITTED_SPIRV: [(&str, &str); 2] = [("shaders", SPIRV_DIR), ("examples/shaders", "examples/shaders/spirv")];

/// A committed shader's SPIR-V words (`file` as `resolve.comp`), for the
/// tests of the layers below `crate::shaders`.
#[cfg(test)]
pub(crate) fn committed_words(file: &str) -> Vec<u32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(SPIRV_DIR).join(format!("{file}.spv"));
    let mut file = std::fs::File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ash::util::read_spv(&mut file).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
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
/// two profiles say whether they ran the same shader sources. Folders in
/// `dir` (the committed SPIR-V) are not read.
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
    for (name, value) in super::shader_constants::DEFINES {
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
