//! Cone sets over the hemisphere (local frame, z = normal) and the sector
//! layouts that group them — one source of truth, uploaded to shaders as
//! data. Each cone owns its angular Voronoi cell: a direction belongs to
//! the cone whose axis is nearest. Cones sit on rings (a zenith cone, then
//! rings staggered by half a step); the ring polar angles are solved so that
//! every Voronoi cell has the same solid angle 2π/K (to 1 %, the quadrature's
//! resolution), which makes any grouping of K/N cones an equal-solid-angle
//! sector. The weights are integrated numerically at construction.

use glam::DVec3;
use std::f64::consts::{PI, TAU};

/// Cone counts with a ring layout: K → cones per ring, from the zenith
/// down (a ring of 1 is the zenith cone). Rings of equal count, staggered by
/// half a step, keep one symmetry class per ring, so the ring angles alone
/// can make every cell the same size.
/// Third column: ring polar angles in degrees, from `ConeSet::solve_ring_angles`
/// (printed by `cargo run --release --example cone_sets -- --ring-angles`;
/// a test re-solves and compares them).
pub const LAYOUTS: [(usize, &[usize], &[f64]); 4] = [
    (6, &[1, 5], &[0.0, 63.4940]),
    (9, &[1, 8], &[0.0, 53.1026]),
    (15, &[1, 7, 7], &[0.0, 40.9007, 81.5071]),
    (24, &[8, 8, 8], &[33.5573, 61.0300, 77.9449]),
];

#[derive(Clone, Debug, PartialEq)]
pub struct ConeSet {
    /// Unit axes in the local frame (z ≥ 0).
    pub axes: Vec<DVec3>,
    /// Half-angle apertures: the cap with the cell's solid angle.
    pub half_angles: Vec<f64>,
    /// Cosine-weighted measure of each cell, ∫ (n·l) dl; Σ = π.
    pub weights: Vec<f64>,
    /// Solid angle of each cell; Σ = 2π.
    pub solid_angles: Vec<f64>,
}

/// Quadrature in (cos θ, φ): uniform in z = cos θ, every sample has the same
/// solid angle. Returns per-cell solid angle and cosine weight.
fn cell_measures(axes: &[DVec3], nz: usize, nphi: usize) -> (Vec<f64>, Vec<f64>) {
    let d_omega = (1.0 / nz as f64) * (TAU / nphi as f64);
    let (mut omega, mut cosw) = (vec![0.0; axes.len()], vec![0.0; axes.len()]);
    for i in 0..nz {
        let z = (i as f64 + 0.5) / nz as f64;
        let r = (1.0 - z * z).sqrt();
        for j in 0..nphi {
            let phi = (j as f64 + 0.5) * TAU / nphi as f64;
            let l = DVec3::new(r * phi.cos(), r * phi.sin(), z);
            let nearest = nearest_cone(axes, l);
            omega[nearest] += d_omega;
            cosw[nearest] += z * d_omega;
        }
    }
    (omega, cosw)
}

/// The cone whose axis is angularly nearest to `l` (ties: lowest index).
pub fn nearest_cone(axes: &[DVec3], l: DVec3) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (j, a) in axes.iter().enumerate() {
        let d = a.dot(l);
        if d > best.1 {
            best = (j, d);
        }
    }
    best.0
}

fn ring_axes(rings: &[usize], thetas: &[f64]) -> Vec<DVec3> {
    let mut axes = Vec::new();
    for (r, (&count, &theta)) in rings.iter().zip(thetas).enumerate() {
        let offset = if r % 2 == 0 { 0.0 } else { 0.5 };
        for i in 0..count {
            let phi = TAU * (i as f64 + offset) / count as f64;
            axes.push(DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    axes
}

impl ConeSet {
    /// The K-cone set (K ∈ 6, 9, 15, 24); 15 is the paper's and the default.
    pub fn new(k: usize) -> Result<ConeSet, String> {
        let Some(&(_, rings, degrees)) = LAYOUTS.iter().find(|(n, _, _)| *n == k) else {
            return Err(format!("--cones {k}: available cone sets are {:?}", LAYOUTS.map(|l| l.0)));
        };
        let thetas: Vec<f64> = degrees.iter().map(|d| d.to_radians()).collect();
        let axes = ring_axes(rings, &thetas);
        let (solid_angles, weights) = cell_measures(&axes, 512, 2048);
        let half_angles = solid_angles.iter().map(|o| (1.0 - o / TAU).clamp(-1.0, 1.0).acos()).collect();
        Ok(ConeSet { axes, half_angles, weights, solid_angles })
    }

    pub fn len(&self) -> usize {
        self.axes.len()
    }

    /// Solves the ring polar angles that give every Voronoi cell the solid
    /// angle 2π/K (how `LAYOUTS`' angles were found; a test re-solves them).
    pub fn solve_ring_angles(rings: &[usize]) -> Vec<f64> {
        let k: usize = rings.iter().sum();
        // Start from equal-area rings (cumulative area ∝ cone count), then
        // move each ring so the Voronoi areas inside it match its share.
        let mut cum = 0usize;
        let mut thetas: Vec<f64> = rings
            .iter()
            .map(|&c| {
                let (lo, hi) = (cum as f64 / k as f64, (cum + c) as f64 / k as f64);
                cum += c;
                if lo == 0.0 && c == 1 {
                    0.0
                } else {
                    (1.0 - 0.5 * (lo + hi)).acos()
                }
            })
            .collect();
        let (nz, nphi) = (128, 512);
        for _sweep in 0..3 {
            for r in 1..rings.len() {
                let inner: usize = rings[..r].iter().sum();
                let target = inner as f64 * TAU / k as f64;
                let inner_area = |theta: f64, thetas: &mut Vec<f64>| {
                    thetas[r] = theta;
                    let (omega, _) = cell_measures(&ring_axes(rings, thetas), nz, nphi);
                    omega[..inner].iter().sum::<f64>()
                };
                // Moving ring r outwards grows the cells inside it.
                let (mut lo, mut hi) = (thetas[r - 1] + 1e-3, PI / 2.0);
                for _ in 0..24 {
                    let mid = 0.5 * (lo + hi);
                    if inner_area(mid, &mut thetas) < target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                thetas[r] = 0.5 * (lo + hi);
            }
        }
        thetas
    }

    pub fn is_empty(&self) -> bool {
        self.axes.is_empty()
    }
}

/// A grouping of the cones into N sectors.
#[derive(Clone, Debug, PartialEq)]
pub struct SectorLayout {
    pub sectors: usize,
    pub sector_of_cone: Vec<u32>,
}

impl SectorLayout {
    /// N sectors of K/N cones each, as azimuthal wedges: cones ordered by
    /// azimuth (the zenith cone first) and cut into equal runs. With equal
    /// cells, equal counts are equal solid angles.
    pub fn new(cones: &ConeSet, sectors: usize) -> Result<SectorLayout, String> {
        let k = cones.len();
        if sectors == 0 || !k.is_multiple_of(sectors) {
            return Err(format!(
                "--sectors {sectors} does not fit --cones {k}: the sector count must divide the cone count"
            ));
        }
        let mut order: Vec<usize> = (0..k).collect();
        let azimuth = |a: DVec3| if a.x.hypot(a.y) < 1e-9 { -1.0 } else { a.y.atan2(a.x).rem_euclid(TAU) };
        order.sort_by(|&i, &j| azimuth(cones.axes[i]).total_cmp(&azimuth(cones.axes[j])));
        let mut sector_of_cone = vec![0u32; k];
        for (rank, &cone) in order.iter().enumerate() {
            sector_of_cone[cone] = (rank / (k / sectors)) as u32;
        }
        let layout = SectorLayout { sectors, sector_of_cone };
        layout.check()?;
        Ok(layout)
    }

    /// Every sector must own a cone.
    pub fn check(&self) -> Result<(), String> {
        for s in 0..self.sectors as u32 {
            if !self.sector_of_cone.contains(&s) {
                return Err(format!("sector {s} of {} has no cone", self.sectors));
            }
        }
        Ok(())
    }

    /// V_i = Σ_{j∈i} w_j v_j / Σ_{j∈i} w_j from per-cone visibilities.
    pub fn sector_visibility(&self, cones: &ConeSet, v: &[f64]) -> Vec<f64> {
        let (mut num, mut den) = (vec![0.0; self.sectors], vec![0.0; self.sectors]);
        for (j, s) in self.sector_of_cone.iter().enumerate() {
            num[*s as usize] += cones.weights[j] * v[j];
            den[*s as usize] += cones.weights[j];
        }
        num.iter().zip(&den).map(|(n, d)| n / d).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tabulated_ring_angles_are_the_solved_ones() {
        for (k, rings, degrees) in LAYOUTS {
            for (solved, table) in ConeSet::solve_ring_angles(rings).iter().zip(degrees) {
                assert!(
                    (solved.to_degrees() - table).abs() < 0.05,
                    "K={k}: solved {} vs table {table}",
                    solved.to_degrees()
                );
            }
        }
    }

    #[test]
    fn cone_sets_tile_the_hemisphere_in_equal_cells() {
        for (k, _, _) in LAYOUTS {
            let c = ConeSet::new(k).unwrap();
            assert_eq!(c.len(), k);
            let w: f64 = c.weights.iter().sum();
            let o: f64 = c.solid_angles.iter().sum();
            assert!((w - PI).abs() < 1e-6 && (o - TAU).abs() < 1e-9, "K={k}: Σw = {w}, ΣΩ = {o}");
            for (j, (a, om)) in c.axes.iter().zip(&c.solid_angles).enumerate() {
                assert!((a.length() - 1.0).abs() < 1e-12 && a.z >= 0.0);
                let rel = (om / (TAU / k as f64) - 1.0).abs();
                assert!(rel < 0.01, "K={k}, cone {j}: cell solid angle off by {:.2}%", 100.0 * rel);
                assert!(c.half_angles[j] > 0.0 && c.half_angles[j] < PI / 2.0);
            }
        }
    }

    #[test]
    fn sector_layouts_group_equal_cells() {
        let c = ConeSet::new(15).unwrap();
        for n in [1, 3, 5, 15] {
            let s = SectorLayout::new(&c, n).unwrap();
            let mut area = vec![0.0; n];
            for (j, sec) in s.sector_of_cone.iter().enumerate() {
                area[*sec as usize] += c.solid_angles[j];
            }
            for a in area {
                assert!((a / (TAU / n as f64) - 1.0).abs() < 0.01, "N={n}: {a}");
            }
            // Full visibility is full visibility in every sector.
            assert!(s.sector_visibility(&c, &[1.0; 15]).iter().all(|v| (v - 1.0).abs() < 1e-12));
        }
        assert!(SectorLayout::new(&c, 4).unwrap_err().contains("does not fit"));
        assert!(SectorLayout::new(&c, 0).is_err());
        assert!(ConeSet::new(7).unwrap_err().contains("available"));
        let bad = SectorLayout { sectors: 3, sector_of_cone: vec![0, 0, 2] };
        assert!(bad.check().unwrap_err().contains("sector 1"));
    }

    #[test]
    fn one_sector_is_ambient_occlusion() {
        // N = 1: V_1 = Σ w_j v_j / Σ w_j, the AO of design.md §3.
        let c = ConeSet::new(15).unwrap();
        let v: Vec<f64> = (0..15).map(|j| (j as f64 * 0.37).fract()).collect();
        let ao = c.weights.iter().zip(&v).map(|(w, v)| w * v).sum::<f64>() / PI;
        let one = SectorLayout::new(&c, 1).unwrap().sector_visibility(&c, &v);
        assert!((one[0] - ao).abs() < 1e-6, "{} vs {ao}", one[0]);
    }
}
