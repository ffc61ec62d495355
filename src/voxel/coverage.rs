//! The face coverage of level 0 in f64: the CPU reference of what
//! `voxelize.frag` sums into the coverage image (design.md §3).
//!
//! Per voxel and axis a, c_a = Σ over the triangles of |A_a|, where A is the
//! vector area of the triangle clipped to the voxel (voxel units): the
//! share of the voxel's face along a that the piece covers when projected
//! along a. One sheet through a voxel covers its face along the sheet's
//! normal once; two coincident faces (a closed slab thinner than a voxel)
//! cover it twice, which the pyramid's first level clamps to once.

use super::twin::{relative_area, DEGENERATE_REL_AREA};
use super::VoxelGrid;
use crate::scene::Scene;
use glam::DVec3;

/// Level 0's coverage, `[z][y][x]`: the faces covered along x, y, z, how
/// many triangle pieces added to each voxel (each rounds on the GPU), and
/// per axis whether a piece of at least half a coverage unit faced +
/// (bit 2a) or − (bit 2a + 1) along it.
pub struct Coverage {
    pub faces: Vec<[f64; 3]>,
    pub pieces: Vec<u32>,
    pub facing: Vec<u8>,
}

/// The coverage of every voxel of `grid` by `scene`'s triangles (zero-area
/// ones skipped, as both voxelizers skip them).
pub fn coverage(scene: &Scene, grid: &VoxelGrid) -> Coverage {
    let r = grid.resolution as usize;
    let mut faces = vec![[0.0; 3]; grid.voxel_count()];
    let mut pieces = vec![0u32; grid.voxel_count()];
    let mut facing = vec![0u8; grid.voxel_count()];
    for (t, _) in scene.world_triangles() {
        let v = t.map(|p| grid.to_voxel(p.as_dvec3()));
        if relative_area(&v).partial_cmp(&DEGENERATE_REL_AREA) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let n = (v[1] - v[0]).cross(v[2] - v[0]).abs();
        let dominant = if n.x >= n.y && n.x >= n.z {
            0
        } else if n.y >= n.z {
            1
        } else {
            2
        };
        // Closed boxes, as the occupancy: a piece on a voxel plane covers
        // the voxel below it too.
        let below = |a: f64| a.floor() - if a == a.floor() { 1.0 } else { 0.0 };
        let lo = v[0].min(v[1]).min(v[2]);
        let lo = DVec3::new(below(lo.x), below(lo.y), below(lo.z)).max(DVec3::ZERO);
        let hi = v[0].max(v[1]).max(v[2]).floor().min(DVec3::splat(r as f64 - 1.0));
        if lo.cmpgt(hi).any() {
            continue;
        }
        for z in lo.z as usize..=hi.z as usize {
            for y in lo.y as usize..=hi.y as usize {
                for x in lo.x as usize..=hi.x as usize {
                    let a = clipped_vector_area(&v, DVec3::new(x as f64, y as f64, z as f64), dominant);
                    if a != DVec3::ZERO {
                        let i = (z * r + y) * r + x;
                        let f = &mut faces[i];
                        for axis in 0..3 {
                            f[axis] += a[axis].abs();
                            // The GPU flags a piece whose share rounds to a unit or more.
                            if a[axis].abs() * crate::shader_constants::COVERAGE_SCALE as f64 >= 0.5 {
                                facing[i] |= 1 << (2 * axis + (a[axis] < 0.0) as usize);
                            }
                        }
                        pieces[i] += 1;
                    }
                }
            }
        }
    }
    Coverage { faces, pieces, facing }
}

/// Slack of the voxel along a triangle's dominant axis, as the occupancy
/// has (`Z_MARGIN` in voxel_common.glsl): a sheet on the plane between two
/// voxels covers both.
pub const DOMINANT_MARGIN: f64 = 1e-3;

/// The vector area of triangle `t` clipped to the unit cube at `corner`,
/// widened by `DOMINANT_MARGIN` along axis `dominant`.
pub fn clipped_vector_area(t: &[DVec3; 3], corner: DVec3, dominant: usize) -> DVec3 {
    let mut poly: Vec<DVec3> = t.to_vec();
    for axis in 0..3 {
        let m = if axis == dominant { DOMINANT_MARGIN } else { 0.0 };
        for (bound, keep_below) in [(corner[axis] - m, false), (corner[axis] + 1.0 + m, true)] {
            poly = clip(&poly, |p| if keep_below { p[axis] - bound } else { bound - p[axis] });
            if poly.len() < 3 {
                return DVec3::ZERO;
            }
        }
    }
    let mut sum = DVec3::ZERO;
    for i in 0..poly.len() {
        sum += poly[i].cross(poly[(i + 1) % poly.len()]);
    }
    sum * 0.5
}

/// Sutherland–Hodgman: the part of the convex polygon `p` where `side` ≤ 0.
fn clip(p: &[DVec3], side: impl Fn(DVec3) -> f64) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(p.len() + 1);
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        let (da, db) = (side(a), side(b));
        if da <= 0.0 {
            out.push(a);
        }
        if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
            out.push(a + (b - a) * (da / (da - db)));
        }
    }
    out
}

/// Whether a packed texel holds a piece facing + (`sign` 0) or − (1) along `axis`.
pub fn faces(texel: u32, axis: usize, sign: usize) -> bool {
    texel & (1 << (24 + 2 * axis + sign)) != 0
}

/// Level 0 of the anisotropic pyramid from packed coverage (`[z][y][x]`,
/// side `r`) in f64, as `voxel_mips_directional_first.comp` makes it: inside
/// corners closed, then per axis the optical depth −ln(1 − min(c, 1)(1 −
/// e^−depth)) of a voxel's crossing, capped at `depth`.
pub fn level0_f64(packed: &[u32], r: usize, depth: f64) -> Vec<[f64; 3]> {
    let at = |p: [i64; 3]| -> u32 {
        if p.iter().any(|&v| v < 0 || v >= r as i64) {
            return 0;
        }
        packed[((p[2] as usize * r) + p[1] as usize) * r + p[0] as usize]
    };
    (0..packed.len())
        .map(|i| {
            let p = [(i % r) as i64, (i / r % r) as i64, (i / (r * r)) as i64];
            let texel = packed[i];
            let mut c = unpack(texel).map(|v| v.min(1.0));
            for a in 0..3 {
                for b in a + 1..3 {
                    for (sa, sb) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        if !(faces(texel, a, sa) && faces(texel, b, sb)) {
                            continue;
                        }
                        // Each surface goes on where the other faces.
                        let (mut pa, mut pb) = (p, p);
                        pa[a] += if sa == 0 { 1 } else { -1 };
                        pb[b] += if sb == 0 { 1 } else { -1 };
                        if faces(at(pa), b, sb) && faces(at(pb), a, sa) {
                            c[a] = 1.0;
                            c[b] = 1.0;
                        }
                    }
                }
            }
            c.map(|c| (-(1.0 - c * (1.0 - (-depth).exp())).max((-depth).exp()).ln()).min(depth))
        })
        .collect()
}

/// Unpacks a coverage texel (`passes::voxelize::COVERAGE_FORMAT`) into
/// faces along x, y, z.
pub fn unpack(texel: u32) -> [f64; 3] {
    let scale = crate::shader_constants::COVERAGE_SCALE as f64;
    [0, 8, 16].map(|shift| ((texel >> shift) & 255) as f64 / scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_through_a_voxel_covers_its_face_once_along_its_normal() {
        // The plane y = 0.3 as two triangles spanning [−1, 2]² in x and z.
        let a = [DVec3::new(-1.0, 0.3, -1.0), DVec3::new(2.0, 0.3, -1.0), DVec3::new(2.0, 0.3, 2.0)];
        let b = [DVec3::new(-1.0, 0.3, -1.0), DVec3::new(2.0, 0.3, 2.0), DVec3::new(-1.0, 0.3, 2.0)];
        let sum = clipped_vector_area(&a, DVec3::ZERO, 1) + clipped_vector_area(&b, DVec3::ZERO, 1);
        assert!((sum.y.abs() - 1.0).abs() < 1e-12 && sum.x == 0.0 && sum.z == 0.0, "{sum}");
    }

    #[test]
    fn a_tilted_sheet_splits_its_face_between_the_voxels_it_crosses() {
        // x + y = 1.5 through the column x ∈ [0, 1], z ∈ [0, 1]: along x it
        // covers the face of voxel y = 0 by half and of y = 1 by half, and
        // DOMINANT_MARGIN more (x, its dominant axis, is widened by it).
        let (p, q) = (DVec3::new(1.5, 0.0, -1.0), DVec3::new(-0.5, 2.0, -1.0));
        let up = DVec3::new(0.0, 0.0, 3.0);
        let tris = [[p, q, q + up], [p, q + up, p + up]];
        let at = |y: f64| tris.iter().map(|t| clipped_vector_area(t, DVec3::new(0.0, y, 0.0), 0)).sum::<DVec3>();
        let (lower, upper) = (at(0.0), at(1.0));
        let half = 0.5 + DOMINANT_MARGIN;
        assert!((lower.x.abs() - half).abs() < 1e-12 && (upper.x.abs() - half).abs() < 1e-12, "{lower} {upper}");
        assert!((lower.y.abs() - half).abs() < 1e-12 && lower.z.abs() < 1e-12, "{lower}");
    }

    #[test]
    fn unpack_reads_the_three_fields() {
        let s = crate::shader_constants::COVERAGE_SCALE;
        let texel = s | (2 * s) << 8 | (s / 2) << 16;
        assert_eq!(unpack(texel), [1.0, 2.0, 0.5]);
    }
}
