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

/// Checks a command's output paths before any work: none is an existing
/// directory, each one's folder exists, and no two flags name one file
/// (`--profile X --out X` used to leave JSON where the image was). A
/// failure then costs nothing and writes nothing.
pub fn check_outputs(outputs: &[(&str, &Path)]) -> Result<()> {
    for (i, (flag, path)) in outputs.iter().enumerate() {
        if path.is_dir() {
            return Err(Error::file(path, format!("{flag} names a directory; give a file path")));
        }
        let folder = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !folder.is_dir() {
            return Err(Error::file(path, format!("{flag}: the folder {} does not exist", folder.display())));
        }
        let same = |other: &Path| {
            other == *path
                || matches!((other.canonicalize(), path.canonicalize()), (Ok(a), Ok(b)) if a == b)
                || (other.file_name() == path.file_name()
                    && matches!((other.parent().map(|p| p.canonicalize()), folder.canonicalize()),
                        (Some(Ok(a)), Ok(b)) if a == b))
        };
        if let Some((other_flag, _)) = outputs[..i].iter().find(|(_, other)| same(other)) {
            return Err(Error::file(path, format!("{other_flag} and {flag} name the same file")));
        }
    }
    Ok(())
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// Writes `images` to `path`, in the format its extension names.
pub fn write_image(path: &Path, images: &FrameImages) -> Result<()> {
    match ImageFormat::from_path(path)? {
        ImageFormat::Png => write_atomically(path, |tmp| write_png(tmp, images)),
        ImageFormat::Exr => write_exr_rgba(path, images.width, images.height, &images.hdr),
    }
}

/// Writes linear RGBA float pixels (row-major, row 0 at the top) as OpenEXR.
pub fn write_exr_rgba(path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> Result<()> {
    if pixels.len() != width as usize * height as usize {
        return Err(Error::file(path, format!("{} pixels for a {width}x{height} image", pixels.len())));
    }
    write_atomically(path, |tmp| {
        let w = width as usize;
        exr::prelude::write_rgba_file(tmp, w, height as usize, |x, y| {
            let p = pixels[y * w + x];
            (p[0], p[1], p[2], p[3])
        })
        .map_err(|e| e.to_string())
    })
}

/// Runs `write` on a temporary file beside `path`, then renames it into
/// place; on failure the temporary file is removed and `path` is untouched.
fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> std::result::Result<(), String>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create directory: {e}")))?;
    }
    let tmp = temp_path(path);
    match write(&tmp) {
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
