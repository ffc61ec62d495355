//! Area-light extraction (the paper's fix for high-frequency maps, after
//! Annen et al. 2008): when a small solid angle holds a large share of the
//! energy, the bright regions are cut out as cap lights, their texels filled
//! with the surrounding level, and the lights are added back at run time
//! with their own visibility.
//!
//! Thresholds (luminance = mean of RGB, energy = luminance · dω):
//! - the map *calls for* extraction when its brightest `CONCENTRATED_SOLID_ANGLE`
//!   (0.5 %) of the sphere holds at least `CONCENTRATED_SHARE` (25 %) of the
//!   energy. Measured on the committed maps: sky 57 %, esplanade 58 %,
//!   studio 79 %; city 3 %, venice 3 %, apartment 8 %;
//! - bright texels have luminance ≥ max(`BRIGHT_OVER_MEAN` × mean radiance,
//!   `BRIGHT_OVER_MAX` × the peak); bright regions (8-connected, wrapping
//!   in longitude) become lights, the `MAX_LIGHTS` largest by energy, each kept
//!   only if it holds ≥ `MIN_LIGHT_SHARE` (1 %) of the energy. 1 %, not more:
//!   esplanade's two suns hold 45 % and three sunlit patches 20–35° away
//!   another 5 % at 300–550× the mean radiance; left in the residual, their
//!   shadows would be averaged over a whole sector. Each light costs one
//!   cone per trace pixel, so fainter patches stay in the residual.

use super::{row_solid_angle, texel_direction, EnvMap};
use glam::DVec3;
use std::f64::consts::{PI, TAU};

pub const CONCENTRATED_SOLID_ANGLE: f64 = 0.005;
pub const CONCENTRATED_SHARE: f64 = 0.25;
pub const BRIGHT_OVER_MEAN: f64 = 50.0;
pub const BRIGHT_OVER_MAX: f64 = 0.002;
pub const MAX_LIGHTS: usize = crate::shader_constants::MAX_LIGHTS as usize;
pub const MIN_LIGHT_SHARE: f64 = 0.01;
pub const FILL_RING: usize = 3;
pub const MAX_CAP_SOLID_ANGLE: f64 = 2.5e-3;

/// A uniform spherical-cap light.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "cli", derive(serde::Serialize))]
pub struct Light {
    /// Unit direction towards the light's centre (energy-weighted).
    pub direction: [f64; 3],
    /// The cap's solid angle, sr.
    pub solid_angle: f64,
    /// Mean radiance over the cap, RGB, with the fill level removed.
    pub radiance: [f64; 3],
    /// Share of the map's (luminance) energy the light carries.
    pub energy_share: f64,
}

impl Light {
    /// The cap's half-angle, radians.
    pub fn half_angle(&self) -> f64 {
        (1.0 - self.solid_angle / TAU).clamp(-1.0, 1.0).acos()
    }

    /// Unoccluded irradiance at normal n (exact for a cap, horizon-clipped).
    pub fn irradiance(&self, n: DVec3) -> DVec3 {
        let cos_theta = n.normalize_or_zero().dot(DVec3::from(self.direction));
        DVec3::from(self.radiance) * cap_irradiance(cos_theta, self.half_angle())
    }
}

/// ∫_cap max(n·l, 0) dl for a cap of half-angle α whose axis makes angle θ
/// with n. Above the horizon it is π sin²α cos θ; when the horizon cuts the
/// cap, the visible part is integrated in closed form (Snyder's sphere-light
/// result): with x = cot α and y = −x cot θ,
/// I = sin²α (cos θ acos y − x sin θ √(1−y²)) + atan(sin θ √(1−y²) / x).
pub fn cap_irradiance(cos_theta: f64, alpha: f64) -> f64 {
    let cos_theta = cos_theta.clamp(-1.0, 1.0);
    // Extracted lights are small; the closed form holds for α < π/2.
    let alpha = alpha.clamp(0.0, PI / 2.0 - 1e-9);
    let sin2 = alpha.sin().powi(2);
    let theta = cos_theta.acos();
    if theta <= PI / 2.0 - alpha {
        return PI * sin2 * cos_theta;
    }
    if theta >= PI / 2.0 + alpha {
        return 0.0;
    }
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let x = (1.0 / sin2 - 1.0).max(0.0).sqrt();
    let y = (-x * cos_theta / sin_theta.max(1e-300)).clamp(-1.0, 1.0);
    let s = sin_theta * (1.0 - y * y).max(0.0).sqrt();
    let value = sin2 * (cos_theta * y.acos() - x * s) + (s / x).atan();
    value.max(0.0)
}

/// What the analysis found: the lights (maybe none), the map with their
/// texels filled, and why.
#[derive(Clone, Debug)]
pub struct Extraction {
    pub lights: Vec<Light>,
    pub residual: EnvMap,
    pub reason: String,
    /// Energy share of the brightest `CONCENTRATED_SOLID_ANGLE` of the sphere.
    pub concentrated_share: f64,
    /// Per texel (row-major): 0, or 1 + the index of the light whose texels
    /// it was and whose fill replaced it (the `light_extract` pass's input).
    pub labels: Vec<u8>,
    /// Per light: the level its texels were filled with (RGB radiance).
    pub fills: Vec<[f32; 3]>,
}

fn luminance(t: [f32; 4]) -> f64 {
    (t[0] as f64 + t[1] as f64 + t[2] as f64) / 3.0
}

/// `extract_up_to` with the most lights the shaders take.
pub fn extract(env: &EnvMap) -> Extraction {
    extract_up_to(env, MAX_LIGHTS)
}

/// The analysis, keeping at most `max_lights` (≤ `MAX_LIGHTS`) lights: each
/// costs one cone per trace pixel, so this is what a cost/accuracy sweep
/// varies. 0 turns extraction off.
pub fn extract_up_to(env: &EnvMap, max_lights: usize) -> Extraction {
    let max_lights = max_lights.min(MAX_LIGHTS);
    let (w, h) = (env.width, env.height);
    let dw: Vec<f64> = (0..h).map(|y| row_solid_angle(w, h, y)).collect();
    let lum: Vec<f64> = env.texels.iter().map(|t| luminance(*t)).collect();
    let energy: f64 =
        (0..h as usize).map(|y| (0..w as usize).map(|x| lum[y * w as usize + x]).sum::<f64>() * dw[y]).sum();
    // NaN counts as no energy.
    if energy.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return no_lights(env, "the environment has no energy".into(), 0.0);
    }
    if max_lights == 0 {
        return no_lights(env, "light extraction is off (at most 0 lights)".into(), 0.0);
    }
    let (share, peak) = concentrated_share(&lum, &dw, w, energy);
    if share < CONCENTRATED_SHARE {
        return no_lights(
            env,
            format!(
                "no concentrated source: the brightest {:.1}% of the sphere holds {:.1}% of the energy (< {:.0}%)",
                100.0 * CONCENTRATED_SOLID_ANGLE,
                100.0 * share,
                100.0 * CONCENTRATED_SHARE
            ),
            share,
        );
    }
    let mean = energy / (4.0 * PI);
    let threshold = (BRIGHT_OVER_MEAN * mean).max(BRIGHT_OVER_MAX * peak);
    // Each 8-connected bright region is one light: separate softboxes stay
    // separate, so each is compact enough for a cap to model it.
    let bright: Vec<bool> = lum.iter().map(|l| *l >= threshold).collect();
    let mut regions: Vec<Vec<usize>> =
        components(&bright, w, h).into_iter().flat_map(|r| split_wide(r, &lum, &dw, w, h)).collect();
    let region_energy = |r: &[usize]| r.iter().map(|&i| lum[i] * dw[i / w as usize]).sum::<f64>();
    regions.sort_by(|a, b| region_energy(b).total_cmp(&region_energy(a)));
    let mut residual = env.clone();
    let mut lights = Vec::new();
    let mut labels = vec![0u8; lum.len()];
    let mut fills = Vec::new();
    for region in regions.into_iter().take(max_lights) {
        if region_energy(&region) < MIN_LIGHT_SHARE * energy {
            break;
        }
        let fill = ring_mean(&region, &bright, env);
        fills.push(fill.as_vec3().to_array());
        lights.push(region_light(env, &dw, &region, fill, energy));
        for &i in &region {
            residual.texels[i] = [fill.x as f32, fill.y as f32, fill.z as f32, 1.0];
            labels[i] = fills.len() as u8;
        }
    }
    let held: f64 = lights.iter().map(|l| l.energy_share).sum();
    let reason = format!(
        "the brightest {:.1}% of the sphere holds {:.1}% of the energy (≥ {:.0}%): {} light(s) with {:.1}% of it",
        100.0 * CONCENTRATED_SOLID_ANGLE,
        100.0 * share,
        100.0 * CONCENTRATED_SHARE,
        lights.len(),
        100.0 * held
    );
    residual.name = format!("{} (lights removed)", env.name);
    Extraction { lights, residual, reason, concentrated_share: share, labels, fills }
}

/// An `Extraction` without lights: the map unchanged, and why.
fn no_lights(env: &EnvMap, reason: String, share: f64) -> Extraction {
    Extraction {
        lights: vec![],
        residual: env.clone(),
        reason,
        concentrated_share: share,
        labels: vec![0; env.texels.len()],
        fills: vec![],
    }
}

/// The share of `energy` in the brightest `CONCENTRATED_SOLID_ANGLE` of the
/// sphere (brightest texels first), and the peak luminance.
fn concentrated_share(lum: &[f64], dw: &[f64], w: u32, energy: f64) -> (f64, f64) {
    let mut order: Vec<usize> = (0..lum.len()).collect();
    order.sort_by(|a, b| lum[*b].total_cmp(&lum[*a]));
    let (mut omega, mut top) = (0.0, 0.0);
    for &i in &order {
        let d = dw[i / w as usize];
        if omega + d > CONCENTRATED_SOLID_ANGLE * 4.0 * PI {
            break;
        }
        omega += d;
        top += lum[i] * d;
    }
    (top / energy, lum[order[0]])
}

/// The cap light of `region`: what its texels hold above `fill`, centred
/// on the energy-weighted mean direction.
fn region_light(env: &EnvMap, dw: &[f64], region: &[usize], fill: DVec3, energy: f64) -> Light {
    let (w, h) = (env.width, env.height);
    let (mut rgb, mut axis, mut omega) = (DVec3::ZERO, DVec3::ZERO, 0.0);
    for &i in region {
        let (x, y) = ((i % w as usize) as u32, (i / w as usize) as u32);
        let t = env.texels[i];
        let excess = (DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64) - fill).max(DVec3::ZERO);
        let d = dw[y as usize];
        rgb += excess * d;
        axis += texel_direction(w, h, x, y) * (excess.element_sum() / 3.0 * d);
        omega += d;
    }
    let direction = axis.normalize_or(DVec3::Y);
    Light {
        direction: direction.to_array(),
        solid_angle: omega,
        radiance: (rgb / omega).to_array(),
        energy_share: rgb.element_sum() / 3.0 / energy,
    }
}

/// Splits a region wider than `MAX_CAP_SOLID_ANGLE` into compact parts
/// (k-means on texel directions, energy-weighted, k = ⌈Ω / max⌉ ≤ 4): a cap
/// models a round source well and a long softbox badly.
fn split_wide(region: Vec<usize>, lum: &[f64], dw: &[f64], w: u32, h: u32) -> Vec<Vec<usize>> {
    let omega: f64 = region.iter().map(|&i| dw[i / w as usize]).sum();
    let k = ((omega / MAX_CAP_SOLID_ANGLE).ceil() as usize).clamp(1, MAX_LIGHTS);
    if k == 1 {
        return vec![region];
    }
    let dirs: Vec<DVec3> =
        region.iter().map(|&i| texel_direction(w, h, (i % w as usize) as u32, (i / w as usize) as u32)).collect();
    // Seeds spread along the region's longest extent: farthest-point picks.
    let mut centres = vec![dirs[0]];
    while centres.len() < k {
        let far = dirs.iter().max_by(|a, b| {
            let da = centres.iter().map(|c| c.dot(**a)).fold(f64::NEG_INFINITY, f64::max);
            let db = centres.iter().map(|c| c.dot(**b)).fold(f64::NEG_INFINITY, f64::max);
            db.total_cmp(&da)
        });
        centres.push(*far.expect("region is not empty"));
    }
    let mut label = vec![0usize; dirs.len()];
    for _ in 0..20 {
        for (j, d) in dirs.iter().enumerate() {
            label[j] = (0..k).max_by(|a, b| centres[*a].dot(*d).total_cmp(&centres[*b].dot(*d))).unwrap_or(0);
        }
        for (c, centre) in centres.iter_mut().enumerate() {
            let sum: DVec3 = dirs
                .iter()
                .zip(&label)
                .zip(&region)
                .filter(|((_, l), _)| **l == c)
                .map(|((d, _), &i)| *d * lum[i] * dw[i / w as usize])
                .sum();
            *centre = sum.normalize_or(*centre);
        }
    }
    (0..k)
        .map(|c| region.iter().zip(&label).filter(|(_, l)| **l == c).map(|(i, _)| *i).collect::<Vec<_>>())
        .filter(|p| !p.is_empty())
        .collect()
}

/// `mask` grown by one texel in every direction (8-neighbourhood).
fn dilate(mask: &[bool], w: u32, h: u32) -> Vec<bool> {
    let (wi, hi) = (w as i64, h as i64);
    (0..mask.len())
        .map(|i| {
            let (x, y) = (i as i64 % wi, i as i64 / wi);
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = ((x + dx).rem_euclid(wi), y + dy);
                    ny >= 0 && ny < hi && mask[(ny * wi + nx) as usize]
                })
            })
        })
        .collect()
}

/// 8-connected regions of `mask`, wrapping in x (longitude).
fn components(mask: &[bool], w: u32, h: u32) -> Vec<Vec<usize>> {
    let (w, h) = (w as i64, h as i64);
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let mut region = Vec::new();
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            region.push(i);
            let (x, y) = (i as i64 % w, i as i64 / w);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = ((x + dx).rem_euclid(w), y + dy);
                    if ny < 0 || ny >= h {
                        continue;
                    }
                    let j = (ny * w + nx) as usize;
                    if mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        out.push(region);
    }
    out
}

/// The surrounding level of `region`: mean radiance of the texels
/// `FILL_RING` texels out from it (past a sun's immediate glare, which
/// belongs to the light's energy rather than to the sky behind it).
fn ring_mean(region: &[usize], bright: &[bool], env: &EnvMap) -> DVec3 {
    let (w, h) = (env.width, env.height);
    let mut inner = vec![false; env.texels.len()];
    for &i in region {
        inner[i] = true;
    }
    for _ in 1..FILL_RING {
        inner = dilate(&inner, w, h);
    }
    let outer = dilate(&inner, w, h);
    let (mut sum, mut n) = (DVec3::ZERO, 0usize);
    for (i, t) in env.texels.iter().enumerate() {
        // Other lights' texels are not the sky behind this one.
        if outer[i] && !inner[i] && !bright[i] {
            sum += DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            n += 1;
        }
    }
    if n == 0 {
        DVec3::ZERO
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_cap max(n·l, 0) dl by brute force over the cap.
    fn numeric(theta: f64, alpha: f64) -> f64 {
        let n = DVec3::new(theta.sin(), theta.cos(), 0.0);
        let (nz, nphi) = (2000, 2000);
        let mut sum = 0.0;
        let dz = (1.0 - alpha.cos()) / nz as f64;
        for i in 0..nz {
            let z = alpha.cos() + (i as f64 + 0.5) * dz; // cos of angle from the cap axis (+Y)
            let r = (1.0 - z * z).sqrt();
            for j in 0..nphi {
                let phi = (j as f64 + 0.5) * TAU / nphi as f64;
                let l = DVec3::new(r * phi.cos(), z, r * phi.sin());
                sum += n.dot(l).max(0.0) * dz * TAU / nphi as f64;
            }
        }
        sum
    }

    #[test]
    fn cap_formula_matches_integration_across_the_horizon() {
        for alpha in [0.01f64, 0.1, 0.4] {
            for theta_deg in [0.0, 30.0, 80.0, 88.0, 90.0, 92.0, 100.0, 120.0] {
                let theta = f64::to_radians(theta_deg);
                let (f, n) = (cap_irradiance(theta.cos(), alpha), numeric(theta, alpha));
                let scale = PI * alpha.sin().powi(2);
                assert!((f - n).abs() <= 1e-4 * scale + 1e-12, "α={alpha} θ={theta_deg}: formula {f} numeric {n}");
            }
        }
    }
}
