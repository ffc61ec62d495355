//! Environment maps: equirectangular (lat-long) linear radiance, with the
//! direction mapping of design.md §3 kept here as the single CPU source.

mod clamp;
mod exr_io;
pub mod lights;
mod mapping;
mod reference;

use std::path::PathBuf;

pub use clamp::ClampReport;
pub use mapping::{direction_to_uv, prefiltered_direction, row_solid_angle, texel_direction, uv_to_direction};
pub use reference::{irradiance_reference, irradiance_reference_many};

/// Largest map accepted, in texels: 16384 x 16384. A corrupt header can
/// claim any size, and the allocation would abort rather than fail.
pub const MAX_TEXELS: usize = 1 << 28;

#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("env {}: cannot read file: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("env {}: not a readable OpenEXR image: {reason}", path.display())]
    Decode { path: PathBuf, reason: String },
    #[error("env {}: no layer has R, G and B channels (channels found: {found})", path.display())]
    MissingChannels { path: PathBuf, found: String },
    #[error("env {name}: image has zero size ({width}x{height})")]
    ZeroSize { name: String, width: usize, height: usize },
    #[error("env {name}: {width}x{height} exceeds the limit of {limit} texels")]
    TooLarge { name: String, width: usize, height: usize, limit: usize },
    #[error("env {name}: {width}x{height} needs {expected} texels, got {got}")]
    SizeMismatch { name: String, width: u32, height: u32, expected: usize, got: usize },
    #[error("env {}: cannot write OpenEXR: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
    #[error("env {}: {what}", path.display())]
    NotAFile { path: PathBuf, what: String },
}

/// An equirectangular environment map. Row 0 is the top (+Y); texels are
/// RGBA with A = 1 and every channel finite and >= 0 (guaranteed by the
/// constructors, which clamp and report in `clamp`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvMap {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 4]>,
    pub clamp: ClampReport,
}

impl EnvMap {
    /// Builds a map from row-major RGB radiance, clamping negative and
    /// non-finite channels to 0 (logged with the energy they carried).
    pub fn from_rgb(name: &str, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<EnvMap, EnvError> {
        check_size(name, width as usize, height as usize)?;
        let expected = width as usize * height as usize;
        if rgb.len() != expected {
            return Err(EnvError::SizeMismatch { name: name.to_string(), width, height, expected, got: rgb.len() });
        }
        let (texels, clamp) = clamp::clamp_texels(width, height, rgb);
        clamp.warn_if_dirty(name);
        Ok(EnvMap { name: name.to_string(), width, height, texels, clamp })
    }

    /// A uniform sky (the white-furnace input). A zero dimension is raised
    /// to 1 and a negative or non-finite channel becomes 0, so this cannot
    /// fail; `clamp` records whatever was changed.
    pub fn constant(width: u32, height: u32, rgb: [f32; 3]) -> EnvMap {
        let (width, height) = (width.max(1), height.max(1));
        let count = width as usize * height as usize;
        let (texels, clamp) = clamp::clamp_texels(width, height, &vec![rgb; count]);
        EnvMap { name: format!("constant({}, {}, {})", rgb[0], rgb[1], rgb[2]), width, height, texels, clamp }
    }

    /// Texel lookup with sampler semantics: x wraps (longitude is periodic),
    /// y clamps to the poles. An empty map reads as black.
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        if self.width == 0 || self.height == 0 {
            return [0.0, 0.0, 0.0, 1.0];
        }
        let x = x % self.width;
        let y = y.min(self.height - 1);
        self.texels.get(y as usize * self.width as usize + x as usize).copied().unwrap_or([0.0, 0.0, 0.0, 1.0])
    }
}

fn check_size(name: &str, width: usize, height: usize) -> Result<(), EnvError> {
    if width == 0 || height == 0 {
        return Err(EnvError::ZeroSize { name: name.to_string(), width, height });
    }
    if width.checked_mul(height).map_or(true, |n| n > MAX_TEXELS) {
        return Err(EnvError::TooLarge { name: name.to_string(), width, height, limit: MAX_TEXELS });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_rgb_rejects_size_mismatch_and_zero_size() {
        let err = EnvMap::from_rgb("sky", 4, 2, &[[1.0; 3]; 7]).unwrap_err();
        assert!(matches!(err, EnvError::SizeMismatch { expected: 8, got: 7, .. }));
        assert!(err.to_string().contains("sky"), "{err}");
        let err = EnvMap::from_rgb("sky", 0, 2, &[]).unwrap_err();
        assert!(matches!(err, EnvError::ZeroSize { .. }), "{err}");
    }

    #[test]
    fn constant_is_clean_and_texel_addressing_wraps_and_clamps() {
        let env = EnvMap::constant(8, 4, [0.5, 1.0, 2.0]);
        assert!(env.clamp.is_clean());
        assert_eq!(env.texels.len(), 32);
        assert_eq!(env.texel(3, 2), [0.5, 1.0, 2.0, 1.0]);
        assert_eq!(env.texel(8 + 3, 99), env.texel(3, 3));
        let dirty = EnvMap::constant(0, 0, [-1.0, f32::NAN, 1.0]);
        assert_eq!((dirty.width, dirty.height), (1, 1));
        assert_eq!(dirty.texel(0, 0), [0.0, 0.0, 1.0, 1.0]);
        assert!(!dirty.clamp.is_clean());
    }
}
