//! Specular occlusion: the visibility of a GGX lobe, the share of a glossy
//! reflection's directions that reach the sky,
//!
//!   SO = ∫ V(l) f(l, v) (n·l) dl / ∫ f(l, v) (n·l) dl,
//!
//! f the GGX microfacet BRDF with F = 1 (α = roughness²). Both estimators
//! here integrate the same lobe by the same quadrature and differ only in
//! the visibility V(l) they assume:
//!
//! - **sectors** (this project's): V(l) = the traced visibility of the
//!   sector l falls in (the Voronoi cell of its nearest cone in n's tangent
//!   frame, the rule of the prefilter and the tracer), or of the extracted
//!   light whose cap holds l;
//! - **bent cone** (the baseline, the visibility model of Jimenez et al.
//!   2016's GTSO): V(l) = 1 inside the cone about the bent normal whose
//!   cosine-weighted measure is AO (cos α_v = √(1 − AO)), 0 outside.
//!
//! The quadrature is `LOBE_SAMPLES` directions of the visible-normal
//! distribution (Dupuy & Benyoub 2023's spherical-cap sampling) at a fixed
//! lattice, each weighted G2/G1(v), so a pixel's value is deterministic.
//! The reference (`reference::specular`) draws the same distribution at
//! random and traces each direction against the triangles. This module is
//! the f64 twin of `shaders/specular_occlusion.comp`.

use crate::hemisphere::cones::nearest_cone;
use crate::hemisphere::frame::{tangent_frame, Frame};
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::shader_constants::LOBE_SAMPLES;
use glam::DVec3;
use std::f64::consts::TAU;

/// The view direction nearest `v` that sees the surface at least this
/// grazingly (n·v): at the silhouette a shading normal may face away.
pub const MIN_VIEW_COSINE: f64 = 1e-3;

/// A glossy lobe: the surface's normal, the direction towards the eye and
/// the GGX roughness (perceptual; α = roughness²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    pub normal: DVec3,
    pub view: DVec3,
    pub roughness: f64,
}

/// One quadrature direction: where it goes and its share's weight
/// (0 below the horizon).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeDirection {
    pub dir: DVec3,
    pub weight: f64,
}

/// Smallest roughness the lobe is taken at: below it GGX is a mirror to
/// f64 rounding and its shape ratios lose precision.
pub const MIN_ROUGHNESS: f64 = 0.02;

fn lambda(alpha: f64, cos: f64) -> f64 {
    let cos2 = (cos * cos).max(1e-12);
    let tan2 = (1.0 - cos2).max(0.0) / cos2;
    0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0)
}

/// The direction of the lobe for uniforms `u` in [0, 1)²: a visible normal
/// h of v (in the frame where n is +z), reflected; its weight G2 / G1(v),
/// which is f·cos / pdf for this sampling with F = 1.
pub fn lobe_direction(lobe: &Lobe, frame: &Frame, u: [f64; 2]) -> LobeDirection {
    let alpha = lobe.roughness.clamp(MIN_ROUGHNESS, 1.0).powi(2);
    let v = local_view(frame, lobe.view);
    // Stretch v to the hemisphere configuration, sample its spherical cap.
    let vh = DVec3::new(alpha * v.x, alpha * v.y, v.z).normalize();
    let phi = TAU * u[0];
    let z = (1.0 - u[1]) * (1.0 + vh.z) - vh.z;
    let sin_t = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
    let c = DVec3::new(sin_t * phi.cos(), sin_t * phi.sin(), z) + vh;
    let h = DVec3::new(alpha * c.x, alpha * c.y, c.z.max(0.0)).normalize();
    let l = 2.0 * v.dot(h) * h - v;
    let weight = match l.z > 0.0 {
        true => (1.0 + lambda(alpha, v.z)) / (1.0 + lambda(alpha, v.z) + lambda(alpha, l.z)),
        false => 0.0,
    };
    LobeDirection { dir: frame.to_world(l).normalize(), weight }
}

/// `view` in `frame` (n = +z), moved up to `MIN_VIEW_COSINE` if it grazes
/// or lies below the surface.
fn local_view(frame: &Frame, view: DVec3) -> DVec3 {
    let mut v = frame.to_local(view.normalize());
    if v.z < MIN_VIEW_COSINE {
        let side = DVec3::new(v.x, v.y, 0.0).normalize_or(DVec3::X);
        v = side * (1.0 - MIN_VIEW_COSINE * MIN_VIEW_COSINE).sqrt() + DVec3::Z * MIN_VIEW_COSINE;
    }
    v
}

/// The fixed lattice the estimators integrate over: sample k at
/// ((k + ½)/M, frac(k·φ⁻¹)), the golden-ratio (Fibonacci) lattice.
pub fn lattice(k: u32) -> [f64; 2] {
    const INV_GOLDEN: f64 = 0.618_033_988_749_894_8;
    [(k as f64 + 0.5) / LOBE_SAMPLES as f64, (k as f64 * INV_GOLDEN).fract()]
}

/// Σ V(l) w / Σ w over the lattice's directions of `lobe`, V given by
/// `visibility`; 1 when no direction lies above the horizon.
pub fn lobe_visibility(lobe: &Lobe, mut visibility: impl FnMut(DVec3) -> f64) -> f64 {
    let frame = tangent_frame(lobe.normal);
    let (mut seen, mut all) = (0.0, 0.0);
    for k in 0..LOBE_SAMPLES {
        let d = lobe_direction(lobe, &frame, lattice(k));
        if d.weight > 0.0 {
            seen += d.weight * visibility(d.dir);
            all += d.weight;
        }
    }
    if all > 0.0 {
        seen / all
    } else {
        1.0
    }
}

/// What the sector estimator reads at a pixel: the traced sector and light
/// visibilities, and the lights' caps (unit direction, cos of the half-angle).
pub struct SectorVisibility<'a> {
    pub cones: &'a ConeSet,
    pub layout: &'a SectorLayout,
    pub sectors: &'a [f64],
    pub lights: &'a [(DVec3, f64, f64)],
}

/// The sector estimator: l's light cap's visibility if a cap holds it (the
/// first), else its sector's.
pub fn sector_specular(lobe: &Lobe, v: &SectorVisibility) -> f64 {
    let frame = tangent_frame(lobe.normal);
    lobe_visibility(lobe, |l| {
        if let Some(&(_, _, vis)) = v.lights.iter().find(|(d, cos_cap, _)| d.dot(l) >= *cos_cap) {
            return vis;
        }
        v.sectors[v.layout.sector_of_cone[nearest_cone(&v.cones.axes, frame.to_local(l))] as usize]
    })
}

/// cos α_v of the visibility cone whose cosine-weighted measure is AO:
/// ∫_cone (n·l) dl / π = sin² α_v.
pub fn visibility_cone_cosine(ao: f64) -> f64 {
    (1.0 - ao.clamp(0.0, 1.0)).sqrt()
}

/// The bent-cone baseline: 1 inside the cone about `bent` of aperture
/// `visibility_cone_cosine(ao)`, 0 outside.
pub fn bent_cone_specular(lobe: &Lobe, ao: f64, bent: DVec3) -> f64 {
    let cos_v = visibility_cone_cosine(ao);
    let bent = bent.normalize_or(lobe.normal);
    lobe_visibility(lobe, |l| if bent.dot(l) > cos_v { 1.0 } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniforms in [0, 1)² from a 64-bit LCG (the lean build has no `reference`).
    fn uniforms(state: &mut u64) -> [f64; 2] {
        let mut next = || {
            *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (*state >> 11) as f64 / (1u64 << 53) as f64
        };
        [next(), next()]
    }

    fn lobe(roughness: f64) -> Lobe {
        Lobe { normal: DVec3::new(0.2, 0.9, -0.3).normalize(), view: DVec3::new(-0.5, 0.6, 0.4).normalize(), roughness }
    }

    /// The weights are f·cos/pdf: their mean over random samples is the
    /// directional albedo ∫ f cos of GGX with F = 1, which a brute-force
    /// quadrature of the BRDF over the hemisphere gives independently.
    #[test]
    fn the_weights_average_to_the_lobe_s_albedo() {
        for roughness in [0.3, 0.6, 1.0] {
            let l = lobe(roughness);
            let frame = tangent_frame(l.normal);
            let mut state = 7;
            let n = 200_000;
            let mean = (0..n).map(|_| lobe_direction(&l, &frame, uniforms(&mut state)).weight).sum::<f64>() / n as f64;
            let alpha = roughness * roughness;
            let v = local_view(&frame, l.view);
            // ∫ D G2 / (4 n·v) over l, midpoint rule in (cos θ, φ).
            let (steps_t, steps_p) = (800, 800);
            let mut albedo = 0.0;
            for i in 0..steps_t {
                let cos_l = (i as f64 + 0.5) / steps_t as f64;
                let sin_l = (1.0 - cos_l * cos_l).sqrt();
                for j in 0..steps_p {
                    let phi = TAU * (j as f64 + 0.5) / steps_p as f64;
                    let lv = DVec3::new(sin_l * phi.cos(), sin_l * phi.sin(), cos_l);
                    let h = (lv + v).normalize();
                    let d = alpha * alpha / (std::f64::consts::PI * (h.z * h.z * (alpha * alpha - 1.0) + 1.0).powi(2));
                    let g2 = 1.0 / (1.0 + lambda(alpha, v.z) + lambda(alpha, cos_l));
                    albedo += d * g2 / (4.0 * v.z) / steps_t as f64 * TAU / steps_p as f64;
                }
            }
            println!("roughness {roughness}: mean weight {mean:.4}, albedo {albedo:.4}");
            assert!((mean - albedo).abs() < 0.01 * albedo, "roughness {roughness}: {mean} vs {albedo}");
        }
    }

    #[test]
    fn a_sharp_lobe_follows_the_mirror_direction() {
        let l = lobe(MIN_ROUGHNESS);
        let frame = tangent_frame(l.normal);
        let mirror = 2.0 * l.normal.dot(l.view) * l.normal - l.view;
        for k in 0..LOBE_SAMPLES {
            let d = lobe_direction(&l, &frame, lattice(k));
            assert!(
                d.dir.angle_between(mirror) < 0.01,
                "sample {k}: {} rad off the mirror",
                d.dir.angle_between(mirror)
            );
        }
    }

    #[test]
    fn full_and_no_visibility_and_the_cone_limits() {
        let cones = ConeSet::new(15).unwrap();
        let layout = SectorLayout::new(&cones, 5).unwrap();
        for roughness in [0.1, 0.5, 1.0] {
            let l = lobe(roughness);
            let ones = [1.0; 5];
            let open = SectorVisibility { cones: &cones, layout: &layout, sectors: &ones, lights: &[] };
            assert!((sector_specular(&l, &open) - 1.0).abs() < 1e-12);
            let zeros = [0.0; 5];
            let closed = SectorVisibility { sectors: &zeros, ..open };
            assert_eq!(sector_specular(&l, &closed), 0.0);
            // A light cap over the whole sphere decides every direction.
            let everywhere = [(DVec3::Y, -1.0, 0.25)];
            let lit = SectorVisibility { lights: &everywhere, ..open };
            assert!((sector_specular(&l, &lit) - 0.25).abs() < 1e-12);
            // AO = 1: the cone is the hemisphere about the normal.
            assert!((bent_cone_specular(&l, 1.0, l.normal) - 1.0).abs() < 1e-12);
            assert_eq!(bent_cone_specular(&l, 0.0, l.normal), 0.0);
        }
        // sin² α_v = AO.
        for ao in [0.1, 0.5, 0.9] {
            let c = visibility_cone_cosine(ao);
            assert!((1.0 - c * c - ao).abs() < 1e-12);
        }
    }

    /// A sector estimate is a weighted mean of the sectors' values: moving
    /// one sector's visibility moves it by that sector's share of the lobe.
    #[test]
    fn the_sector_estimate_is_linear_in_the_sectors() {
        let cones = ConeSet::new(15).unwrap();
        let layout = SectorLayout::new(&cones, 5).unwrap();
        let l = lobe(0.7);
        let base = [0.3, 0.5, 0.7, 0.2, 0.9];
        let v = |s: &[f64]| {
            sector_specular(&l, &SectorVisibility { cones: &cones, layout: &layout, sectors: s, lights: &[] })
        };
        let shares: Vec<f64> = (0..5)
            .map(|i| {
                let mut up = base;
                up[i] += 0.1;
                (v(&up) - v(&base)) / 0.1
            })
            .collect();
        let total: f64 = shares.iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "shares {shares:?}");
        assert!(shares.iter().all(|s| *s >= -1e-12));
    }
}
