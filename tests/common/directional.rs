//! The anisotropic pyramid's levels against the f64 construction
//! (src/voxel/directional.rs), step by step and as a chain: shared by the
//! construction's own test (tests/anisotropic.rs) and the pyramid after a
//! region re-voxelization (tests/dynamic.rs).

use dirocc::voxel::directional::{directional_f64, next_level_f64, ChildLevel};

/// Level 0 of a pyramid: its depth across each voxel along x, y, z.
pub enum Base<'a> {
    /// An occupancy (non-zero = occupied) with this depth per occupied voxel on every axis.
    Occupancy(&'a [u8], f32),
    /// Level 0 as stored (extinction per voxel along x, y, z).
    Stored(&'a [[f32; 3]]),
}

/// Each stored level (`levels`: 1.. of a `r`³ anisotropic pyramid built
/// on `base`) lies within the f16 rounding of the f64 construction from
/// the level below it as stored (level 1: from the base), and the f64
/// construction's ±X, ±Y, ±Z faces agree.
pub fn check_levels_f64(name: &str, base: Base, r: u32, levels: &[Vec<[f32; 3]>]) -> (f64, f64) {
    assert_eq!(levels.len(), r.trailing_zeros() as usize, "{name}: level count");
    // Vulkan lets an f32 → f16 store round either way (one f16 step, 2^−10
    // relative), and subnormal halves are spaced 6e-8. In f32, exp(x) may be
    // off by 3 + 2|x| ulp and log by 3 ulp, or 2^−21 absolute near 1
    // (Vulkan's SPIR-V precision table): with child depths up to 64 a
    // child's transmittance is off by ≤ 131 ulp (7.8e-6 relative), so the
    // log of a mean of them by ≤ 7.8e-6 + 2^−21 ≈ 8.3e-6, twice along a
    // column of two children: 1.7e-5 in optical depth across the cell. The
    // bound's 4e-5 is 2.4× that.
    let within =
        |got: f32, want: f64, cell: f64| (got as f64 - want).abs() <= want.abs() * 0.5f64.powi(10) + 4e-5 / cell + 6e-8;
    let mut worst = 0.0f64;
    let mut size = r;
    for k in 0..levels.len() {
        let below = match (k, &base) {
            (0, Base::Occupancy(occupancy, depth)) => ChildLevel::Occupancy { occupancy, depth0: *depth },
            (0, Base::Stored(level0)) => ChildLevel::Extinction { level: level0, k: 0 },
            _ => ChildLevel::Extinction { level: &levels[k - 1], k: k as u32 },
        };
        let f = next_level_f64(below, size);
        let cell = (2u64 << k) as f64;
        for (i, (p, e)) in levels[k].iter().zip(&f).enumerate() {
            for axis in 0..3 {
                assert!(
                    within(p[axis], e[axis], cell),
                    "{name}: level {} voxel {i} axis {axis}: GPU {} vs f64 {}",
                    k + 1,
                    p[axis],
                    e[axis]
                );
                worst = worst.max((p[axis] as f64 - e[axis]).abs() / e[axis].abs().max(1e-30));
            }
        }
        size /= 2;
    }
    let level0: Vec<[f64; 3]> = match base {
        Base::Occupancy(occupancy, depth) => {
            occupancy.iter().map(|&o| [(o != 0) as u8 as f64 * depth as f64; 3]).collect()
        }
        Base::Stored(level0) => level0.iter().map(|t| t.map(|v| v as f64)).collect(),
    };
    let exact = directional_f64(&level0, r);
    // The chain against the exact construction from the occupancy: each of
    // the k + 1 steps to level k + 1 may add what `within` allows one step
    // (in depth across the cell: 2^−10 of it, 4e-5, 6e-8 per voxel), and a
    // step carries its children's relative error unchanged (the parent's
    // depth is a weighted mean of sums of two children's), so the drift is
    // at most k + 1 times one step's. Measured: 7.7e-4 relative per step.
    let mut drift = 0.0f64;
    for (k, (g, e)) in levels.iter().zip(&exact).enumerate() {
        let cell = (2u64 << k) as f64;
        let steps = (k + 1) as f64;
        for (i, (p, e)) in g.iter().zip(e).enumerate() {
            for axis in 0..3 {
                // The same f64 sums in another order: a few hundred roundings
                // of 2^−53 at most, 1e-13; 1e-12 of the value.
                assert!((e[2 * axis] - e[2 * axis + 1]).abs() <= 1e-12 * e[2 * axis].abs(), "{name}: ± faces differ");
                let (got, want) = (p[axis] as f64 * cell, e[2 * axis]);
                let bound = steps * (want * 0.5f64.powi(10) + 4e-5 + 6e-8 * cell);
                assert!(
                    (got - want).abs() <= bound,
                    "{name}: level {} voxel {i} axis {axis}: chain {got} vs exact {want} (bound {bound:.2e})",
                    k + 1
                );
                drift = drift.max((got - want).abs());
            }
        }
    }
    println!("{name}: each step within {worst:.2e} (relative) of f64, chain drift {drift:.2e} in depth");
    (worst, drift)
}
