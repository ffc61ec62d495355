//! The sector maps a run reads from and stores into the disk cache
//! (`SectorCache`), so a second run under the same environment and
//! settings skips the prefilter.

use super::sector_cache::SectorCache;
use super::RenderArgs;
use crate::error::Result;
use crate::renderer::Renderer;
use std::path::PathBuf;

impl RenderArgs {
    /// The sector-map cache's folder, if this run uses one.
    pub fn sector_cache(&self) -> Option<PathBuf> {
        match (self.no_cache, &self.cache_dir) {
            (true, _) => None,
            (false, Some(dir)) => Some(dir.clone()),
            (false, None) => self.default_cache.then(SectorCache::default_dir).flatten(),
        }
    }
}

/// Loads the sector maps from `cache` when it holds this run's; an entry
/// that cannot be used is reported and prefiltered anew.
pub fn load_cached_maps(cache: &SectorCache, key: &str, r: &mut Renderer) -> Result<bool> {
    let Some(texels) = r.sector_maps_texels() else { return Ok(false) };
    match cache.load(key, texels) {
        Ok(Some(maps)) => {
            let path = cache.path(key).display().to_string();
            r.load_sector_maps(&maps, &path)?;
            eprintln!("sector maps loaded from cache {path}");
            Ok(true)
        }
        Ok(None) => {
            // Progress for a one-off step of seconds on a software device.
            eprintln!("sector maps not cached yet: the first frame that reads them prefilters them (once per environment and settings)");
            Ok(false)
        }
        Err(e) => {
            log::warn!("{e}; prefiltering instead");
            Ok(false)
        }
    }
}

/// Stores the maps the first frame prefiltered. A cache that cannot be
/// written costs the next run a prefilter, not this run its image.
pub fn store_cached_maps(cache: &SectorCache, key: &str, r: &mut Renderer) -> Result<()> {
    let Some(maps) = r.read_sector_maps()? else { return Ok(()) };
    match cache.store(key, &maps) {
        Ok(path) => eprintln!("sector maps cached as {}", path.display()),
        Err(e) => log::warn!("{e}; the next run prefilters again"),
    }
    Ok(())
}
