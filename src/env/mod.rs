//! Environment maps: equirectangular (lat-long) linear radiance, with the
//! direction mapping of design.md §3 kept here as the single CPU source.

mod clamp;
#[cfg(feature = "loaders")]
mod exr_io;
pub mod lights;
mod mapping;
mod twin;

pub use crate::error::EnvError;

/// The HDRI used when no environment is given (CC0, Poly Haven; see
/// assets/README.md).
pub const DEFAULT_ENV: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/env/sky.exr");

pub use clamp::ClampReport;
pub use mapping::{direction_to_uv, prefiltered_direction, row_solid_angle, texel_direction, uv_to_direction};
pub use twin::{irradiance_reference, irradiance_reference_many};

/// Largest map accepted, in texels: 2^26 (16384 × 4096). The sector
/// prefilter's row tables take 36 bytes a texel in each of two storage
/// buffers, and no device binds more than 4 GiB (the range is a u32): a
/// larger map could never be prefiltered, and a 16384 × 8192 file was
/// decoded (6.2 GB) before the device refused it. Checked on the header,
/// before any texel is read; a corrupt header can claim any size.
pub const MAX_TEXELS: usize = 1 << 26;

/// Largest radiance magnitude a texel may have. The prefilters sum texels
/// in f32, weighted by solid angles of at most 4π in all; any sum of up to
/// `MAX_TEXELS` texels under this bound, weighted or not, stays below
/// `f32::MAX` (a 3e38 texel turned whole images into NaN and Inf). Real
/// suns are below 1e6.
pub const MAX_RADIANCE: f32 = 1e30;
/// The fewest texels (W, H) of a map read from a file (`EnvMap::refined`).
pub const MIN_SIZE: [u32; 2] = [32, 16];
const _: () = assert!((MAX_RADIANCE as f64) * (MAX_TEXELS as f64) < f32::MAX as f64);

/// An equirectangular environment map. Row 0 is the top (+Y); texels are
/// RGBA with A = 1 and every channel finite and >= 0 (guaranteed by the
/// constructors, which clamp and report in `clamp`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvMap {
    /// Where it came from (a path, or a name the caller gave).
    pub name: String,
    /// Texels per row (longitude).
    pub width: u32,
    /// Rows (latitude, +Y up at row 0).
    pub height: u32,
    /// Row-major radiance, row 0 at the top.
    pub texels: Vec<[f32; 4]>,
    /// What the constructor clamped (non-finite or negative texels).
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
        let (texels, clamp) = sanitize(name, width, rgb)?;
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

    /// The same radiance on at least `MIN_SIZE` texels: each texel repeated
    /// over a block of kx × ky, which holds the same piecewise-constant sky
    /// (a texel's solid angle is the sum of its block's). The prefilters
    /// integrate by texel centres, πL(1 + Δθ²/8) for a constant sky: a 1×1
    /// map gave E/π = 0.0085 for L = 1, against 1 (0.48 % off at 16 rows).
    /// `load_exr` refines what it reads; maps made in code are the caller's
    /// to size (`env::twin` states the quadrature's error by size).
    fn refined(self) -> EnvMap {
        let [min_w, min_h] = MIN_SIZE;
        let (kx, ky) = (min_w.div_ceil(self.width.max(1)), min_h.div_ceil(self.height.max(1)));
        if kx == 1 && ky == 1 {
            return self;
        }
        let (width, height) = (self.width * kx, self.height * ky);
        log::info!(
            "env {}: {}×{} texels repeated to {width}×{height} for the prefilters",
            self.name,
            self.width,
            self.height
        );
        let texels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x / kx, y / ky)))
            .map(|(x, y)| self.texels[(y * self.width + x) as usize])
            .collect();
        EnvMap { width, height, texels, ..self }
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

/// Refuses radiance beyond `MAX_RADIANCE` and maps with no positive
/// radiance, then clamps the rest as [`clamp::clamp_texels`] does (logging
/// what that changed). `rgb` holds `width` texels per row.
fn sanitize(name: &str, width: u32, rgb: &[[f32; 3]]) -> Result<(Vec<[f32; 4]>, ClampReport), EnvError> {
    let too_bright = |c: &[f32; 3]| c.iter().find(|v| v.is_finite() && v.abs() > MAX_RADIANCE).copied();
    if let Some((i, value)) = rgb.iter().enumerate().find_map(|(i, c)| too_bright(c).map(|v| (i, v))) {
        let w = width.max(1) as usize;
        let (x, y) = (i % w, i / w);
        return Err(EnvError::TooBright { name: name.to_string(), x, y, value, limit: MAX_RADIANCE });
    }
    let height = (rgb.len() / width.max(1) as usize) as u32;
    let (texels, clamp) = clamp::clamp_texels(width, height, rgb);
    clamp.check_lit(name)?;
    clamp.warn_if_dirty(name);
    Ok((texels, clamp))
}

/// Why a `width`×`height` map is not the 2:1 a lat-long map is, if it is
/// not (its texels then span unequal angles across and down, and the sky
/// comes out stretched). A 1×1 map is a constant sky and fine.
pub fn aspect_warning(width: u32, height: u32) -> Option<String> {
    let ok = (width, height) == (1, 1) || width as u64 == 2 * height as u64;
    (!ok).then(|| {
        format!("a lat-long map is 2:1 (width = 2 × height), this one is {width}×{height}; it is used as is, stretched")
    })
}

/// Widest and narrowest width ÷ height of a map read from a file: within
/// 4× of a lat-long map's 2:1 either way (such maps load stretched, with
/// `aspect_warning`). The sector prefilter's work grows with the rows, not
/// the texels: a 3×16383 map took 142 s and 3×2048 17.5 s, against 1.1 s
/// for the 314×157 of as many texels and 4.9 s for 2048×1024 (lavapipe, 2
/// cores). Within these bounds a map has at most 2× the rows of the 2:1
/// map of as many texels (√(2 / aspect) at the narrow end).
pub const ASPECT_RANGE: (f64, f64) = (0.5, 8.0);

/// Refuses a map whose width ÷ height is outside `ASPECT_RANGE`, naming
/// the 2:1 size with about as many texels (a 1×1 constant sky is fine).
pub(crate) fn check_aspect(name: &str, width: usize, height: usize) -> Result<(), EnvError> {
    let aspect = width as f64 / height.max(1) as f64;
    if (width, height) == (1, 1) || (ASPECT_RANGE.0..=ASPECT_RANGE.1).contains(&aspect) {
        return Ok(());
    }
    let h = (((width * height) as f64 / 2.0).sqrt().round() as usize).max(1);
    Err(EnvError::FarFromTwoToOne { name: name.to_string(), width, height, suggested: [2 * h, h] })
}

fn check_size(name: &str, width: usize, height: usize) -> Result<(), EnvError> {
    if width == 0 || height == 0 {
        return Err(EnvError::ZeroSize { name: name.to_string(), width, height });
    }
    if width.checked_mul(height).is_none_or(|n| n > MAX_TEXELS) {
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
        let err = EnvMap::from_rgb("sky", 0, 0, &[]).unwrap_err().to_string();
        assert_eq!(err, "env sky: 0×0 image; a map needs at least one texel");
    }

    /// A 3e38 texel used to pass and turn the prefilter sums into Inf/NaN.
    #[test]
    fn radiance_beyond_the_bound_is_refused_with_the_texel() {
        let mut rgb = vec![[1.0f32; 3]; 8];
        rgb[6] = [1.0, 3e38, 1.0];
        let err = EnvMap::from_rgb("hot.exr", 4, 2, &rgb).unwrap_err();
        assert!(matches!(err, EnvError::TooBright { x: 2, y: 1, .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("hot.exr") && msg.contains("(2, 1)") && msg.contains("3e38"), "{msg}");
        rgb[6] = [1.0, MAX_RADIANCE, -MAX_RADIANCE];
        EnvMap::from_rgb("at the bound", 4, 2, &rgb).unwrap();
    }

    /// A 16384 × 8192 map is refused by its size alone (the header), not
    /// after 6.2 GB of decoding by the device's binding range.
    #[test]
    fn maps_no_device_could_prefilter_are_refused_by_size() {
        let err = check_size("huge.exr", 16384, 8192).unwrap_err();
        assert!(matches!(err, EnvError::TooLarge { .. }) && err.to_string().contains("huge.exr"), "{err}");
        check_size("at the limit", 16384, 4096).unwrap();
    }

    #[test]
    fn an_unlit_map_is_refused() {
        let err = EnvMap::from_rgb("night", 2, 1, &[[-1.0, 0.0, 0.0], [f32::NAN; 3]]).unwrap_err();
        assert!(matches!(err, EnvError::Unlit { negative: 1, non_finite: 1, .. }), "{err}");
        assert!(err.to_string().contains("nothing would light the scene"), "{err}");
    }

    #[test]
    fn maps_that_are_not_two_to_one_are_named() {
        assert_eq!(aspect_warning(64, 32), None);
        assert_eq!(aspect_warning(1, 1), None, "a constant sky");
        let w = aspect_warning(4, 4).unwrap();
        assert!(w.contains("2:1") && w.contains("4×4"), "{w}");
        assert!(aspect_warning(2, 4).is_some() && aspect_warning(1, 2).is_some());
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
