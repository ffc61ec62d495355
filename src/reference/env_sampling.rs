//! Importance sampling of a lat-long environment by luminance: a marginal
//! distribution over rows and a conditional one per row, each texel's
//! probability proportional to luminance × solid angle, and a uniform
//! solid-angle sample inside the chosen texel. The map is piecewise
//! constant (nearest texel), the same radiance the f64 references sum.

use crate::env::{direction_to_uv, row_solid_angle, EnvMap};
use glam::DVec3;
use std::f64::consts::{PI, TAU};

pub struct EnvSampler {
    width: u32,
    height: u32,
    radiance: Vec<DVec3>,
    /// Cumulative row weights, `height + 1` entries from 0 to 1.
    row_cdf: Vec<f64>,
    /// Per row, cumulative texel weights, `width + 1` entries from 0 to 1.
    col_cdf: Vec<f64>,
    /// Σ luminance · dω; 0 for a black map (then nothing is sampled).
    total: f64,
}

pub fn luminance(c: DVec3) -> f64 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// One direction drawn from the map.
pub struct EnvSample {
    pub dir: DVec3,
    pub radiance: DVec3,
    /// Density with respect to solid angle.
    pub pdf: f64,
}

impl EnvSampler {
    pub fn new(env: &EnvMap) -> EnvSampler {
        let (w, h) = (env.width, env.height);
        let radiance: Vec<DVec3> =
            env.texels.iter().map(|t| DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64)).collect();
        let mut col_cdf = Vec::with_capacity(((w + 1) * h) as usize);
        let mut row_weight = Vec::with_capacity(h as usize);
        for y in 0..h {
            let start = col_cdf.len();
            let mut acc = 0.0;
            col_cdf.push(0.0);
            for x in 0..w {
                acc += luminance(radiance[(y * w + x) as usize]).max(0.0);
                col_cdf.push(acc);
            }
            normalize(&mut col_cdf[start..]);
            row_weight.push(acc * row_solid_angle(w, h, y));
        }
        let mut row_cdf = Vec::with_capacity(h as usize + 1);
        let mut acc = 0.0;
        row_cdf.push(0.0);
        for rw in &row_weight {
            acc += rw;
            row_cdf.push(acc);
        }
        normalize(&mut row_cdf);
        EnvSampler { width: w, height: h, radiance, row_cdf, col_cdf, total: acc }
    }

    fn texel_of(&self, dir: DVec3) -> (u32, u32) {
        let uv = direction_to_uv(dir);
        let x = ((uv.x * self.width as f64).floor() as i64).rem_euclid(self.width as i64) as u32;
        let y = ((uv.y * self.height as f64).floor().max(0.0) as u32).min(self.height - 1);
        (x, y)
    }

    /// Radiance arriving from direction `dir` (unit).
    pub fn radiance(&self, dir: DVec3) -> DVec3 {
        let (x, y) = self.texel_of(dir);
        self.radiance[(y * self.width + x) as usize]
    }

    /// Solid-angle density of [`EnvSampler::sample`] at `dir`.
    pub fn pdf(&self, dir: DVec3) -> f64 {
        if self.total <= 0.0 {
            return 0.0;
        }
        let (x, y) = self.texel_of(dir);
        luminance(self.radiance[(y * self.width + x) as usize]).max(0.0) / self.total
    }

    /// A direction with density ∝ luminance; None for a black map.
    pub fn sample(&self, u: [f64; 4]) -> Option<EnvSample> {
        if self.total <= 0.0 {
            return None;
        }
        let y = pick(&self.row_cdf, u[0]);
        let w1 = self.width as usize + 1;
        let x = pick(&self.col_cdf[y * w1..(y + 1) * w1], u[1]);
        // Uniform in solid angle inside the texel: φ uniform, cos θ uniform.
        let (h, w) = (self.height as f64, self.width as f64);
        let (c0, c1) = ((y as f64 * PI / h).cos(), ((y as f64 + 1.0) * PI / h).cos());
        let cos_t = c0 + (c1 - c0) * u[2];
        let phi = ((x as f64 + u[3]) / w - 0.5) * TAU;
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let dir = DVec3::new(sin_t * phi.sin(), cos_t, -sin_t * phi.cos());
        let radiance = self.radiance[y * self.width as usize + x];
        Some(EnvSample { dir, radiance, pdf: luminance(radiance) / self.total })
    }
}

fn normalize(cdf: &mut [f64]) {
    let last = *cdf.last().unwrap_or(&0.0);
    if last > 0.0 {
        cdf.iter_mut().for_each(|c| *c /= last);
    }
}

/// Index i with cdf[i] <= u < cdf[i + 1], skipping zero-weight entries.
fn pick(cdf: &[f64], u: f64) -> usize {
    let n = cdf.len() - 1;
    cdf.partition_point(|&c| c <= u).saturating_sub(1).min(n - 1)
}
