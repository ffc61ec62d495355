//! OpenEXR input/output for environment maps.

use super::{aspect_warning, check_aspect, check_size, sanitize, EnvError, EnvMap};
use exr::image::read::image::ReadLayers;
use exr::image::read::layers::ReadChannels;
use exr::image::read::read;
use exr::image::RgbChannels;
use exr::math::Vec2;
use exr::meta::header::Header;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

type RgbPixels = (usize, Vec<[f32; 3]>);

impl EnvMap {
    /// Reads the first layer that has R, G and B channels (half, float or
    /// uint; alpha and other channels are ignored), then clamps as
    /// [`EnvMap::from_rgb`] does.
    pub fn load_exr(path: &Path) -> Result<EnvMap, EnvError> {
        if let Some(what) = crate::error::not_a_regular_file(path, "an OpenEXR file") {
            return Err(EnvError::NotAFile { path: path.to_path_buf(), what });
        }
        // The decoder indexes with header-provided sizes; a malformed file
        // must become an error, not take the renderer down.
        let (width, height, rgb) = catch_unwind(AssertUnwindSafe(|| read_rgb(path))).unwrap_or_else(|payload| {
            Err(EnvError::Decode {
                path: path.to_path_buf(),
                reason: format!("decoder panicked: {}", panic_text(payload.as_ref())),
            })
        })?;
        let shown = path.display().to_string();
        let (texels, clamp) = sanitize(&shown, width, &rgb)?;
        if let Some(w) = aspect_warning(width, height) {
            log::warn!("env {shown}: {w}");
        }
        let name =
            path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string());
        Ok(EnvMap { name, width, height, texels, clamp }.refined())
    }

    /// Writes linear float RGBA (A = 1 as stored).
    pub fn save_exr(&self, path: &Path) -> Result<(), EnvError> {
        let (w, h) = (self.width as usize, self.height as usize);
        if w == 0 || h == 0 || self.texels.len() != w * h {
            return Err(EnvError::Write {
                path: path.to_path_buf(),
                reason: format!("{}x{} map holds {} texels", w, h, self.texels.len()),
            });
        }
        exr::image::write::write_rgba_file(path, w, h, |x, y| {
            let t = self.texels[y * w + x];
            (t[0], t[1], t[2], t[3])
        })
        .map_err(|e| EnvError::Write { path: path.to_path_buf(), reason: e.to_string() })
    }
}

fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>), EnvError> {
    if let Some((w, h)) = empty_data_window(path) {
        return Err(EnvError::ZeroSize { name: path.display().to_string(), width: w, height: h });
    }
    let meta = exr::meta::MetaData::read_from_file(path, false).map_err(|e| exr_error(path, e))?;
    let Some(header) = meta.headers.iter().find(|h| has_rgb(h)) else {
        return Err(EnvError::MissingChannels { path: path.to_path_buf(), found: channel_names(&meta.headers) });
    };
    let size = header.layer_size;
    check_size(&path.display().to_string(), size.width(), size.height())?;
    check_fits_file(path, size.width(), size.height())?;
    check_aspect(&path.display().to_string(), size.width(), size.height())?;
    check_float_channels(path, header)?;

    // Sequential decoding: a panic inside the parallel decoder's thread pool
    // aborts the process, which `catch_unwind` cannot turn into an error.
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size: Vec2<usize>, _: &RgbChannels| -> RgbPixels { (size.width(), vec![[0.0; 3]; size.area()]) },
            |pixels: &mut RgbPixels, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                if let Some(p) = pixels.1.get_mut(pos.y() * pixels.0 + pos.x()) {
                    *p = [r, g, b];
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_file(path)
        .map_err(|e| exr_error(path, e))?;

    let layer = image.layer_data;
    let (w, h) = (layer.size.width(), layer.size.height());
    check_size(&path.display().to_string(), w, h)?;
    let rgb = layer.channel_data.pixels.1;
    // MAX_TEXELS bounds both sides, so the u32 casts are exact.
    Ok((w as u32, h as u32, rgb))
}

/// No codec the exr crate reads packs more than deflate's 1032:1 (ZIP and
/// PXR24 are zlib; RLE reaches 64:1, PIZ's Huffman runs about 450:1, B44
/// 32:3), and R, G and B take at least 2 bytes each (half) before
/// compression: so a file of B bytes holds at most B · 2048 / 6 texels,
/// with twice the deflate bound as margin.
const MAX_COMPRESSION_RATIO: u64 = 2048;
const MIN_RGB_BYTES_PER_TEXEL: u64 = 6;

/// Refuses a data window the file cannot hold, before anything is sized by
/// it: a 1165-byte file whose window claimed 1048577×8 texels made the
/// decoder's image buffer 100 MB (found by tests/fuzz_loaders.rs; a window
/// within `MAX_TEXELS` could make it 3 GiB).
fn check_fits_file(path: &Path, width: usize, height: usize) -> Result<(), EnvError> {
    let bytes = std::fs::metadata(path).map_err(|source| EnvError::Io { path: path.to_path_buf(), source })?.len();
    let texels = width as u64 * height as u64; // both below MAX_TEXELS: no overflow
    let most = bytes.saturating_mul(MAX_COMPRESSION_RATIO) / MIN_RGB_BYTES_PER_TEXEL;
    if texels <= most {
        return Ok(());
    }
    Err(EnvError::Decode {
        path: path.to_path_buf(),
        reason: format!(
            "the data window claims {width}×{height} texels, more than a {bytes}-byte file can hold \
             ({most} at most, at {MAX_COMPRESSION_RATIO}:1 compression); the header is corrupt"
        ),
    })
}

/// The size of the first header's data window when it is empty (max below
/// min on an axis: a 0×0 image is xMax = xMin − 1). The exr crate swaps
/// min and max on reading, so such a file decodes as a 2×2 image and fails
/// with a decompression error; we read the attribute raw to say what it is.
/// `None` for a non-empty window or a header we cannot walk (the decoder
/// then reports it).
fn empty_data_window(path: &Path) -> Option<(usize, usize)> {
    use std::io::Read;
    let mut head = Vec::new();
    std::fs::File::open(path).ok()?.take(1 << 16).read_to_end(&mut head).ok()?;
    let mut at = 8; // magic number and version
    let cstr = |at: usize| -> Option<(&[u8], usize)> {
        let len = head.get(at..)?.iter().position(|b| *b == 0)?;
        Some((&head[at..at + len], at + len + 1))
    };
    loop {
        let (name, next) = cstr(at)?;
        if name.is_empty() {
            return None;
        }
        let (_, next) = cstr(next)?;
        let size = i32::from_le_bytes(head.get(next..next + 4)?.try_into().ok()?) as usize;
        let value = head.get(next + 4..next + 4 + size)?;
        if name == b"dataWindow" && size == 16 {
            let v = |i: usize| i32::from_le_bytes(value[4 * i..4 * i + 4].try_into().unwrap()) as i64;
            let (w, h) = (v(2) - v(0) + 1, v(3) - v(1) + 1);
            return (w <= 0 || h <= 0).then(|| (w.max(0) as usize, h.max(0) as usize));
        }
        at = next + 4 + size;
    }
}

/// Unsigned-integer R, G or B channels are refused: radiance is stored as
/// half or float, and the decoder would turn counts into radiance silently.
fn check_float_channels(path: &Path, header: &Header) -> Result<(), EnvError> {
    let is_integer = |name: &str| {
        let channel = header.channels.list.iter().find(|c| c.name.to_string() == name);
        channel.is_some_and(|c| c.sample_type == exr::meta::attribute::SampleType::U32)
    };
    let integer: Vec<&str> = ["R", "G", "B"].into_iter().filter(|n| is_integer(n)).collect();
    if integer.is_empty() {
        return Ok(());
    }
    Err(EnvError::IntegerChannels { path: path.to_path_buf(), channels: integer.join(", ") })
}

fn has_rgb(header: &Header) -> bool {
    ["R", "G", "B"].iter().all(|name| header.channels.list.iter().any(|c| c.name.to_string() == *name))
}

fn channel_names(headers: &[Header]) -> String {
    let names: Vec<String> = headers.iter().flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string())).collect();
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

fn exr_error(path: &Path, error: exr::error::Error) -> EnvError {
    match error {
        exr::error::Error::Io(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => EnvError::Decode {
            path: path.to_path_buf(),
            reason: "file is truncated (unexpected end of data)".to_string(),
        },
        exr::error::Error::Io(source) => EnvError::Io { path: path.to_path_buf(), source },
        other => EnvError::Decode { path: path.to_path_buf(), reason: other.to_string() },
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use exr::image::write::WritableImage;
    use std::path::PathBuf;

    fn temp_path(tag: &str, ext: &str) -> PathBuf {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        std::env::temp_dir().join(format!("dirocc-env-{}-{tag}-{n}.{ext}", std::process::id()))
    }

    fn gradient(w: u32, h: u32) -> EnvMap {
        let rgb: Vec<[f32; 3]> = (0..w * h).map(|i| [i as f32 * 0.5, 1e4 + i as f32, (i % 7) as f32 / 7.0]).collect();
        EnvMap::from_rgb("gradient", w, h, &rgb).unwrap()
    }

    #[test]
    fn save_load_round_trip_is_exact() {
        let path = temp_path("roundtrip", "exr");
        let env = gradient(32, 16);
        env.save_exr(&path).unwrap();
        let back = EnvMap::load_exr(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!((back.width, back.height), (32, 16));
        assert_eq!(back.texels, env.texels);
        assert!(back.clamp.is_clean());
        assert!(back.name.starts_with("dirocc-env-"), "{}", back.name);
    }

    #[test]
    fn load_clamps_a_dirty_file() {
        let path = temp_path("dirty", "exr");
        exr::image::write::write_rgb_file(&path, 4, 2, |x, y| match (x, y) {
            (0, 0) => (-1.0f32, 1.0f32, 1.0f32),
            (1, 0) => (f32::NAN, 1.0, 1.0),
            _ => (1.0, 1.0, 1.0),
        })
        .unwrap();
        let env = EnvMap::load_exr(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(env.clamp.negative, 1);
        assert_eq!(env.clamp.non_finite, 1);
        // 4×2 is read as 32×16: texel (1, 0) is the block from x = 8.
        assert_eq!(env.texel(0, 0), [0.0, 1.0, 1.0, 1.0]);
        assert_eq!(env.texel(8, 0), [0.0, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn load_reads_half_float_rgb() {
        let path = temp_path("half", "exr");
        let h = |v: f32| exr::prelude::f16::from_f32(v);
        exr::image::write::write_rgb_file(&path, 2, 1, |x, _| (h(x as f32 + 0.5), h(2.0), h(0.25))).unwrap();
        let env = EnvMap::load_exr(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!((env.texel(0, 0), env.texel(16, 15)), ([0.5, 2.0, 0.25, 1.0], [1.5, 2.0, 0.25, 1.0]));
    }

    /// A 1×1 sky is a constant sky, E = πL for every normal. Prefiltered
    /// from its one texel centre it gave E/π = 0.0085 for L = 1 (a 64×32
    /// map: 1.0012). Read as 32×16 blocks, the midpoint rule's error at 16
    /// rows is (π/16)²/8 = 0.48 %; a coarse map keeps its layout.
    #[test]
    fn coarse_files_are_refined_for_the_prefilters() {
        for (w, h) in [(1usize, 1usize), (2, 1), (3, 2), (31, 16)] {
            let path = temp_path("coarse", "exr");
            exr::image::write::write_rgb_file(&path, w, h, |_, _| (1.0f32, 1.0f32, 1.0f32)).unwrap();
            let env = EnvMap::load_exr(&path).unwrap();
            std::fs::remove_file(&path).ok();
            assert!(env.width >= super::super::MIN_SIZE[0] && env.height >= super::super::MIN_SIZE[1]);
            assert!(
                (env.width as usize).is_multiple_of(w) && (env.height as usize).is_multiple_of(h),
                "{w}×{h}: {}×{}",
                env.width,
                env.height
            );
            for n in [glam::DVec3::Y, -glam::DVec3::Y, glam::DVec3::X, glam::DVec3::new(0.3, -0.5, 0.8)] {
                let e = crate::env::twin::irradiance_reference(&env, n) / std::f64::consts::PI;
                assert!((e - 1.0).abs().max_element() <= 5e-3, "{w}×{h} at {n}: E/π = {e}");
            }
        }
    }

    #[test]
    fn missing_file_names_the_path() {
        let path = temp_path("missing", "exr");
        let err = EnvMap::load_exr(&path).unwrap_err();
        assert!(matches!(err, EnvError::Io { .. }), "{err}");
        assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    }

    #[test]
    fn text_file_is_rejected_with_the_path() {
        let path = temp_path("text", "exr");
        std::fs::write(&path, "this is not an OpenEXR file\n").unwrap();
        let err = EnvMap::load_exr(&path).unwrap_err();
        std::fs::remove_file(&path).ok();
        assert!(err.to_string().contains(&path.display().to_string()), "{err}");
    }

    #[test]
    fn truncated_file_is_rejected_with_the_path() {
        let path = temp_path("truncated", "exr");
        gradient(64, 32).save_exr(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        for keep in [bytes.len() / 2, bytes.len() - 1, 400, 10] {
            std::fs::write(&path, &bytes[..keep]).unwrap();
            let err = EnvMap::load_exr(&path).expect_err("truncated file loaded");
            assert!(err.to_string().contains(&path.display().to_string()), "{err}");
        }
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn luminance_only_file_reports_missing_channels() {
        let path = temp_path("gray", "exr");
        let channels = exr::image::SpecificChannels::build().with_channel("Y").with_pixel_fn(|_| (1.0f32,));
        exr::image::Image::from_channels((4, 2), channels).write().to_file(&path).unwrap();
        let err = EnvMap::load_exr(&path).unwrap_err();
        std::fs::remove_file(&path).ok();
        assert!(matches!(err, EnvError::MissingChannels { .. }), "{err}");
        assert!(err.to_string().contains("Y"), "{err}");
    }

    #[test]
    fn integer_channels_are_refused() {
        let path = temp_path("uint", "exr");
        let channels = exr::image::SpecificChannels::build()
            .with_channel("R")
            .with_channel("G")
            .with_channel("B")
            .with_pixel_fn(|_| (7u32, 7u32, 7u32));
        exr::image::Image::from_channels((4, 2), channels).write().to_file(&path).unwrap();
        let err = EnvMap::load_exr(&path).unwrap_err();
        std::fs::remove_file(&path).ok();
        assert!(matches!(err, EnvError::IntegerChannels { .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains(&path.display().to_string()) && msg.contains("R, G, B"), "{msg}");
    }

    /// A 1×1 file (a hand-patched data window) turned into a 0×0 one used
    /// to be reported as a ZIP error.
    #[test]
    fn a_zero_size_file_says_so() {
        let path = temp_path("zero", "exr");
        let err = EnvMap::load_exr(&write_zero_size(&path)).unwrap_err().to_string();
        std::fs::remove_file(&path).ok();
        assert!(err.contains(&path.display().to_string()) && err.contains("0×0 image"), "{err}");
        assert!(!err.to_lowercase().contains("zip"), "{err}");
    }

    /// Writes a 1×1 RGB file, then sets its data window's max to (-1, -1):
    /// a 0×0 image (the exr crate will not write one itself).
    pub(crate) fn write_zero_size(path: &Path) -> PathBuf {
        exr::image::write::write_rgb_file(path, 1, 1, |_, _| (1.0f32, 1.0f32, 1.0f32)).unwrap();
        let mut bytes = std::fs::read(path).unwrap();
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).expect("a dataWindow attribute") + key.len() + 4;
        bytes[at + 8..at + 16].copy_from_slice(&[0xff; 8]);
        std::fs::write(path, bytes).unwrap();
        path.to_path_buf()
    }

    /// Found by tests/fuzz_loaders.rs (tests/fuzz_corpus/exr-wide-window.exr):
    /// a data window far beyond what the file holds was decoded into an
    /// image buffer of that size.
    #[test]
    fn a_data_window_the_file_cannot_hold_is_refused() {
        let path = temp_path("wide", "exr");
        exr::image::write::write_rgb_file(&path, 16, 8, |_, _| (1.0f32, 1.0f32, 1.0f32)).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        bytes[at + 8..at + 12].copy_from_slice(&(1i32 << 20).to_le_bytes()); // xMax
        std::fs::write(&path, &bytes).unwrap();
        let err = EnvMap::load_exr(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).ok();
        assert!(err.contains("1048577×8 texels, more than a") && err.contains(&path.display().to_string()), "{err}");
    }

    #[test]
    fn paths_that_are_not_regular_files_are_refused_up_front() {
        let dir = temp_path("dir", "exr");
        std::fs::create_dir_all(&dir).unwrap();
        let err = EnvMap::load_exr(&dir).unwrap_err().to_string();
        std::fs::remove_dir(&dir).ok();
        assert_eq!(err, format!("env {}: is a directory, not an OpenEXR file", dir.display()));

        let err = EnvMap::load_exr(Path::new("/dev/null")).unwrap_err().to_string();
        assert_eq!(err, "env /dev/null: is not a regular file (a character device)");
    }

    /// A 3×16383 map took the sector prefilter 138 s (3×2048: 17 s, against
    /// 1.1 s for the 314×157 of as many texels): its work grows with the
    /// rows. Maps more than 4× from 2:1 either way are refused by their
    /// header, with the 2:1 size of as many texels; those within 4× load.
    #[test]
    fn maps_far_from_two_to_one_are_refused_with_a_two_to_one_size() {
        for (w, h, suggested) in [(3usize, 2048usize, "110×55"), (3, 16383, "314×157"), (2048, 128, "724×362")] {
            let path = temp_path("far-from-2-1", "exr");
            exr::image::write::write_rgb_file(&path, w, h, |_, _| (1.0f32, 1.0f32, 1.0f32)).unwrap();
            let result = EnvMap::load_exr(&path);
            std::fs::remove_file(&path).ok();
            let err = match result {
                Ok(env) => panic!("{w}×{h} loaded as {}×{}", env.width, env.height),
                Err(e) => e.to_string(),
            };
            for want in [&path.display().to_string(), &format!("{w}×{h}"), "2:1", suggested] {
                assert!(err.contains(want), "{w}×{h}: lacks {want:?}: {err}");
            }
        }
        for (w, h) in [(4usize, 4usize), (1, 2), (64, 128), (1024, 128)] {
            let path = temp_path("near-2-1", "exr");
            exr::image::write::write_rgb_file(&path, w, h, |_, _| (1.0f32, 1.0f32, 1.0f32)).unwrap();
            let result = EnvMap::load_exr(&path);
            std::fs::remove_file(&path).ok();
            result.unwrap_or_else(|e| panic!("{w}×{h}: {e}"));
        }
    }
}
