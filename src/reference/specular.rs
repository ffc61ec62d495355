//! The ray-traced truth of specular occlusion (`occlusion::specular`): the
//! GGX lobe's visibility at a surface, from directions drawn at random from
//! the same visible-normal distribution the estimators integrate on their
//! lattice, each traced against the scene's triangles and weighted G2/G1(v):
//! SO = Σ w·visible / Σ w.

use super::sampling::Pcg32;
use super::{SceneRays, Surface};
use crate::hemisphere::frame::tangent_frame;
use crate::occlusion::specular::{lobe_direction, Lobe};
use glam::DVec3;

/// A pixel's specular occlusion and its standard error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LobeTruth {
    pub mean: f64,
    pub stderr: f64,
}

/// SO at `s` seen from `eye` for each of `roughness`, from `spp` directions
/// each; the rays traced. A lobe wholly below the horizon is visible (1),
/// as the estimators take it.
pub fn lobe_truth(
    rays: &SceneRays,
    s: &Surface,
    eye: DVec3,
    roughness: &[f64],
    spp: u32,
    rng: &mut Pcg32,
) -> (Vec<LobeTruth>, u64) {
    let frame = tangent_frame(s.normal);
    let mut traced = 0;
    let truths = roughness
        .iter()
        .map(|&r| {
            let lobe = Lobe { normal: s.normal, view: eye - s.position, roughness: r };
            let mut samples = Vec::with_capacity(spp as usize);
            for _ in 0..spp {
                let d = lobe_direction(&lobe, &frame, rng.uniforms::<2>());
                if d.weight > 0.0 {
                    traced += 1;
                    samples.push((d.weight, rays.sees_sky(s.position, s.normal, d.dir) as u32 as f64));
                }
            }
            let all: f64 = samples.iter().map(|(w, _)| w).sum();
            if all <= 0.0 {
                return LobeTruth { mean: 1.0, stderr: 0.0 };
            }
            let mean = samples.iter().map(|(w, v)| w * v).sum::<f64>() / all;
            // The ratio estimator's linearized spread.
            let spread: f64 = samples.iter().map(|(w, v)| (w * (v - mean)).powi(2)).sum();
            LobeTruth { mean, stderr: spread.sqrt() / all }
        })
        .collect();
    (truths, traced)
}
