//! The texture unit's trilinear filter against the exact one, bounded per
//! value (the derivation: tests/hardware_filter.rs): pyramids through which
//! the f64 twin sees at least and at most the extinction the hardware can.

use dirocc::occlusion::twin::VoxelPyramid;
use dirocc::renderer::TraceCapture;

/// The levels (RGBA16F, blended between mips by the texture unit): three
/// axes' weights, each 2^-subTexelPrecisionBits of the range read, and the
/// LOD fraction, 2^-mipmapPrecisionBits of it (both as the device reports
/// them); an f16 result, 2^-10 of the largest value read.
pub fn kappa_range(info: &dirocc::gpu::DeviceInfo) -> f64 {
    3.0 * 0.5f64.powi(info.sub_texel_precision_bits as i32) + 0.5f64.powi(info.mipmap_precision_bits as i32)
}
pub const KAPPA_MAX: f64 = 1.0 / 1024.0;
/// The stop threshold's residual transmittance (TraceParams::opaque 0.995).
pub const STOP: f64 = 0.005;
/// The twin's agreement with the GPU's exact filter (tests/occlusion.rs).
pub const TWIN: f64 = 1e-3;

/// Per level, per texel and axis: the extinction the twin reads.
pub fn levels_of(c: &TraceCapture) -> Vec<Vec<[f64; 3]>> {
    c.directional_levels.iter().map(|l| l.iter().map(|t| t.map(|v| v as f64)).collect()).collect()
}

/// Per axis, the least and largest value over the cells of `level` (side
/// `r`) in the box [lo, hi] (clamped to the grid), merged into `mm`.
fn merge_box(mm: &mut [[f64; 3]; 2], level: &[[f64; 3]], r: i64, lo: [i64; 3], hi: [i64; 3]) {
    for z in lo[2].max(0)..=hi[2].min(r - 1) {
        for y in lo[1].max(0)..=hi[1].min(r - 1) {
            for x in lo[0].max(0)..=hi[0].min(r - 1) {
                let t = level[((z * r + y) * r + x) as usize];
                for a in 0..3 {
                    mm[0][a] = mm[0][a].min(t[a]);
                    mm[1][a] = mm[1][a].max(t[a]);
                }
            }
        }
    }
}

/// Per level, texel and axis, (range, largest) over every texel a sample
/// that reads this one can also read in the same filter: its 3³
/// neighbourhood, the 3³ around its parent and the 6³ of its neighbours'
/// children in the mips the texture unit blends it with.
fn reads(levels: &[Vec<[f64; 3]>], r0: i64) -> Vec<Vec<[[f64; 3]; 2]>> {
    (0..levels.len())
        .map(|k| {
            let r = (r0 >> k).max(1);
            (0..r * r * r)
                .map(|i| {
                    let c = [i % r, i / r % r, i / (r * r)];
                    let mut mm = [[f64::MAX; 3], [f64::MIN; 3]];
                    merge_box(&mut mm, &levels[k], r, c.map(|v| v - 1), c.map(|v| v + 1));
                    if k + 1 < levels.len() {
                        let rp = (r0 >> (k + 1)).max(1);
                        merge_box(&mut mm, &levels[k + 1], rp, c.map(|v| v / 2 - 1), c.map(|v| v / 2 + 1));
                    }
                    if k >= 1 {
                        merge_box(&mut mm, &levels[k - 1], r0 >> (k - 1), c.map(|v| 2 * v - 2), c.map(|v| 2 * v + 3));
                    }
                    [std::array::from_fn(|a| mm[1][a] - mm[0][a]), mm[1]]
                })
                .collect()
        })
        .collect()
}

/// The pyramids through which the exact filter sees at least as much
/// (the first) and at most as much extinction (the second) as the texture
/// unit can at every sample, as the twin takes it along the samples
/// `real`'s jumps allow: each texel ± κ·(range read) ± κ·largest, rounded
/// outward; texels may go negative (the shader and the twin clamp a
/// sample, not a texel, at 0).
pub fn bounding(c: &TraceCapture, kappa_range: f64, real: &VoxelPyramid) -> (VoxelPyramid, VoxelPyramid) {
    let levels = levels_of(c);
    let reads = reads(&levels, c.grid.resolution as i64);
    let side = |sign: f64| {
        let outward = |v: f64| (v + sign * 1e-6 * v.abs()) as f32;
        let directional: Vec<Vec<[f32; 3]>> = levels
            .iter()
            .zip(&reads)
            .map(|(l, rm)| {
                l.iter()
                    .zip(rm)
                    .map(|(t, rm)| {
                        std::array::from_fn(|a| outward(t[a] + sign * (kappa_range * rm[0][a] + KAPPA_MAX * rm[1][a])))
                    })
                    .collect()
            })
            .collect();
        VoxelPyramid::anisotropic(c.grid.resolution, &directional).with_jumps_of(real)
    };
    (side(1.0), side(-1.0))
}
