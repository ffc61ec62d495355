//! Writing rendered images: PNG (tonemapped sRGB) or EXR (linear RGBA float,
//! A = 1 on geometry and 0 on background). Written to a temporary file beside
//! the target and renamed, so a failure never leaves a half-written image.

use crate::error::{Error, Result};
use crate::renderer::FrameImages;
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Exr,
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Result<ImageFormat> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("exr") => Ok(ImageFormat::Exr),
            _ => Err(Error::file(path, "output must end in .png (tonemapped) or .exr (linear)")),
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// Writes `images` to `path`, in the format its extension names.
pub fn write_image(path: &Path, images: &FrameImages) -> Result<()> {
    let format = ImageFormat::from_path(path)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create directory: {e}")))?;
    }
    let tmp = temp_path(path);
    let result = match format {
        ImageFormat::Png => write_png(&tmp, images),
        ImageFormat::Exr => write_exr(&tmp, images),
    };
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| Error::file(path, format!("cannot move into place: {e}"))),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(Error::file(path, e))
        }
    }
}

fn write_png(path: &Path, images: &FrameImages) -> std::result::Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), images.width, images.height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    w.write_image_data(&images.display).map_err(|e| e.to_string())?;
    w.finish().map_err(|e| e.to_string())
}

fn write_exr(path: &Path, images: &FrameImages) -> std::result::Result<(), String> {
    let (w, h) = (images.width as usize, images.height as usize);
    exr::prelude::write_rgba_file(path, w, h, |x, y| {
        let p = images.hdr[y * w + x];
        (p[0], p[1], p[2], p[3])
    })
    .map_err(|e| e.to_string())
}
