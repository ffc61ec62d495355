//! The CLI's disk cache of sector maps. The prefilter depends only on the
//! environment and a few settings, so a run whose key
//! (`OcclusionCore::sector_maps_key`) was seen before loads the maps
//! instead of prefiltering them; the profile's "left out" list says so
//! ("loaded from cache PATH"). `--no-cache` prefilters anyway (to time it)
//! and stores nothing.
//!
//! One file per key, `sector-maps-KEY.bin`: the magic `DIROCCSM`, format
//! version and texel count (u32 LE each), a digest of the texel bytes
//! (u64 LE), then the RGBA f32 texels. Written to a temporary name and
//! renamed, so a reader sees a whole file or none.

use crate::error::{Error, Result};
use crate::shader_source::Fnv1a;
use std::path::PathBuf;

const MAGIC: &[u8; 8] = b"DIROCCSM";
const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 4 + 8;

pub struct SectorCache {
    dir: PathBuf,
}

fn digest(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::default();
    h.write(bytes);
    h.0
}

impl SectorCache {
    pub fn new(dir: PathBuf) -> Self {
        SectorCache { dir }
    }

    /// `$DIROCC_CACHE_DIR`, else `$XDG_CACHE_HOME/dirocc`, else
    /// `$HOME/.cache/dirocc` (None without any of them).
    pub fn default_dir() -> Option<PathBuf> {
        let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
        var("DIROCC_CACHE_DIR")
            .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("dirocc")))
            .or_else(|| var("HOME").map(|d| d.join(".cache").join("dirocc")))
    }

    pub fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("sector-maps-{key}.bin"))
    }

    /// The maps stored under `key`: None when there is no such file; an
    /// error names the file when it is not a whole, intact entry of
    /// `texels` texels (the caller prefilters instead).
    pub fn load(&self, key: &str, texels: usize) -> Result<Option<Vec<[f32; 4]>>> {
        let path = self.path(key);
        // Reading a FIFO left in the cache would block for ever.
        if let Some(what) = crate::error::not_a_regular_file(&path, "a cache entry") {
            return Err(Error::file(&path, format!("not a usable cache entry: {what}")));
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(Error::file(&path, format!("cannot read: {e}"))),
        };
        let bad = |what: &str| Err(Error::file(&path, format!("not a usable cache entry: {what}")));
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return bad("no DIROCCSM header");
        }
        let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
        if u32_at(8) != VERSION {
            return bad(&format!("format version {}, this build reads {VERSION}", u32_at(8)));
        }
        if u32_at(12) as usize != texels || bytes.len() != HEADER + texels * 16 {
            return bad(&format!("{} bytes for {} texels, the maps have {texels}", bytes.len(), u32_at(12)));
        }
        let body = &bytes[HEADER..];
        if u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes")) != digest(body) {
            return bad("the texels do not match their digest");
        }
        Ok(Some(
            body.chunks_exact(16)
                .map(|c| std::array::from_fn(|i| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().expect("4 bytes"))))
                .collect(),
        ))
    }

    /// Stores `maps` under `key` (creating the folder); returns the path.
    pub fn store(&self, key: &str, maps: &[[f32; 4]]) -> Result<PathBuf> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::file(&self.dir, format!("cannot create: {e}")))?;
        let body: &[u8] = bytemuck::cast_slice(maps);
        let mut bytes = Vec::with_capacity(HEADER + body.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&(maps.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&digest(body).to_le_bytes());
        bytes.extend_from_slice(body);
        let path = self.path(key);
        let temp = self.dir.join(format!(".sector-maps-{key}.{}.partial", std::process::id()));
        let written = std::fs::write(&temp, &bytes).and_then(|_| std::fs::rename(&temp, &path));
        written.map_err(|e| {
            let _ = std::fs::remove_file(&temp);
            Error::file(&path, format!("cannot write: {e}"))
        })?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dirocc-cache-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn an_entry_reads_back_and_a_damaged_one_is_refused_by_name() {
        let cache = SectorCache::new(temp_dir("roundtrip"));
        let maps: Vec<[f32; 4]> = (0..40).map(|i| [i as f32, 0.5, 1e-30, 1.0]).collect();
        assert_eq!(cache.load("k", 40).unwrap(), None, "nothing stored yet");
        let path = cache.store("k", &maps).unwrap();
        assert_eq!(cache.load("k", 40).unwrap(), Some(maps.clone()));
        let mut bytes = std::fs::read(&path).unwrap();
        // Another texel count, a flipped texel bit, a truncation: each refused.
        assert!(cache.load("k", 41).is_err());
        bytes[HEADER + 5] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        let err = cache.load("k", 40).unwrap_err().to_string();
        assert!(err.contains("digest") && err.contains("sector-maps-k.bin"), "{err}");
        std::fs::write(&path, &bytes[..HEADER + 3]).unwrap();
        assert!(cache.load("k", 40).is_err());
        let left: Vec<_> = std::fs::read_dir(&cache.dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 1, "no temporary file left: {left:?}");
    }
}
