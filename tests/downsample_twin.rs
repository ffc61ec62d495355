//! `gbuffer_downsample` (gbuffer_downsample.comp) against an f64 twin at
//! every trace pixel (lavapipe, validation on), on a G-buffer the test
//! writes: depth edges (a near block, a ramp, background), one-pixel
//! features nearer than all around them, exact depth ties inside blocks,
//! and frame sizes that leave partial blocks at the right and bottom, at
//! trace factors 2 and 4, under forward and reversed depth. The rule: each
//! trace pixel keeps the geometry pixel of its block (in the frame, not
//! background by the depth convention) whose position lies nearest the eye
//! (the first in row order on a tie) and copies its position and normal as
//! they are; a block with no geometry writes position 0 and normal
//! (0, 1, 0, 0). Positions are multiples of 1/8 on one axis from an eye at
//! the origin, so their squared distances are exact in f32 (ties are ties
//! on any device) and the copy is exact: the bound is 0, bit for bit.

mod common;
mod stage_io;

use dirocc::gpu::vk;
use dirocc::graph::{FrameGraph, ImportState};
use dirocc::passes::gbuffer::GBuffer;
use dirocc::passes::gbuffer_conventions::{DepthConvention, GBufferConventions};
use dirocc::passes::gbuffer_downsample::{trace_size, GBufferDownsamplePass};
use dirocc::passes::readback::halves_to_rgba;
use dirocc::passes::screen::Screen;
use dirocc::shaders::Shaders;
use stage_io::Rng;

/// Not multiples of 4 (nor of 2 in height): partial blocks on two edges.
const SIZE: [u32; 2] = [50, 37];

struct GBufferIn {
    /// Forward depth, 1 on background: the design of the G-buffer, and the
    /// order of the positions' distances from the eye.
    depth: Vec<f32>,
    /// RGBA16F bits (the G-buffer's normal format), and the same as f32.
    normal_bits: Vec<[u16; 4]>,
    normal: Vec<[f32; 4]>,
    position: Vec<[f32; 4]>,
}

/// An f32 in [-1, 1] as f16 bits, truncated (any half will do; the test
/// compares bits).
fn half_bits(v: f32) -> u16 {
    let b = v.to_bits();
    let sign = ((b >> 16) & 0x8000) as u16;
    let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
    if exp <= 0 {
        return sign;
    }
    sign | ((exp as u16) << 10) | ((b >> 13) & 0x3ff) as u16
}

fn gbuffer() -> GBufferIn {
    let mut rng = Rng::new(0xd0_5a_29);
    let [w, h] = SIZE;
    let mut out = GBufferIn { depth: vec![], normal_bits: vec![], normal: vec![], position: vec![] };
    for y in 0..h {
        for x in 0..w {
            let k = rng.next();
            let depth = if x >= 30 && y < 12 {
                // Background (a corner of sky), with a few geometry pixels in it.
                if k < 0.05 {
                    0.6
                } else {
                    1.0
                }
            } else if (10..22).contains(&x) && (8..20).contains(&y) {
                // A near block: its edges split blocks of the far ramp.
                0.3
            } else if k < 0.06 {
                // One-pixel features, nearer than anything around them.
                rng.range(0.05, 0.25) as f32
            } else {
                // A ramp in steps of 1/64: neighbours often tie exactly.
                0.5 + (((x + 2 * y) as f32 / 8.0).floor() / 64.0)
            };
            out.depth.push(depth);
            let n = common::random_normals(1, (y * w + x + 1) as u64)[0];
            let bits = [half_bits(n.x as f32), half_bits(n.y as f32), half_bits(n.z as f32), half_bits(1.0)];
            out.normal_bits.push(bits);
            // Eight times the depth from the eye at the origin, rounded to
            // 1/8: the ramp's ties stay ties, the features stay nearest.
            let d = (depth * 64.0).round() / 8.0;
            out.position.push(if depth < 1.0 { [d, 0.0, 0.0, 1.0] } else { [0.0; 4] });
        }
    }
    out.normal = halves_to_rgba(bytemuck::cast_slice(&out.normal_bits));
    out
}

/// The twin: the kept pixel of trace pixel `t` (None: no geometry in its block).
fn kept(gb: &GBufferIn, factor: u32, t: [u32; 2]) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for sy in 0..factor {
        for sx in 0..factor {
            let (x, y) = (t[0] * factor + sx, t[1] * factor + sy);
            if x >= SIZE[0] || y >= SIZE[1] {
                continue;
            }
            let i = (y * SIZE[0] + x) as usize;
            // Strictly nearer: the first of equal distances stays.
            let distance = gb.position[i][0] as f64;
            if gb.depth[i] < 1.0 && best.is_none_or(|(d, _)| distance < d) {
                best = Some((distance, i));
            }
        }
    }
    best.map(|(_, i)| i)
}

/// The depths of trace pixel `t`'s block that lie in the frame.
fn block_depths(gb: &GBufferIn, factor: u32, t: [u32; 2]) -> Vec<f32> {
    let xs = (t[0] * factor..(t[0] + 1) * factor).filter(|&x| x < SIZE[0]);
    let ys = (t[1] * factor..(t[1] + 1) * factor).filter(|&y| y < SIZE[1]);
    ys.flat_map(|y| xs.clone().map(move |x| gb.depth[(y * SIZE[0] + x) as usize])).collect()
}

#[test]
fn gbuffer_downsample_matches_its_twin_at_every_trace_pixel() {
    let _l = common::lock();
    let gpu = common::gpu();
    let gb = gbuffer();
    let f = |name, format, bytes: &[u8]| stage_io::image(&gpu, name, format, SIZE, false, bytes);
    let reversed: Vec<f32> = gb.depth.iter().map(|d| 1.0 - d).collect();
    let depth = f("depth", vk::Format::D32_SFLOAT, bytemuck::cast_slice(&gb.depth));
    let reversed_depth = f("reversed depth", vk::Format::D32_SFLOAT, bytemuck::cast_slice(&reversed));
    let normal = f("normal", vk::Format::R16G16B16A16_SFLOAT, bytemuck::cast_slice(&gb.normal_bits));
    let position = f("position", vk::Format::R32G32B32A32_SFLOAT, &stage_io::rgba32f(&gb.position));
    let pass = GBufferDownsamplePass::new(&gpu, &Shaders::embedded()).expect("pipeline");
    let forward = (&depth, GBufferConventions::default());
    let reverse = (&reversed_depth, GBufferConventions { depth: DepthConvention::Reversed, ..Default::default() });
    for ((depth, conventions), factor) in [(forward, 2), (forward, 4), (reverse, 2), (reverse, 4)] {
        let ts = trace_size(SIZE, factor);
        let n = (ts[0] * ts[1]) as usize;
        let (pos_buf, nrm_buf) = (stage_io::readback_buffer(&gpu, n * 16), stage_io::readback_buffer(&gpu, n * 8));
        let mut g = FrameGraph::new();
        let ids = GBuffer {
            depth: g.import_image("depth", depth, ImportState::Ready),
            normal: g.import_image("normal", &normal, ImportState::Ready),
            // The downsample reads no albedo.
            albedo: g.import_image("albedo", &position, ImportState::Ready),
            position: g.import_image("position", &position, ImportState::Ready),
            conventions,
        };
        let t = pass.add(&mut g, ids, glam::Vec3::ZERO, Screen::exact(SIZE), factor);
        assert_eq!(t.screen.size, ts);
        let out =
            stage_io::run_and_read_all(&gpu, &[(&pos_buf, n * 16), (&nrm_buf, n * 8)], g, &[t.position, t.normal]);
        let got_pos: &[[f32; 4]] = bytemuck::cast_slice(&out[0]);
        let got_nrm: &[[u16; 4]] = bytemuck::cast_slice(&out[1]);
        common::assert_all_finite(got_pos);
        common::assert_all_finite(&halves_to_rgba(&out[1]));
        let (mut differ, mut edges, mut ties, mut features, mut background) = (0, 0, 0, 0, 0);
        for ty in 0..ts[1] {
            for tx in 0..ts[0] {
                let j = (ty * ts[0] + tx) as usize;
                let (want_pos, want_nrm) = match kept(&gb, factor, [tx, ty]) {
                    Some(i) => {
                        let block = block_depths(&gb, factor, [tx, ty]);
                        edges += block.iter().any(|&d| d != block[0]) as usize;
                        ties += (block.iter().filter(|&&d| d == gb.depth[i]).count() > 1) as usize;
                        features += (gb.depth[i] < 0.25 && block.iter().filter(|&&d| d < 0.25).count() == 1) as usize;
                        (gb.position[i], gb.normal_bits[i])
                    }
                    None => {
                        background += 1;
                        ([0.0; 4], [half_bits(0.0), half_bits(1.0), half_bits(0.0), half_bits(0.0)])
                    }
                };
                let same = got_pos[j].map(f32::to_bits) == want_pos.map(f32::to_bits) && got_nrm[j] == want_nrm;
                if !same {
                    differ += 1;
                    println!(
                        "factor {factor} trace pixel ({tx}, {ty}): GPU {:?} {:?}, twin {want_pos:?} {want_nrm:?}",
                        got_pos[j], got_nrm[j]
                    );
                }
            }
        }
        println!(
            "{:?} depth, factor {factor}: {n} trace pixels; blocks with a depth edge {edges}, a tie for the nearest {ties}, \
             a one-pixel feature kept {features}, no geometry {background}; {differ} differ",
            conventions.depth
        );
        // Each kind of block the rule decides is there: measured at factor 4,
        // the fewest, 102 with a depth edge, 57 ties, 39 one-pixel features
        // and 10 without geometry of 130; bounds a fifth of the first three
        // and a third of the last, so a drift of the scene or camera that
        // keeps the G-buffer varied still passes.
        assert!(edges >= 20 && ties >= 10 && features >= 10 && background >= 3, "too plain a G-buffer");
        assert_eq!(differ, 0, "factor {factor}: trace pixels that differ from the twin");
    }
    common::assert_no_validation_messages(&gpu);
}
