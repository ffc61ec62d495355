//! Oracles that split the renderer's error by stage. At each pixel, beside
//! the ground truth, rays measure the visibilities each stage of the method
//! would use if everything before it were exact:
//!
//! - `sector_lit`: V_i = ∫_Ωi V L cos / ∫_Ωi L cos over the residual map
//!   (lights cut out) — with these, Σ V_i E_i is exact up to how the maps
//!   and the light caps represent the environment (the lighting stage);
//! - `sector_cos`: V_i = ∫_Ωi V cos / ∫_Ωi cos, the visibility the method
//!   means (independent of the light): the multi-irradiance approximation;
//! - `cones_tri`: per cone, the visible share of its directions above the
//!   horizon, against the triangles, grouped into sectors by the cone
//!   weights like the tracer's cones: the cone model;
//! - `cones_vox`: the same rays against the level-0 voxel grid from the
//!   tracer's lifted start point: voxelization;
//! - lights: ∫_cap V cos / ∫_cap cos against triangles and against voxels.
//!
//! Sectors are the Voronoi cells of the cone axes in the tangent frame, the
//! rule the prefilter and the tracer share.

use super::sampling::Pcg32;
use super::voxel_rays::VoxelRays;
use super::{EnvSampler, Estimate, Reference, Strategy, Surface, Welford};
use crate::env::lights::Light;
use crate::hemisphere::cones::nearest_cone;
use crate::hemisphere::frame::{tangent_frame, Frame};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::occlusion::twin::cone_origin;
use crate::occlusion::TraceParams;
use glam::DVec3;
use std::f64::consts::TAU;

pub struct Oracles<'a> {
    /// Triangles and the full environment: the truth.
    pub reference: Reference<'a>,
    /// The map the sectors are prefiltered from (lights cut out).
    pub residual: &'a EnvSampler,
    pub cones: &'a ConeSet,
    pub layout: &'a SectorLayout,
    pub lights: &'a [Light],
    /// Level 0 and the tracer's parameters (its start lift), if measured.
    pub voxels: Option<(&'a VoxelRays, TraceParams)>,
    /// Rays per cone and per light.
    pub cone_rays: u32,
    /// Draw each cone's rays over its Voronoi cell, cosine-weighted,
    /// instead of its circular aperture: the cones then tile the
    /// hemisphere, and with N = K the cone oracle's sectors must agree with
    /// `sector_cos` (a check of the sector bookkeeping, not a model).
    pub cells: bool,
}

#[derive(Clone, Debug, Default)]
pub struct PixelOracle {
    pub truth: Estimate,
    pub sector_lit: Vec<f64>,
    pub sector_cos: Vec<f64>,
    pub cones_tri: Vec<f64>,
    pub cones_vox: Vec<f64>,
    pub lights_tri: Vec<f64>,
    pub lights_vox: Vec<f64>,
}

/// Uniform direction in the cone of half-angle `alpha` about unit `axis`.
fn in_cone(axis: DVec3, alpha: f64, u: [f64; 2]) -> DVec3 {
    let cos_t = 1.0 - u[0] * (1.0 - alpha.cos());
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = TAU * u[1];
    tangent_frame(axis).to_world(DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)).normalize()
}

impl Oracles<'_> {
    /// The truth from `spp` samples and every oracle at surface `s`.
    pub fn pixel(&self, s: &Surface, spp: u32, rng: &mut Pcg32) -> (PixelOracle, u64) {
        let frame = tangent_frame(s.normal);
        let mut traced = 0u64;
        let (truth, sector_lit, sector_cos) = self.truth_and_sectors(s, &frame, spp, rng, &mut traced);
        let origin_vox = self.voxels.map(|(v, params)| cone_origin(&v.grid, &params, s.position, s.normal));
        let (mut cones_tri, mut cones_vox) = (Vec::new(), Vec::new());
        for (j, (axis, &alpha)) in self.cones.axes.iter().zip(&self.cones.half_angles).enumerate() {
            let (t, v) = if self.cells {
                self.cell_visibility(s, j, rng, &mut traced)
            } else {
                let axis = frame.to_world(*axis).normalize();
                self.cap_visibility(s, origin_vox, (axis, alpha), false, rng, &mut traced)
            };
            cones_tri.push(t);
            cones_vox.push(v);
        }
        let (mut lights_tri, mut lights_vox) = (Vec::new(), Vec::new());
        for l in self.lights {
            let cap = (DVec3::from(l.direction).normalize(), l.half_angle());
            let (t, v) = self.cap_visibility(s, origin_vox, cap, true, rng, &mut traced);
            lights_tri.push(t);
            lights_vox.push(v);
        }
        if self.voxels.is_none() {
            cones_vox.clear();
            lights_vox.clear();
        }
        let oracle = PixelOracle { truth, sector_lit, sector_cos, cones_tri, cones_vox, lights_tri, lights_vox };
        (oracle, traced)
    }

    /// The truth from `spp` reference samples, and from the same rays the
    /// light-weighted (`sector_lit`) and cosine-weighted (`sector_cos`)
    /// visibility of each sector.
    fn truth_and_sectors(
        &self,
        s: &Surface,
        frame: &Frame,
        spp: u32,
        rng: &mut Pcg32,
        traced: &mut u64,
    ) -> (Estimate, Vec<f64>, Vec<f64>) {
        let sectors = self.layout.sectors;
        let sector_of =
            |dir: DVec3| self.layout.sector_of_cone[nearest_cone(&self.cones.axes, frame.to_local(dir))] as usize;
        let mut truth = Welford::default();
        // Light-weighted (residual) and cosine-weighted sector sums.
        let (mut lit_num, mut lit_den) = (vec![0.0; sectors], vec![0.0; sectors]);
        let (mut cos_vis, mut cos_all) = (vec![0u32; sectors], vec![0u32; sectors]);
        for _ in 0..spp {
            let mut f = DVec3::ZERO;
            self.reference.sample(s, rng, |d| {
                *traced += 1;
                let i = sector_of(d.dir);
                let lit = super::luminance(self.residual.radiance(d.dir)) * d.weight;
                lit_den[i] += lit;
                if d.visible {
                    f += d.unoccluded;
                    lit_num[i] += lit;
                }
                if d.strategy == Strategy::Cosine {
                    cos_all[i] += 1;
                    cos_vis[i] += d.visible as u32;
                }
            });
            truth.push(f);
        }
        let overall = cos_vis.iter().sum::<u32>() as f64 / cos_all.iter().sum::<u32>().max(1) as f64;
        // Ratio estimators: exactly 1 where everything is visible. A sector
        // no sample reached takes the overall share (rare: (1 − 1/N)^spp).
        let sector_cos: Vec<f64> =
            cos_vis.iter().zip(&cos_all).map(|(&v, &a)| if a > 0 { v as f64 / a as f64 } else { overall }).collect();
        let sector_lit = lit_num
            .iter()
            .zip(&lit_den)
            .zip(&sector_cos)
            .map(|((&num, &den), &fallback)| if den > 0.0 { num / den } else { fallback })
            .collect();
        (truth.estimate(), sector_lit, sector_cos)
    }

    /// The visible share of `cone_rays` uniform directions in the cap
    /// `(axis, alpha)` above the horizon, against the triangles and against
    /// the voxels from `origin_vox` (0 where unmeasured); `weighted` weighs
    /// each direction by its cosine (the lights).
    fn cap_visibility(
        &self,
        s: &Surface,
        origin_vox: Option<DVec3>,
        (axis, alpha): (DVec3, f64),
        weighted: bool,
        rng: &mut Pcg32,
        traced: &mut u64,
    ) -> (f64, f64) {
        let n = s.normal;
        let (mut tri, mut vox, mut total) = (0.0, 0.0, 0.0);
        for _ in 0..self.cone_rays {
            let d = in_cone(axis, alpha, rng.uniforms::<2>());
            let cos = n.dot(d);
            if cos <= 0.0 {
                continue;
            }
            let w = if weighted { cos } else { 1.0 };
            total += w;
            *traced += 1;
            if self.reference.rays.sees_sky(s.position, n, d) {
                tri += w;
            }
            if let (Some((v, _)), Some(o)) = (self.voxels, origin_vox) {
                if !v.occluded(o, d) {
                    vox += w;
                }
            }
        }
        match total > 0.0 {
            true => (tri / total, vox / total),
            false => (0.0, 0.0),
        }
    }
}

impl Oracles<'_> {
    /// Cosine-weighted visibility over cone `j`'s cell against the
    /// triangles (rejection sampling of the cosine lobe); no voxel value.
    fn cell_visibility(&self, s: &Surface, j: usize, rng: &mut Pcg32, traced: &mut u64) -> (f64, f64) {
        let frame = tangent_frame(s.normal);
        let (mut hits, mut visible) = (0u32, 0u32);
        while hits < self.cone_rays {
            let d = super::sampling::cosine_direction(s.normal, rng.uniforms::<2>());
            if nearest_cone(&self.cones.axes, frame.to_local(d)) != j {
                continue;
            }
            hits += 1;
            *traced += 1;
            visible += self.reference.rays.sees_sky(s.position, s.normal, d) as u32;
        }
        (visible as f64 / hits.max(1) as f64, 0.0)
    }
}

/// E/π of the multi resolve, Σ V_i E_i + Σ V_l E_l, divided by π.
pub fn resolve(maps: &[DVec3], sector_v: &[f64], lights: &[DVec3], light_v: &[f64]) -> DVec3 {
    let e: DVec3 = maps.iter().zip(sector_v).map(|(e, v)| *e * *v).sum::<DVec3>()
        + lights.iter().zip(light_v).map(|(e, v)| *e * *v).sum::<DVec3>();
    e / std::f64::consts::PI
}
