//! Which sector a local direction lies in, answered by one table lookup for
//! most directions: the upper hemisphere cut into `SECTOR_CELLS`² cells of
//! an octahedral map, each holding the sector that owns the whole cell, a
//! lower bound of how far inside it the cell lies, and the few cones that
//! can be nearest anywhere within `CANDIDATE_REACH` of the cell. The sector
//! prefilter (`sectors.glsl`, `sector_cells.glsl`) adds env blocks whole
//! with the first two; a block too near a sector border is refined, and its
//! texels compare only the candidates of its centre's cell, so the
//! prefilter's sums do not change.
//!
//! The margin: for sector s, g_s(p) = max over cones j ∈ s of min over
//! cones k ∉ s of p·u_jk, with u_jk the unit normal of the bisector plane
//! between a_j and a_k. g_s(p) > 0 means some cone of s is nearer to p than
//! every cone outside s, so p's nearest cone is in s; a cap of directions
//! around p with sine radius w ≤ g_s(p) lies wholly on the near side of all
//! those planes. Each p·u is 1-Lipschitz in the angle, so g_s is too: over a
//! cell of angular radius δ around its centre c, g_s ≥ g_s(c) − δ, the bound
//! a cell stores.
//!
//! The candidates: cone j can be nearest nowhere in a disk of angular
//! radius ρ around c when some cone i is nearer everywhere in it, which
//! holds when (a_i − a_j)·c ≥ |a_i − a_j| sin ρ (the plane between them
//! passes farther than ρ from c). The cell keeps every cone no other cone
//! rules out so, for ρ = the cell's radius + `CANDIDATE_REACH`: a cap of
//! that radius centred anywhere in the cell has its nearest cones among
//! them.

use super::cones::{ConeSet, SectorLayout};
use glam::DVec3;

/// Cells per side (`src/shared.rs`).
pub const SECTOR_CELLS: u32 = crate::shared::SECTOR_CELLS;

/// A cell's sector when no sector owns the whole cell.
pub const NO_SECTOR: u32 = u32::MAX;

/// The cap radius (radians) the candidate lists serve: the fine blocks of a
/// 512×256 map reach 1.6° from their centre (less on larger maps); wider
/// caps, or cells with more candidates, take the shader's slow path.
pub const CANDIDATE_REACH: f64 = crate::shared::SECTOR_CANDIDATE_REACH_MRAD as f64 * 1e-3;

/// Candidates a cell lists (`MAX_CANDIDATES` in sectors.glsl): four bytes.
pub const MAX_CANDIDATES: usize = 4;

/// The table as the shader reads it, per cell and row-major over the map's
/// (s, t) square: sector or `NO_SECTOR`, margin as f32 bits, the candidate
/// cones as bytes (nearest to the centre first, that one again in unused
/// bytes), and how many candidates there are (above `MAX_CANDIDATES`: the
/// list is not usable).
#[derive(Clone, Debug, PartialEq)]
pub struct SectorCells {
    pub cells: Vec<[u32; 4]>,
}

/// The octahedral map of the upper hemisphere onto [−1, 1]²: u, v = x, y
/// over |x|+|y|+|z|, then s = u+v, t = u−v (so z = 1 − max(|s|, |t|)).
/// As `sector_cell` in sector_cells.glsl.
pub fn cell_of(local: DVec3) -> (u32, u32) {
    let l1 = local.x.abs() + local.y.abs() + local.z.abs();
    let (u, v) = (local.x / l1, local.y / l1);
    let index =
        |a: f64| (((a + 1.0) * 0.5 * SECTOR_CELLS as f64).floor() as i64).clamp(0, SECTOR_CELLS as i64 - 1) as u32;
    (index(u + v), index(u - v))
}

/// The direction at square coordinates (s, t) ∈ [−1, 1]².
fn direction_at(s: f64, t: f64) -> DVec3 {
    let (u, v) = ((s + t) * 0.5, (s - t) * 0.5);
    DVec3::new(u, v, 1.0 - s.abs().max(t.abs())).normalize()
}

/// Per cone j: its sector and the unit bisector normals u_jk towards every
/// cone k of another sector (tabulated once per layout, not per cell).
fn bisectors(cones: &ConeSet, layout: &SectorLayout) -> Vec<(usize, Vec<DVec3>)> {
    let of = &layout.sector_of_cone;
    (0..of.len())
        .map(|j| {
            let others = (0..of.len()).filter(|&k| of[k] != of[j]);
            (of[j] as usize, others.map(|k| (cones.axes[j] - cones.axes[k]).normalize()).collect())
        })
        .collect()
}

/// g_s(p) for every sector (the module docs); +∞ when one sector holds
/// every cone.
fn margins(sectors: usize, bisectors: &[(usize, Vec<DVec3>)], p: DVec3) -> Vec<f64> {
    let mut best = vec![f64::NEG_INFINITY; sectors];
    for (s, normals) in bisectors {
        let nearest_other = normals.iter().map(|u| p.dot(*u)).fold(f64::INFINITY, f64::min);
        best[*s] = best[*s].max(nearest_other);
    }
    best
}

/// The cones that can be nearest somewhere within `radius` of `centre`
/// (module docs), nearest to the centre first.
fn candidates(axes: &[DVec3], centre: DVec3, radius: f64) -> Vec<usize> {
    let sin = radius.min(std::f64::consts::FRAC_PI_2).sin();
    let ruled_out = |j: usize| {
        (0..axes.len()).any(|i| {
            let u = axes[i] - axes[j];
            i != j && u.dot(centre) >= u.length() * sin
        })
    };
    let mut list: Vec<usize> = (0..axes.len()).filter(|&j| !ruled_out(j)).collect();
    list.sort_by(|&a, &b| axes[b].dot(centre).total_cmp(&axes[a].dot(centre)));
    list
}

/// The candidate list's two table words: bytes, and the count.
fn pack(list: &[usize]) -> [u32; 2] {
    let mut bytes = [list[0] as u32; MAX_CANDIDATES];
    for (slot, &j) in bytes.iter_mut().zip(list) {
        *slot = j as u32;
    }
    [bytes.iter().enumerate().fold(0, |word, (k, &j)| word | j << (8 * k)), list.len() as u32]
}

/// Samples per cell side for the cell's angular radius.
const RADIUS_SAMPLES: u32 = 8;

/// The angle from the cell's centre direction that covers the whole cell:
/// the farthest of a grid of points, plus the widest grid square's diagonal
/// (every point of the cell is that near to a grid point).
fn cell_radius(i: u32, j: u32, centre: DVec3) -> f64 {
    let step = 2.0 / SECTOR_CELLS as f64;
    let at = |a: u32, b: u32| {
        let f = |c: u32, k: u32| -1.0 + step * (c as f64 + k as f64 / RADIUS_SAMPLES as f64);
        direction_at(f(i, a), f(j, b))
    };
    let (mut far, mut diagonal) = (0.0f64, 0.0f64);
    for a in 0..=RADIUS_SAMPLES {
        for b in 0..=RADIUS_SAMPLES {
            far = far.max(centre.angle_between(at(a, b)));
            if a < RADIUS_SAMPLES && b < RADIUS_SAMPLES {
                diagonal = diagonal.max(at(a, b).angle_between(at(a + 1, b + 1)));
                diagonal = diagonal.max(at(a + 1, b).angle_between(at(a, b + 1)));
            }
        }
    }
    far + diagonal
}

/// Every cell's centre direction and angular radius, row-major: the same
/// for every layout, so computed once per process.
fn cell_geometry() -> &'static [(DVec3, f64)] {
    static GEOMETRY: std::sync::OnceLock<Vec<(DVec3, f64)>> = std::sync::OnceLock::new();
    GEOMETRY.get_or_init(|| {
        let step = 2.0 / SECTOR_CELLS as f64;
        (0..SECTOR_CELLS)
            .flat_map(|j| (0..SECTOR_CELLS).map(move |i| (i, j)))
            .map(|(i, j)| {
                let centre = direction_at(-1.0 + step * (i as f64 + 0.5), -1.0 + step * (j as f64 + 0.5));
                (centre, cell_radius(i, j, centre))
            })
            .collect()
    })
}

impl SectorCells {
    pub fn new(cones: &ConeSet, layout: &SectorLayout) -> SectorCells {
        let bisectors = bisectors(cones, layout);
        // Cone indices are bytes in the table.
        assert!(cones.len() <= 256);
        let cells = cell_geometry()
            .iter()
            .map(|&(centre, radius)| {
                let g = margins(layout.sectors, &bisectors, centre);
                let (sector, best) =
                    g.iter().enumerate().fold((0, f64::NEG_INFINITY), |a, (s, &m)| if m > a.1 { (s, m) } else { a });
                // Margins above 2 say nothing more (a sine is at most 1 and the
                // blocks wider than a hemisphere carry 2).
                let margin = (best - radius).min(4.0);
                // A little past the reach: the shader finds the cell of an f32
                // centre, which may round over the cell's edge.
                let [packed, count] = pack(&candidates(&cones.axes, centre, radius + CANDIDATE_REACH + 1e-5));
                if margin > 0.0 {
                    [sector as u32, (margin as f32).to_bits(), packed, count]
                } else {
                    [NO_SECTOR, (-1.0f32).to_bits(), packed, count]
                }
            })
            .collect();
        SectorCells { cells }
    }

    /// The cell's sector and margin for a local direction, as the shader
    /// looks it up.
    pub fn lookup(&self, local: DVec3) -> (Option<u32>, f32) {
        let [sector, margin, ..] = self.cell(local);
        ((sector != NO_SECTOR).then_some(sector), f32::from_bits(margin))
    }

    /// The cell's candidate cones for a local direction, or None where the
    /// cell lists more than `MAX_CANDIDATES`.
    pub fn candidates(&self, local: DVec3) -> Option<Vec<u32>> {
        let [_, _, packed, count] = self.cell(local);
        let count = count as usize;
        (count <= MAX_CANDIDATES).then(|| (0..count).map(|k| (packed >> (8 * k)) & 0xff).collect())
    }

    fn cell(&self, local: DVec3) -> [u32; 4] {
        let (i, j) = cell_of(local);
        self.cells[(j * SECTOR_CELLS + i) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hemisphere::nearest_cone;

    fn random_local(seed: &mut u64) -> DVec3 {
        let mut next = || {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            (*seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (z, phi) = (next(), next() * std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn a_cell_claims_only_directions_of_its_sector_and_its_margin_holds() {
        let mut seed = 0x9e3779b97f4a7c15;
        for (k, n) in [(15, 5), (15, 3), (15, 15), (24, 6), (6, 2)] {
            let cones = ConeSet::new(k).unwrap();
            let layout = SectorLayout::new(&cones, n).unwrap();
            let table = SectorCells::new(&cones, &layout);
            let bis = bisectors(&cones, &layout);
            let (mut claimed, mut tried) = (0, 0);
            for _ in 0..40_000 {
                let p = random_local(&mut seed);
                let truth = layout.sector_of_cone[nearest_cone(&cones.axes, p)];
                tried += 1;
                if let (Some(s), margin) = table.lookup(p) {
                    claimed += 1;
                    assert_eq!(s, truth, "K={k} N={n}: {p:?}");
                    let g = margins(layout.sectors, &bis, p)[s as usize];
                    assert!(g >= margin as f64 - 1e-6, "K={k} N={n}: g {g} below the cell's bound {margin} at {p:?}");
                }
            }
            // Both sides: the table must answer most lookups (a table of
            // empty cells would pass the checks above). Measured: ≥ 94 %.
            assert!(claimed as f64 >= 0.85 * tried as f64, "K={k} N={n}: only {claimed} of {tried} claimed");
        }
    }

    /// A random unit vector within `reach` of p.
    fn nearby(p: DVec3, reach: f64, seed: &mut u64) -> DVec3 {
        loop {
            let q = random_local(seed);
            let r = (p + (q - p.dot(q) * p).normalize_or_zero() * (reach * 0.999).tan()).normalize_or_zero();
            if r != DVec3::ZERO && p.angle_between(r) < reach {
                return r;
            }
        }
    }

    #[test]
    fn the_nearest_cone_within_reach_of_a_cell_is_one_of_its_candidates() {
        let mut seed = 0x2545f4914f6cdd1d;
        for (k, n) in [(15, 5), (15, 15), (24, 6), (9, 3), (6, 2)] {
            let cones = ConeSet::new(k).unwrap();
            let table = SectorCells::new(&cones, &SectorLayout::new(&cones, n).unwrap());
            let (mut listed, mut tried) = (0, 0);
            for _ in 0..40_000 {
                let p = random_local(&mut seed);
                let q = nearby(p, CANDIDATE_REACH, &mut seed);
                tried += 1;
                if let Some(list) = table.candidates(p) {
                    listed += 1;
                    let truth = nearest_cone(&cones.axes, q) as u32;
                    assert!(list.contains(&truth), "K={k}: cone {truth} at {q:?} missing from {list:?} of {p:?}");
                }
            }
            // Both sides: lists longer than MAX_CANDIDATES must be rare, or
            // the shader's slow path does the work.
            println!("K={k}: {listed} of {tried} cells usable");
            assert!(listed as f64 >= 0.98 * tried as f64, "K={k}: only {listed} of {tried} cells usable");
        }
    }

    #[test]
    fn one_sector_owns_every_cell() {
        let cones = ConeSet::new(15).unwrap();
        let table = SectorCells::new(&cones, &SectorLayout::new(&cones, 1).unwrap());
        assert!(table.cells.iter().all(|c| c[0] == 0 && f32::from_bits(c[1]) == 4.0 && c[3] >= 1));
    }
}
