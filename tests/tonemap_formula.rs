//! `tonemap` (tonemap.comp) against its formula at every pixel (lavapipe,
//! validation on): display = sRGB(ACES(max(exposure · HDR, 0))), stored as
//! unorm8, on HDR values the test writes across the whole curve (zero,
//! negatives, 1e-6 to 1e3 log-uniform through the sRGB knee and the ACES
//! shoulder, huge values that clamp, to 1e30), and through the PNG path
//! (`app::output::write_image`), whose bytes must be the display image's.

mod common;
mod stage_io;

use dirocc::gpu::vk;
use dirocc::graph::{FrameGraph, ImportState};
use dirocc::passes::tonemap::TonemapPass;
use dirocc::renderer::FrameImages;
use dirocc::shaders::Shaders;
use stage_io::Rng;

const SIZE: [u32; 2] = [64, 64];
const EXPOSURE: f32 = 1.7;

/// The formula in f64 (Narkowicz's ACES fit, then the sRGB encode).
fn tonemap(c: f64) -> f64 {
    let x = c.max(0.0);
    let a = ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
    if a < 0.0031308 {
        12.92 * a
    } else {
        1.055 * a.powf(1.0 / 2.4) - 0.055
    }
}

fn hdr_values() -> Vec<[f32; 4]> {
    let mut rng = Rng::new(0x0007_0ea9);
    let one = |rng: &mut Rng| -> f32 {
        let k = rng.next();
        if k < 0.05 {
            0.0
        } else if k < 0.10 {
            -rng.range(0.0, 10.0) as f32
        } else if k < 0.15 {
            // Up to 1e30, the brightest radiance a map may hold: past
            // ~1.1e19, x·(2.51x + 0.03) overflowed f32 and the ratio was
            // inf/inf, a black pixel where 255 is due.
            10f64.powf(rng.range(4.0, 30.0)) as f32
        } else {
            10f64.powf(rng.range(-6.0, 3.0)) as f32
        }
    };
    (0..SIZE[0] * SIZE[1]).map(|_| [one(&mut rng), one(&mut rng), one(&mut rng), rng.next() as f32]).collect()
}

#[test]
fn tonemap_matches_its_formula_at_every_pixel_and_the_png_holds_it() {
    let _l = common::lock();
    let gpu = common::gpu();
    let hdr = hdr_values();
    let input = stage_io::image(&gpu, "hdr", vk::Format::R32G32B32A32_SFLOAT, SIZE, true, &stage_io::rgba32f(&hdr));
    let pass = TonemapPass::new(&gpu, &Shaders::embedded()).expect("tonemap pipeline");
    let bytes = (SIZE[0] * SIZE[1] * 4) as usize;
    let buffer = stage_io::readback_buffer(&gpu, bytes);
    let mut g = FrameGraph::new();
    let id = g.import_image("hdr", &input, ImportState::Ready);
    let display = pass.add(&mut g, id, SIZE, EXPOSURE);
    let display = stage_io::run_and_read(&gpu, &buffer, bytes, g, display);
    common::assert_no_validation_messages(&gpu);

    // The bound: Vulkan stores a float f into unorm8 as one of the two
    // codes nearest 255·f (it should round to nearest), so |code − 255 f|
    // < 1; f itself is f32: exposure · HDR rounds by 1 ulp, the rational
    // by a few, pow (exp2 ∘ log2) by up to 64 ulp, and sRGB's slope is at
    // most 12.92 where it is steepest, so f is within 2^-16 of the f64
    // formula's: 255 · 2^-16 = 0.004 of a code.
    let slack = 255.0 / 65536.0;
    let (mut worst, mut not_nearest, mut knee, mut clamped) = (0.0f64, 0, 0, 0);
    for (i, p) in hdr.iter().enumerate() {
        for c in 0..3 {
            let want = 255.0 * tonemap(p[c] as f64 * EXPOSURE as f64);
            let code = display[4 * i + c] as f64;
            let d = (code - want).abs();
            assert!(d < 1.0 + slack, "pixel {i} channel {c}: HDR {} → code {code}, formula {want:.4}", p[c]);
            worst = worst.max(d);
            not_nearest += (d > 0.5 + slack) as usize;
            knee += (want > 0.5 && want < 20.0) as usize;
            clamped += (code == 255.0) as usize;
        }
        assert_eq!(display[4 * i + 3], 255, "pixel {i}: alpha");
    }
    println!(
        "tonemap: worst |code − 255·formula| {worst:.4} codes, {not_nearest} codes not the nearest, \
         {knee} values near the sRGB knee, {clamped} clamped to 255"
    );
    // Both sides of the curve were reached.
    assert!(knee >= 200 && clamped >= 200, "knee {knee}, clamped {clamped}");
    // lavapipe rounds to nearest (Vulkan's "should"): a code off by one
    // where the formula is not within `slack` of a half is a real error
    // the 1-code bound lets through (a constant of the fit changed by
    // 0.4 % moves codes by one near the shoulder).
    assert_eq!(not_nearest, 0, "codes not the nearest to the formula");

    // The PNG path writes the display bytes as they are (RGBA8, no
    // second encode): decoded, every byte equals the display image's.
    let images = FrameImages { width: SIZE[0], height: SIZE[1], hdr: hdr.clone(), display: display.clone() };
    let path = common::temp_path("tonemap_formula.png");
    dirocc::app::output::write_image(&path, &images).expect("png");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut png_bytes = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut png_bytes).unwrap();
    assert_eq!((info.width, info.height, info.color_type), (SIZE[0], SIZE[1], png::ColorType::Rgba));
    assert_eq!(&png_bytes[..info.buffer_size()], &display[..], "PNG bytes against the display image");
}
