//! Writing a command's outputs: rendered images (PNG, tonemapped sRGB, or
//! EXR, linear RGBA float with A = 1 on geometry and 0 on background), JSON
//! and binary files. One writer, [`Staged`], used by every command: each
//! output goes to a temporary file beside the file it names and is renamed
//! into place only once every output of the command was written, so a
//! failure leaves neither a half-written file nor some outputs without the
//! others.

use crate::error::{Error, Result};
use crate::renderer::FrameImages;
use std::path::{Path, PathBuf};

/// Symbolic links followed before giving up on a path, as Linux's MAXSYMLINKS.
const MAX_LINKS: usize = 40;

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
/// directory, the folder of the file each names (a symbolic link's target)
/// exists, and no two flags name one file (`--profile X --out X` used to
/// leave JSON where the image was). A failure then costs nothing and
/// writes nothing.
pub fn check_outputs(outputs: &[(&str, &Path)]) -> Result<()> {
    let mut resolved: Vec<(&str, PathBuf)> = Vec::new();
    for (flag, path) in outputs {
        if path.is_dir() {
            return Err(Error::file(path, format!("{flag} names a directory; give a file path")));
        }
        let target = link_target(path)?;
        let folder = folder_of(&target);
        if !folder.is_dir() {
            let via =
                if target != *path { format!(" (the link's target {})", target.display()) } else { String::new() };
            // `--out FILE/x.png`: say the file is in the way, not that a folder is missing.
            if let Some(file) = folder.ancestors().find(|a| a.is_file()) {
                return Err(Error::file(path, format!("{flag}: {} is a file, not a folder{via}", file.display())));
            }
            return Err(Error::file(path, format!("{flag}: the folder {} does not exist{via}", folder.display())));
        }
        // The outputs are renamed into place: over a device or a FIFO that
        // would replace it with a plain file (as root, /dev/null itself).
        if let Some(what) = crate::error::not_a_regular_file(&target, "a file") {
            return Err(Error::file(path, format!("{flag}: {} {what}; give a file path", target.display())));
        }
        // Compared where they lead: a dangling link to another output's path
        // names that file too.
        let real = folder.canonicalize().map(|f| f.join(target.file_name().unwrap_or_default())).unwrap_or(target);
        if let Some((other_flag, _)) = resolved.iter().find(|(_, other)| *other == real) {
            return Err(Error::file(path, format!("{other_flag} and {flag} name the same file")));
        }
        resolved.push((flag, real));
    }
    Ok(())
}

/// The folder a file path lies in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// The file `path` names: itself, or the end of its chain of symbolic links
/// (which need not exist yet). Writing there keeps the link a link; renaming
/// onto the link itself would replace it with a plain file.
fn link_target(path: &Path) -> Result<PathBuf> {
    let mut target = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&target) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let next = std::fs::read_link(&target)
                    .map_err(|e| Error::file(path, format!("cannot read the symbolic link: {e}")))?;
                target = folder_of(&target).join(next);
            }
            _ => return Ok(target),
        }
    }
    Err(Error::file(path, format!("more than {MAX_LINKS} symbolic links in a chain (a loop?)")))
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // A name near the 255-byte limit would fail as the temporary's
    // ("File name too long" for a valid --out); those get a hashed name.
    if name.len() + ".partial".len() + 1 > 255 {
        let mut h = crate::shader_source::Fnv1a::default();
        h.write(name.as_bytes());
        return path.with_file_name(format!(".{:016x}.partial", h.0));
    }
    path.with_file_name(format!(".{name}.partial"))
}

/// A command's outputs written so far, each in a temporary file beside the
/// file it will replace. [`Staged::commit`] renames them all into place;
/// dropping it uncommitted (an error on the way) removes them, so a
/// command that fails writes none of its outputs.
#[derive(Default)]
pub struct Staged {
    files: Vec<StagedFile>,
}

struct StagedFile {
    /// The path the user gave (what errors name).
    named: PathBuf,
    /// The file it names, links followed (what is replaced).
    target: PathBuf,
    temp: PathBuf,
}

impl Staged {
    pub fn new() -> Staged {
        Staged::default()
    }

    /// Runs `write` on a temporary file beside the file `path` names; the
    /// folder is created if missing (commands that take a user's path
    /// refuse a missing folder up front, in [`check_outputs`]).
    pub fn write(&mut self, path: &Path, write: impl FnOnce(&Path) -> std::result::Result<(), String>) -> Result<()> {
        let target = link_target(path)?;
        let folder = folder_of(&target);
        std::fs::create_dir_all(folder)
            .map_err(|e| Error::file(path, format!("cannot create the folder {}: {e}", folder.display())))?;
        let temp = temp_path(&target);
        if let Err(e) = write(&temp) {
            let _ = std::fs::remove_file(&temp);
            return Err(Error::file(path, e));
        }
        self.files.push(StagedFile { named: path.to_path_buf(), target, temp });
        Ok(())
    }

    pub fn bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.write(path, |tmp| std::fs::write(tmp, bytes).map_err(|e| e.to_string()))
    }

    pub fn json(&mut self, path: &Path, value: &serde_json::Value) -> Result<()> {
        let text = serde_json::to_string_pretty(value).map_err(|e| Error::file(path, e))?;
        self.bytes(path, text.as_bytes())
    }

    /// `images` in the format `path`'s extension names.
    pub fn image(&mut self, path: &Path, images: &FrameImages) -> Result<()> {
        match ImageFormat::from_path(path)? {
            ImageFormat::Png => self.write(path, |tmp| write_png(tmp, images)),
            ImageFormat::Exr => self.exr_rgba(path, images.width, images.height, &images.hdr),
        }
    }

    /// Linear RGBA float pixels (row-major, row 0 at the top) as OpenEXR.
    pub fn exr_rgba(&mut self, path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> Result<()> {
        if pixels.len() != width as usize * height as usize {
            return Err(Error::file(path, format!("{} pixels for a {width}x{height} image", pixels.len())));
        }
        self.write(path, |tmp| {
            let w = width as usize;
            exr::prelude::write_rgba_file(tmp, w, height as usize, |x, y| {
                let p = pixels[y * w + x];
                (p[0], p[1], p[2], p[3])
            })
            .map_err(|e| e.to_string())
        })
    }

    /// Renames every staged file into place. Each rename is atomic and all
    /// the writing is done by now; a rename in the file's own folder fails
    /// only if the folder itself changed meanwhile.
    pub fn commit(mut self) -> Result<()> {
        let files = std::mem::take(&mut self.files);
        for (i, f) in files.iter().enumerate() {
            if let Err(e) = std::fs::rename(&f.temp, &f.target) {
                for rest in &files[i..] {
                    let _ = std::fs::remove_file(&rest.temp);
                }
                return Err(Error::file(&f.named, format!("cannot move into place: {e}")));
            }
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for f in &self.files {
            let _ = std::fs::remove_file(&f.temp);
        }
    }
}

/// One output on its own: staged and committed at once.
fn write_one(stage: impl FnOnce(&mut Staged) -> Result<()>) -> Result<()> {
    let mut staged = Staged::new();
    stage(&mut staged)?;
    staged.commit()
}

/// Writes `images` to `path`, in the format its extension names.
pub fn write_image(path: &Path, images: &FrameImages) -> Result<()> {
    write_one(|s| s.image(path, images))
}

/// Writes linear RGBA float pixels (row-major, row 0 at the top) as OpenEXR.
pub fn write_exr_rgba(path: &Path, width: u32, height: u32, pixels: &[[f32; 4]]) -> Result<()> {
    write_one(|s| s.exr_rgba(path, width, height, pixels))
}

pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    write_one(|s| s.json(path, value))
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

/// Creates the folder of a default output path (`out/`, which a fresh
/// clone lacks) when `out` is that default; a folder the user named must
/// exist ([`check_outputs`]).
pub fn create_default_folder(out: &Path, default: &str) -> Result<()> {
    match Path::new(default).parent().filter(|_| out == Path::new(default)) {
        Some(folder) => std::fs::create_dir_all(folder).map_err(|e| Error::file(folder, format!("cannot create: {e}"))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dirocc-output-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    /// The last of three outputs fails: none of them appears, no temporary
    /// file is left, and an existing file at the first path is untouched.
    #[test]
    fn a_failing_output_leaves_none_written() {
        let dir = temp_dir("all-or-none");
        std::fs::write(dir.join("a.json"), "old").unwrap();
        let mut staged = Staged::new();
        staged.bytes(&dir.join("a.json"), b"new").unwrap();
        staged.json(&dir.join("b.json"), &serde_json::json!({"b": 1})).unwrap();
        let err = staged.write(&dir.join("c.bin"), |_| Err("disk full".to_string())).unwrap_err().to_string();
        assert!(err.contains("c.bin") && err.contains("disk full") && !err.contains(".partial"), "{err}");
        drop(staged);
        assert_eq!(listing(&dir), ["a.json"]);
        assert_eq!(std::fs::read_to_string(dir.join("a.json")).unwrap(), "old");
    }

    #[test]
    fn commit_moves_every_output_into_place() {
        let dir = temp_dir("commit");
        let mut staged = Staged::new();
        staged.bytes(&dir.join("a.bin"), b"a").unwrap();
        staged.bytes(&dir.join("b.bin"), b"b").unwrap();
        assert_eq!(listing(&dir), [".a.bin.partial", ".b.bin.partial"], "nothing in place before the commit");
        staged.commit().unwrap();
        assert_eq!(listing(&dir), ["a.bin", "b.bin"]);
        assert_eq!(std::fs::read(dir.join("b.bin")).unwrap(), b"b");
    }

    /// Writing through a symbolic link replaces the file it points to and
    /// keeps the link (a relative link resolves from the link's folder).
    #[cfg(unix)]
    #[test]
    fn writes_follow_symbolic_links() {
        let dir = temp_dir("links");
        std::fs::create_dir_all(dir.join("real")).unwrap();
        std::os::unix::fs::symlink("real/target.json", dir.join("link.json")).unwrap();
        std::os::unix::fs::symlink("link.json", dir.join("link2.json")).unwrap();
        write_json(&dir.join("link2.json"), &serde_json::json!(7)).unwrap();
        assert!(std::fs::symlink_metadata(dir.join("link.json")).unwrap().file_type().is_symlink());
        assert!(std::fs::symlink_metadata(dir.join("link2.json")).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(dir.join("real/target.json")).unwrap(), "7");
        assert_eq!(listing(&dir.join("real")), ["target.json"]);

        std::os::unix::fs::symlink("loop.json", dir.join("loop.json")).unwrap();
        let err = write_json(&dir.join("loop.json"), &serde_json::json!(0)).unwrap_err().to_string();
        assert!(err.contains("loop.json") && err.contains("symbolic links"), "{err}");
        let err = check_outputs(&[("--trace", &dir.join("loop.json"))]).unwrap_err().to_string();
        assert!(err.contains("symbolic links"), "{err}");
    }

    /// Outputs compared where they lead, and never anything but a file:
    /// `--profile` as a dangling link to the `--out` path passed the old
    /// check (and the image path then held the profile), and a link to a
    /// device was renamed over (a copy of /dev/null became a plain file).
    #[cfg(unix)]
    #[test]
    fn outputs_are_refused_by_where_they_lead() {
        let dir = temp_dir("lead");
        let out = dir.join("image.png");
        std::os::unix::fs::symlink(&out, dir.join("profile.json")).unwrap();
        let err = check_outputs(&[("--out", &out), ("--profile", &dir.join("profile.json"))]).unwrap_err();
        assert!(err.to_string().contains("--out and --profile name the same file"), "{err}");
        // Checked only, never written: a device is refused before any write.
        std::os::unix::fs::symlink("/dev/null", dir.join("null.json")).unwrap();
        for p in [dir.join("null.json"), PathBuf::from("/dev/null")] {
            let err = check_outputs(&[("--trace", &p)]).unwrap_err().to_string();
            assert!(err.contains("--trace") && err.contains("a character device"), "{err}");
        }
        assert!(check_outputs(&[("--out", &out), ("--profile", &dir.join("other.json"))]).is_ok());
    }

    /// `--out FILE/x.png` names the file in the way; a valid name near the
    /// 255-byte limit is written (its temporary's name was too long).
    #[test]
    fn a_file_in_the_way_and_long_names() {
        let dir = temp_dir("names");
        std::fs::write(dir.join("plain"), b"x").unwrap();
        let err = check_outputs(&[("--out", &dir.join("plain").join("x.png"))]).unwrap_err().to_string();
        assert!(err.contains("plain is a file, not a folder"), "{err}");
        let long = dir.join(format!("{}.json", "n".repeat(250)));
        write_json(&long, &serde_json::json!(1)).unwrap();
        assert_eq!(std::fs::read_to_string(&long).unwrap(), "1");
        assert_eq!(listing(&dir).len(), 2, "no temporary left: {:?}", listing(&dir));
    }
}
