//! The ray-traced reference at a render's G-buffer: the surfaces it is
//! integrated at, and its files (the mean and, beside it, its standard
//! error). Shared by `dirocc reference`, `decompose` and the sweep's cache.

use super::output::Staged;
use super::{Loaded, RenderArgs};
use crate::error::Result;
use crate::occlusion::Method;
use crate::reference::{ImageEstimate, Surface};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// The G-buffer's covered pixels as surfaces, row-major (None = background).
pub fn surfaces_of(gb: &crate::renderer::GBufferCapture) -> Vec<Option<Surface>> {
    gb.position
        .iter()
        .zip(&gb.normal)
        .map(|(p, n)| {
            let normal = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize_or_zero();
            (p[3] > 0.0 && normal != DVec3::ZERO)
                .then(|| Surface { position: DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64), normal })
        })
        .collect()
}

/// The G-buffer a render with `args` shades (drawn with method none: no
/// voxels, no prefilter).
pub fn gbuffer(loaded: &Loaded, args: &RenderArgs) -> Result<crate::renderer::GBufferCapture> {
    let mut plain = args.clone();
    plain.core.method = Method::None;
    plain.frame.debug_view = None;
    let mut r = loaded.renderer(&plain)?;
    r.settings.capture = true;
    r.render_frame(true)?;
    r.read_gbuffer()
}

/// `NAME.exr` → `NAME.SUFFIX`.
pub fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{stem}.{suffix}"))
}

/// Stages the mean at `out` and the standard error beside it: committed
/// together, so there is never a mean without its error bars.
pub fn write_reference(staged: &mut Staged, out: &Path, image: &ImageEstimate) -> Result<()> {
    staged.exr_rgba(&sibling(out, "stderr.exr"), image.width, image.height, &image.stderr)?;
    staged.exr_rgba(out, image.width, image.height, &image.mean)
}
