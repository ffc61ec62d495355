//! The borders between sectors, as arcs of great circles in the local
//! frame: the edges of the cones' spherical Voronoi diagram whose two cones
//! belong to different sectors. The sector prefilter (`sectors.glsl`) walks
//! the environment row by row; along a row a texel's sector can change only
//! where the row crosses one of these arcs (or the horizon), so the arcs
//! give every row's breakpoints and the texels between two breakpoints are
//! summed at once.
//!
//! The edge between cones p and q lies on their bisector plane, normal
//! u = (a_p − a_q)/|a_p − a_q|. Parametrise that great circle as
//! x(t) = cos t·e₁ + sin t·e₂ with e₁ the midpoint of a_p and a_q: the edge
//! is where p (tied with q) beats every other cone r, i.e. (a_p − a_r)·x ≥ 0
//! for all r. Only its part above the local horizon can separate texels
//! that count, so z ≥ −`BELOW_HORIZON` is a condition too. Each condition
//! is a half circle (that one a little more), and the edge is shorter than
//! a half circle, so the border is one arc or nothing. It is found by
//! sampling t and refined by bisection, in f64; an edge shorter than the
//! samples' spacing is found from the best sample by a local search.

use super::cones::{ConeSet, SectorLayout};
use glam::DVec3;
use std::f64::consts::{PI, TAU};

/// Most borders a layout can have: a spherical Voronoi diagram of K sites
/// has at most 3K − 6 edges (`src/shader_constants.rs`).
pub const MAX_BORDERS: usize = crate::shader_constants::MAX_SECTOR_BORDERS as usize;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectorBorder {
    /// Unit normal of the bisector plane, from q's side towards p's.
    pub plane: DVec3,
    /// Unit midpoint of the arc.
    pub mid: DVec3,
    /// Angle from `mid` to either end of the arc (π: the whole circle).
    pub half_length: f64,
    /// The two cones (p, q).
    pub cones: [usize; 2],
}

/// Samples around each bisector circle before the ends are refined.
const SAMPLES: usize = 4096;

/// How far below the horizon (sine) a border is kept: past the horizon it
/// separates only texels that the horizon leaves out, but an edge that
/// ends just above the horizon keeps a length the samples find.
const BELOW_HORIZON: f64 = 0.02;

/// Every border of `layout`: one arc per Voronoi edge between cones of
/// different sectors, above the horizon (none when one sector holds all
/// cones).
pub fn sector_borders(cones: &ConeSet, layout: &SectorLayout) -> Vec<SectorBorder> {
    let axes = &cones.axes;
    let mut borders = Vec::new();
    for p in 0..axes.len() {
        for q in p + 1..axes.len() {
            if layout.sector_of_cone[p] != layout.sector_of_cone[q] {
                borders.extend(edge(axes, p, q));
            }
        }
    }
    assert!(borders.len() <= MAX_BORDERS, "{} borders exceed {MAX_BORDERS}", borders.len());
    borders
}

/// The Voronoi edge between cones p and q, if they share one.
fn edge(axes: &[DVec3], p: usize, q: usize) -> Option<SectorBorder> {
    let plane = (axes[p] - axes[q]).normalize();
    let e1 = (axes[p] + axes[q]).normalize();
    let e2 = plane.cross(e1);
    let at = |t: f64| e1 * t.cos() + e2 * t.sin();
    // ≥ 0 where p and q are the nearest cones (ties with q by construction)
    // above the horizon.
    let slack = |t: f64| {
        let x = at(t);
        let others = (0..axes.len()).filter(|&r| r != p && r != q);
        others.map(|r| (axes[p] - axes[r]).dot(x)).fold(x.z + BELOW_HORIZON, f64::min)
    };
    let step = TAU / SAMPLES as f64;
    let t_of = |i: usize| -PI + step * i as f64;
    let inside: Vec<bool> = (0..SAMPLES).map(|i| slack(t_of(i)) >= 0.0).collect();
    if inside.iter().all(|&v| v) {
        return Some(SectorBorder { plane, mid: e1, half_length: PI, cones: [p, q] });
    }
    if !inside.contains(&true) {
        // A short edge between two samples: climb from the best one.
        let best = (0..SAMPLES).map(t_of).max_by(|&a, &b| slack(a).total_cmp(&slack(b)))?;
        let (mut t, mut h) = (best, step);
        while h > 1e-12 {
            let next = [t - h, t + h].into_iter().find(|&c| slack(c) > slack(t));
            match next {
                Some(c) => t = c,
                None => h *= 0.5,
            }
        }
        return (slack(t) >= 0.0).then(|| SectorBorder { plane, mid: at(t), half_length: 0.0, cones: [p, q] });
    }
    // The first sample inside after one outside, then the run inside from
    // it. One arc (module docs): a second would be an edge this table misses.
    let starts: Vec<usize> = (0..SAMPLES).filter(|&i| inside[i] && !inside[(i + SAMPLES - 1) % SAMPLES]).collect();
    assert!(starts.len() <= 1, "the border between cones {p} and {q} is not one arc");
    let start = *starts.first()?;
    let len = (0..SAMPLES).take_while(|&k| inside[(start + k) % SAMPLES]).count();
    // Bisect each end between its last sample outside and first inside.
    let refine = |mut out: f64, mut inn: f64| {
        for _ in 0..60 {
            let m = 0.5 * (out + inn);
            if slack(m) >= 0.0 {
                inn = m;
            } else {
                out = m;
            }
        }
        inn
    };
    let t0 = refine(t_of(start) - step, t_of(start));
    let last = t_of(start) + step * (len - 1) as f64;
    let t1 = refine(last + step, last);
    let mid = at(0.5 * (t0 + t1));
    Some(SectorBorder { plane, mid, half_length: 0.5 * (t1 - t0), cones: [p, q] })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hemisphere::nearest_cone;

    fn random_unit(seed: &mut u64) -> DVec3 {
        let mut next = || {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            (*seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (z, phi) = (2.0 * next() - 1.0, next() * TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Where the nearest two cones of a direction nearly tie and belong to
    /// different sectors, the direction lies on their border's arc.
    #[test]
    fn every_near_tie_between_sectors_lies_on_a_border() {
        let mut seed = 0x51ed_270b_27a4_c3d1;
        for (k, n) in [(15, 5), (15, 3), (15, 15), (24, 24), (24, 6), (9, 3), (6, 2)] {
            let cones = ConeSet::new(k).unwrap();
            let layout = SectorLayout::new(&cones, n).unwrap();
            let borders = sector_borders(&cones, &layout);
            let (mut ties, mut tried) = (0, 0);
            while ties < 2000 {
                tried += 1;
                let x = random_unit(&mut seed);
                if x.z < -BELOW_HORIZON {
                    continue;
                }
                let p = nearest_cone(&cones.axes, x);
                let q = (0..k)
                    .filter(|&j| j != p)
                    .max_by(|&a, &b| cones.axes[a].dot(x).total_cmp(&cones.axes[b].dot(x)))
                    .unwrap();
                let u = (cones.axes[p] - cones.axes[q]).normalize();
                if layout.sector_of_cone[p] == layout.sector_of_cone[q] || u.dot(x) > 2e-3 {
                    continue;
                }
                ties += 1;
                let on_plane = (x - u * u.dot(x)).normalize();
                let pair = [p.min(q), p.max(q)];
                let border = borders.iter().find(|b| b.cones == pair);
                let border = border.unwrap_or_else(|| panic!("K={k} N={n}: no border between {pair:?} at {x:?}"));
                let off = on_plane.angle_between(border.mid) - border.half_length;
                assert!(off < 1e-2, "K={k} N={n}: {x:?} is {off} past the end of {pair:?}");
            }
            assert!(tried < 2_000_000, "K={k} N={n}: ties too rare to test");
        }
    }

    /// Both sides of the test above: no border where the cones do not meet,
    /// and a border's midpoint really ties its two cones ahead of all others.
    #[test]
    fn borders_are_voronoi_edges_between_sectors() {
        for (k, n) in [(15, 5), (15, 15), (24, 24), (6, 2)] {
            let cones = ConeSet::new(k).unwrap();
            let layout = SectorLayout::new(&cones, n).unwrap();
            let borders = sector_borders(&cones, &layout);
            for b in &borders {
                let [p, q] = b.cones;
                assert_ne!(layout.sector_of_cone[p], layout.sector_of_cone[q]);
                let (dp, dq) = (cones.axes[p].dot(b.mid), cones.axes[q].dot(b.mid));
                assert!((dp - dq).abs() < 1e-12 && b.plane.dot(b.mid).abs() < 1e-12 && b.mid.z >= -BELOW_HORIZON);
                for r in (0..k).filter(|&r| r != p && r != q) {
                    assert!(cones.axes[r].dot(b.mid) < dp, "K={k}: cone {r} beats {p}, {q} at their border");
                }
            }
            // The zenith cone of K = 15 borders all 7 cones of the first
            // ring; with N = 15 every Voronoi edge above the horizon is a
            // border: 7 + 14 between the rings + 7 around each ring.
            let zenith = borders.iter().filter(|b| b.cones[0] == 0).count();
            if k == 15 && n == 15 {
                assert_eq!(zenith, 7);
                assert_eq!(borders.len(), 35);
            }
        }
        let cones = ConeSet::new(15).unwrap();
        assert!(sector_borders(&cones, &SectorLayout::new(&cones, 1).unwrap()).is_empty());
    }
}
