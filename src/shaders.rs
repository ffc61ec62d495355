//! Where SPIR-V comes from: embedded at build time (the committed
//! `shaders/spirv/`, or this build's own compile with the feature
//! `shader-compiler`), or compiled from a directory at start-up
//! (`--shader-dir`, feature `shader-compiler`) so a shader experiment needs
//! no rebuild.

use crate::error::{Error, Result};
use crate::gpu::Spirv;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

pub struct Shaders {
    dir: Option<PathBuf>,
    /// `shader_source::source_hash` of the sources these shaders were
    /// compiled from (the profile's `settings.shaders`).
    source_hash: String,
    cache: Mutex<HashMap<String, Vec<u32>>>,
}

impl Shaders {
    pub fn embedded() -> Self {
        Shaders { dir: None, source_hash: crate::provenance::EMBEDDED_SHADER_HASH.into(), cache: Mutex::default() }
    }

    /// Compiles every shader in `dir` now, so errors surface at start-up
    /// with file and line, not halfway through a frame.
    #[cfg(feature = "shader-compiler")]
    pub fn from_dir(dir: PathBuf) -> Result<Self> {
        let files = crate::shader_source::shader_files(&dir).map_err(Error::Shader)?;
        if files.is_empty() {
            return Err(Error::file(&dir, "--shader-dir holds no .vert/.frag/.geom/.comp files"));
        }
        // Hashed before compiling: what the compiler read, were a file to change meanwhile.
        let source_hash = crate::shader_source::source_hash(&dir).map_err(Error::Shader)?;
        let mut cache = HashMap::new();
        for f in files {
            log::info!("compiling {}", dir.join(&f).display());
            let words = crate::shader_compile::compile_file(&dir, &f).map_err(Error::Shader)?;
            cache.insert(f, words);
        }
        Ok(Shaders { dir: Some(dir), source_hash, cache: Mutex::new(cache) })
    }

    /// Without the feature `shader-compiler` this build has no GLSL
    /// compiler: `--shader-dir` is refused by name, before any work.
    #[cfg(not(feature = "shader-compiler"))]
    pub fn from_dir(dir: PathBuf) -> Result<Self> {
        // A folder that cannot be read is named as such, as with the compiler.
        crate::shader_source::shader_files(&dir).map_err(Error::Shader)?;
        Err(Error::file(
            &dir,
            "--shader-dir needs a build with the shader compiler: rebuild with `--features shader-compiler` \
             (builds glslang from source, about 12 more minutes on 2 cores)",
        ))
    }

    /// The hash of the shader sources in use (embedded or `--shader-dir`).
    pub fn source_hash(&self) -> &str {
        &self.source_hash
    }

    /// The SPIR-V of shader file `name` (e.g. `resolve.comp`).
    pub fn get(&self, name: &str) -> Result<Spirv> {
        let words = self.words(name)?;
        Ok(Spirv { name: name.into(), words })
    }

    fn words(&self, name: &str) -> Result<Vec<u32>> {
        if let Some(words) = self.cache.lock().ok().and_then(|c| c.get(name).cloned()) {
            return Ok(words);
        }
        if let Some(dir) = &self.dir {
            return Err(Error::file(dir.join(name), "shader not found in --shader-dir"));
        }
        let bytes = embedded::EMBEDDED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| *b)
            .ok_or_else(|| Error::Shader(format!("{name}: not embedded in this build")))?;
        let words = ash::util::read_spv(&mut std::io::Cursor::new(bytes))
            .map_err(|e| Error::Shader(format!("{name}: invalid SPIR-V: {e}")))?;
        if let Ok(mut c) = self.cache.lock() {
            c.insert(name.into(), words.clone());
        }
        Ok(words)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::reflect;

    #[test]
    fn every_embedded_shader_reflects() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        let files = crate::shader_source::shader_files(&dir).expect("shader list");
        assert!(!files.is_empty());
        let shaders = Shaders::embedded();
        let mut reflected = std::collections::HashMap::new();
        for f in &files {
            let words = shaders.get(f).unwrap_or_else(|e| panic!("{f}: {e}")).words;
            let r = reflect::reflect(&words).unwrap_or_else(|e| panic!("{f}: {e}"));
            let model = match f.rsplit('.').next() {
                Some("vert") => 0,
                Some("geom") => 3,
                Some("frag") => 4,
                _ => 5,
            };
            assert_eq!(r.execution_model, model, "{f}");
            if model == 5 {
                assert!(r.local_size.is_some(), "{f}: compute shader without a local size");
            } else {
                assert_eq!(r.local_size, None, "{f}");
            }
            println!(
                "{f}: push {:?}, local size {:?}, shared {} bytes",
                r.push_constant_size, r.local_size, r.workgroup_bytes
            );
            for b in &r.bindings {
                println!(
                    "  set {} binding {}: {} `{}` dim {:?} count {}",
                    b.set, b.binding, b.kind, b.name, b.dim, b.count
                );
            }
            reflected.insert(f.as_str(), r);
        }
        // The graphics pipelines' stages agree with one another.
        for stages in [&["gbuffer.vert", "gbuffer.frag"][..], &["voxelize.vert", "voxelize.geom", "voxelize.frag"]] {
            let rs: Vec<reflect::Reflection> = stages.iter().filter_map(|s| reflected.get(s).cloned()).collect();
            if rs.len() == stages.len() {
                reflect::merge(&rs).unwrap_or_else(|e| panic!("{stages:?}: {e}"));
            }
        }
    }
}
