//! The nearest cone of a local direction in a few dot products: the upper
//! hemisphere cut into `SECTOR_CELLS`² cells of an octahedral map, each
//! listing the cones that can be nearest anywhere in it. The sector
//! prefilter (`sectors.glsl`, `sector_cells.glsl`) classifies a run of
//! texels by its middle texel against its cell's list, not all K cones.
//!
//! Cone j can be nearest nowhere in a disk of angular radius ρ around c
//! when some cone i is nearer everywhere in it, which holds when
//! (a_i − a_j)·c ≥ |a_i − a_j| sin ρ (the plane between them passes farther
//! than ρ from c). A cell keeps every cone no other cone rules out so, for
//! ρ = the cell's radius + `CANDIDATE_REACH`. Away from Voronoi vertices
//! that is one or two cones; the most, 8, is at the zenith of K = 24,
//! where its first ring of 8 meets.

use super::cones::ConeSet;
use glam::DVec3;

/// Cells per side (`src/shader_constants.rs`).
pub const SECTOR_CELLS: u32 = crate::shader_constants::SECTOR_CELLS;

/// Slack (radians) past a cell's edge that its list also covers: the
/// shader finds the cell of an f32 direction, which may round over the
/// edge.
pub const CANDIDATE_REACH: f64 = 1e-3;

/// Candidates a cell lists (sector_cells.glsl): eight bytes in two words.
pub const MAX_CANDIDATES: usize = 8;

/// The table as the shader reads it, per cell and row-major over the map's
/// (s, t) square: the candidate cones as bytes in two words (nearest to the
/// centre first, that one again in unused bytes), how many there are, and
/// a zero.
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

/// The candidate list's three table words: bytes (two words), the count.
fn pack(list: &[usize]) -> [u32; 3] {
    assert!(list.len() <= MAX_CANDIDATES, "{} candidate cones in one cell", list.len());
    let mut bytes = [list[0] as u32; MAX_CANDIDATES];
    for (slot, &j) in bytes.iter_mut().zip(list) {
        *slot = j as u32;
    }
    let word = |half: &[u32]| half.iter().enumerate().fold(0, |word, (k, &j)| word | j << (8 * k));
    [word(&bytes[..4]), word(&bytes[4..]), list.len() as u32]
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
    /// The table for `cones` (the layout does not enter: a cell lists
    /// cones, the shader maps them to sectors).
    pub fn new(cones: &ConeSet) -> SectorCells {
        // Cone indices are bytes in the table.
        assert!(cones.len() <= 256);
        let cells = cell_geometry()
            .iter()
            .map(|&(centre, radius)| {
                let [low, high, count] = pack(&candidates(&cones.axes, centre, radius + CANDIDATE_REACH));
                [low, high, count, 0]
            })
            .collect();
        SectorCells { cells }
    }

    /// The cell's candidate cones for a local direction, as the shader
    /// looks them up.
    pub fn candidates(&self, local: DVec3) -> Vec<u32> {
        let (i, j) = cell_of(local);
        let [low, high, count, _] = self.cells[(j * SECTOR_CELLS + i) as usize];
        (0..count as usize).map(|k| (if k < 4 { low } else { high }).wrapping_shr(8 * (k % 4) as u32) & 0xff).collect()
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
    fn the_nearest_cone_of_a_direction_is_one_of_its_cells_candidates() {
        let mut seed = 0x2545f4914f6cdd1d;
        for k in [6, 9, 15, 24] {
            let cones = ConeSet::new(k).unwrap();
            let table = SectorCells::new(&cones);
            for _ in 0..40_000 {
                let p = random_local(&mut seed);
                // Also a direction just past p (an f32 rounding over a cell's edge).
                let q = nearby(p, CANDIDATE_REACH, &mut seed);
                let truth = nearest_cone(&cones.axes, q) as u32;
                let list = table.candidates(p);
                assert!(list.contains(&truth), "K={k}: cone {truth} at {q:?} missing from {list:?} of {p:?}");
            }
            // Both sides: the lists must be short, or the test above passes
            // trivially. Measured: 1.05 (K = 6) to 1.15 (K = 24) per cell.
            let mean = table.cells.iter().map(|c| c[2] as f64).sum::<f64>() / table.cells.len() as f64;
            println!("K={k}: {mean:.2} candidates per cell");
            assert!(mean < 1.5, "K={k}: {mean} candidates per cell");
        }
    }
}
