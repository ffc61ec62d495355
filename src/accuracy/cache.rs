//! Reference images cached on disk, keyed by everything they depend on:
//! the scene and environment file contents, the camera, the size, spp and
//! seed. A key names its file by a 64-bit FNV-1a hash; the key itself is
//! stored beside the image and checked on load, so a collision is a miss.

use crate::app::reference_io::{sibling, write_reference};
use crate::error::{Error, Result};
use crate::reference::ImageEstimate;
use std::path::{Path, PathBuf};

pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// FNV-1a of a file's bytes, or of the name for built-in scenes (`default`, `generated:N`).
pub fn content_hash(spec: &str) -> u64 {
    let regular = std::path::Path::new(spec).is_file();
    regular.then(|| std::fs::read(spec).ok()).flatten().map(|b| fnv1a(&b)).unwrap_or_else(|| fnv1a(spec.as_bytes()))
}

pub struct ReferenceCache {
    pub dir: PathBuf,
}

impl ReferenceCache {
    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("ref-{:016x}.exr", fnv1a(key.as_bytes())))
    }

    /// The cached image for `key`, if present and written for that key.
    pub fn load(&self, key: &str) -> Option<ImageEstimate> {
        let path = self.path(key);
        // An entry that is not three regular files (a FIFO would block the
        // read for ever) is no entry.
        let files = [sibling(&path, "json"), path.clone(), sibling(&path, "stderr.exr")];
        if files.iter().any(|f| !f.is_file()) {
            return None;
        }
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(sibling(&path, "json")).ok()?).ok()?;
        if meta["key"].as_str() != Some(key) {
            return None;
        }
        let (width, height, mean) = read_exr_rgba(&path).ok()?;
        let (_, _, stderr) = read_exr_rgba(&sibling(&path, "stderr.exr")).ok()?;
        Some(ImageEstimate {
            width,
            height,
            mean,
            stderr,
            rays: meta["rays"].as_u64().unwrap_or(0),
            seconds: meta["seconds"].as_f64().unwrap_or(0.0),
        })
    }

    pub fn store(&self, key: &str, image: &ImageEstimate) -> Result<PathBuf> {
        let path = self.path(key);
        let mut staged = crate::app::output::Staged::new();
        write_reference(&mut staged, &path, image)?;
        let meta = serde_json::json!({"key": key, "rays": image.rays, "seconds": image.seconds,
            "rays_per_second": image.rays_per_second(), "relative_mc_error": image.relative_error()});
        staged.json(&sibling(&path, "json"), &meta)?;
        staged.commit()?;
        Ok(path)
    }
}

/// An RGBA float EXR as written by `output::write_exr_rgba`.
pub fn read_exr_rgba(path: &Path) -> Result<(u32, u32, Vec<[f32; 4]>)> {
    let image = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0f32; 4]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), pos, (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b, a]
        },
    )
    .map_err(|e| Error::file(path, e))?;
    let size = image.layer_data.size;
    let (_, pixels) = image.layer_data.channel_data.pixels;
    Ok((size.width() as u32, size.height() as u32, pixels))
}
