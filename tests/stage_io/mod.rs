//! Runs one pass outside the frame on inputs a test wrote texel by texel,
//! and reads its output back: how the stage references (resolve, tonemap)
//! feed a shader values no scene would give it (random visibilities and
//! normals, HDR values across the whole curve) and check every pixel.
#![allow(dead_code)]

pub mod sky;

use dirocc::gpu::{upload_image, vk, Buffer, Gpu, Image, ImageDesc, MemoryLocation};
use dirocc::graph::{FrameGraph, ImageId, ResourceStates};
use dirocc::passes::readback;

/// A 2D image holding `bytes` (tightly packed texels of `format`), ready to
/// sample (and to load as storage with `storage`).
pub fn image(gpu: &Gpu, name: &str, format: vk::Format, size: [u32; 2], storage: bool, bytes: &[u8]) -> Image {
    let mut usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
    if storage {
        usage |= vk::ImageUsageFlags::STORAGE;
    }
    let image = Image::new(gpu, name, ImageDesc::d2(format, size[0], size[1], usage)).expect("image");
    upload_image(gpu, &image, bytes).expect("upload");
    image
}

/// RGBA32F texels as bytes.
pub fn rgba32f(texels: &[[f32; 4]]) -> Vec<u8> {
    bytemuck::cast_slice(texels).to_vec()
}

/// A host-visible buffer for [`run_and_read`].
pub fn readback_buffer(gpu: &Gpu, bytes: usize) -> Buffer {
    Buffer::new(gpu, "stage output", bytes as u64, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)
        .expect("readback buffer")
}

/// Adds a readback of `out` (`bytes` long) to `g`, which holds the pass
/// under test, runs it as one frame and returns the bytes.
pub fn run_and_read<'a>(gpu: &Gpu, buffer: &'a Buffer, bytes: usize, g: FrameGraph<'a>, out: ImageId) -> Vec<u8> {
    run_and_read_all(gpu, &[(buffer, bytes)], g, &[out]).remove(0)
}

/// [`run_and_read`] for several outputs, one buffer each.
pub fn run_and_read_all<'a>(
    gpu: &Gpu,
    buffers: &[(&'a Buffer, usize)],
    mut g: FrameGraph<'a>,
    outs: &[ImageId],
) -> Vec<Vec<u8>> {
    let states = ResourceStates::default();
    let copies = outs
        .iter()
        .zip(buffers)
        .enumerate()
        .map(|(k, (&image, &(buffer, _)))| readback::Copy { image, mip: 0, buffer, name: format!("stage output {k}") })
        .collect();
    readback::add(&mut g, &states, copies);
    g.run_once(gpu).expect("frame");
    buffers.iter().map(|(b, bytes)| b.read().expect("read")[..*bytes].to_vec()).collect()
}

/// Deterministic uniform numbers in [0, 1): the reference's PCG32 stream.
pub struct Rng(dirocc::reference::sampling::Pcg32);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(dirocc::reference::sampling::Pcg32::new(seed, 0))
    }

    pub fn next(&mut self) -> f64 {
        self.0.next_f64()
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A bilinear lookup as a LINEAR sampler makes it (texel centres at
/// integer coordinates `at`, u repeating over `width`, v clamped to
/// `height` rows), with what its error bound needs: per channel the value,
/// the largest change between neighbours along x and along y, and the
/// largest magnitude of the four texels.
pub struct Bilinear {
    pub value: [f64; 3],
    pub range_x: [f64; 3],
    pub range_y: [f64; 3],
    pub max: [f64; 3],
}

pub fn bilinear(texels: &[[f32; 4]], width: u32, height: u32, at: [f64; 2]) -> Bilinear {
    let (w, h) = (width as i64, height as i64);
    let (x0, y0) = (at[0].floor(), at[1].floor());
    let (fx, fy) = (at[0] - x0, at[1] - y0);
    let t = |dx: i64, dy: i64| {
        let x = (x0 as i64 + dx).rem_euclid(w);
        let y = (y0 as i64 + dy).clamp(0, h - 1);
        texels[(y * w + x) as usize]
    };
    let q = [t(0, 0), t(1, 0), t(0, 1), t(1, 1)];
    let mut out = Bilinear { value: [0.0; 3], range_x: [0.0; 3], range_y: [0.0; 3], max: [0.0; 3] };
    for c in 0..3 {
        let [a, b, d, e] = q.map(|p| p[c] as f64);
        out.value[c] = (1.0 - fy) * ((1.0 - fx) * a + fx * b) + fy * ((1.0 - fx) * d + fx * e);
        out.range_x[c] = (b - a).abs().max((e - d).abs());
        out.range_y[c] = (d - a).abs().max((e - b).abs());
        out.max[c] = a.abs().max(b.abs()).max(d.abs()).max(e.abs());
    }
    out
}
