//! f64 reference of the multi-irradiance maps by direct integration over
//! the environment texels (the sum the GPU prefilter must reproduce):
//! E_i(n) = Σ_{texels l in sector i of n's frame} L(l) max(n·l, 0) dω.

use super::{nearest_cone, tangent_frame, ConeSet, SectorLayout};
use crate::env::{row_solid_angle, texel_direction, EnvMap};
use glam::{DMat3, DVec3};

/// Per sector, E_i(n); Σ_i E_i(n) = E(n).
pub fn sector_irradiance(env: &EnvMap, cones: &ConeSet, layout: &SectorLayout, n: DVec3) -> Vec<DVec3> {
    sector_irradiance_turned(env, cones, layout, n, DMat3::IDENTITY)
}

/// [`sector_irradiance`] of the map turned into the world by
/// `world_from_map`: each texel's direction is turned into the world and
/// sorted into the sectors of the world's frame at n (the GPU turns the
/// frame into the map instead).
pub fn sector_irradiance_turned(
    env: &EnvMap,
    cones: &ConeSet,
    layout: &SectorLayout,
    n: DVec3,
    world_from_map: DMat3,
) -> Vec<DVec3> {
    let frame = tangent_frame(n);
    let mut sums = vec![DVec3::ZERO; layout.sectors];
    for y in 0..env.height {
        let d_omega = row_solid_angle(env.width, env.height, y);
        for x in 0..env.width {
            let l = world_from_map * texel_direction(env.width, env.height, x, y);
            let c = n.dot(l);
            if c > 0.0 {
                let t = env.texel(x, y);
                let s = layout.sector_of_cone[nearest_cone(&cones.axes, frame.to_local(l))] as usize;
                sums[s] += DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64) * (c * d_omega);
            }
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sectors_sum_to_the_classic_integral_and_split_a_furnace_evenly() {
        let env = EnvMap::constant(256, 128, [1.0; 3]);
        let cones = ConeSet::new(15).unwrap();
        for n_sectors in [1, 3, 5, 15] {
            let layout = SectorLayout::new(&cones, n_sectors).unwrap();
            for n in [DVec3::Y, DVec3::new(0.3, -0.9, 0.2).normalize(), -DVec3::Y, DVec3::X] {
                let parts = sector_irradiance(&env, &cones, &layout, n);
                let total: DVec3 = parts.iter().sum();
                let classic = crate::env::irradiance_reference(&env, n);
                assert!((total - classic).length() < 1e-9 * classic.length());
                // Under a uniform sky each sector receives its cosine weight.
                for (s, e) in parts.iter().enumerate() {
                    let w: f64 =
                        (0..15).filter(|j| layout.sector_of_cone[*j] == s as u32).map(|j| cones.weights[j]).sum();
                    // Texel centres decide membership: the boundary error shrinks with the map.
                    assert!((e.x - w).abs() < 3e-2 * w.max(0.05), "N={n_sectors} sector {s}: {} vs {w}", e.x);
                }
            }
        }
    }
}
