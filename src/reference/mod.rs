//! Ray-traced ground truth of the quantity the renderer approximates: at the
//! G-buffer's surface point and shading normal, E/π of a white Lambertian
//! surface under the (loader-clamped) environment with exact visibility
//! against the scene's triangles — direct light only, as in the method.
//!
//! Each sample draws one direction from the environment (by luminance) and
//! one from the cosine lobe and combines them by multiple importance
//! sampling (power heuristic), so both a 1e4 sun and a dim overcast sky
//! converge. Samples are grouped in pairs of rays; the per-pixel standard
//! error comes from the spread of those pairs.

pub mod env_sampling;
mod image;
pub mod oracle;
pub mod rays;
pub mod sampling;
pub mod specular;
pub mod voxel_rays;

pub use env_sampling::{luminance, EnvSampler};
pub use image::{par_pixels, progress_bar, trace_image, ImageEstimate};
pub use rays::SceneRays;

use glam::DVec3;
use sampling::{cosine_direction, cosine_pdf, power_heuristic, Pcg32};
use std::f64::consts::PI;

/// Where and how a pixel is shaded: the G-buffer's point and unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub position: DVec3,
    pub normal: DVec3,
}

/// How a direction was drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    Env,
    Cosine,
}

/// One direction of one sample, traced.
#[derive(Clone, Copy, Debug)]
pub struct DirSample {
    pub dir: DVec3,
    pub cos: f64,
    pub strategy: Strategy,
    /// w · cos / (pdf · π), w the MIS weight: times the radiance L from
    /// `dir`, the estimate of E/π this direction carries if unoccluded.
    pub weight: f64,
    /// `weight` · L. Summed over both strategies and multiplied by
    /// visibility, an unbiased sample of E/π.
    pub unoccluded: DVec3,
    pub visible: bool,
}

/// Mean and standard error of a pixel (E/π, RGB).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    pub mean: DVec3,
    pub stderr: DVec3,
}

pub struct Reference<'a> {
    pub rays: &'a SceneRays,
    pub env: &'a EnvSampler,
}

impl Reference<'_> {
    /// Draws one MIS sample (two directions) at `s` and hands both to `visit`.
    /// Directions below the surface carry nothing and are not traced.
    pub fn sample(&self, s: &Surface, rng: &mut Pcg32, mut visit: impl FnMut(&DirSample)) {
        let n = s.normal;
        let u_env = rng.uniforms::<4>();
        let u_cos = rng.uniforms::<2>();
        if let Some(e) = self.env.sample(u_env) {
            let cos = n.dot(e.dir);
            if cos > 0.0 && e.pdf > 0.0 {
                let weight = power_heuristic(e.pdf, cosine_pdf(cos)) * cos / (e.pdf * PI);
                let visible = self.rays.sees_sky(s.position, n, e.dir);
                let unoccluded = e.radiance * weight;
                visit(&DirSample { dir: e.dir, cos, strategy: Strategy::Env, weight, unoccluded, visible });
            }
        }
        let dir = cosine_direction(n, u_cos);
        let cos = n.dot(dir);
        if cos > 0.0 {
            // cos / (cos/π) / π = 1.
            let weight = power_heuristic(cosine_pdf(cos), self.env.pdf(dir));
            let visible = self.rays.sees_sky(s.position, n, dir);
            let unoccluded = self.env.radiance(dir) * weight;
            visit(&DirSample { dir, cos, strategy: Strategy::Cosine, weight, unoccluded, visible });
        }
    }

    /// E/π at `s` from `spp` samples, with its standard error.
    pub fn irradiance(&self, s: &Surface, spp: u32, rng: &mut Pcg32) -> (Estimate, u64) {
        let mut acc = Welford::default();
        let mut traced = 0u64;
        for _ in 0..spp {
            let mut f = DVec3::ZERO;
            self.sample(s, rng, |d| {
                traced += 1;
                if d.visible {
                    f += d.unoccluded;
                }
            });
            acc.push(f);
        }
        (acc.estimate(), traced)
    }
}

/// Running mean and variance (Welford), per channel.
#[derive(Clone, Copy, Debug, Default)]
pub struct Welford {
    n: u64,
    mean: DVec3,
    m2: DVec3,
}

impl Welford {
    pub fn push(&mut self, x: DVec3) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    pub fn estimate(&self) -> Estimate {
        let stderr = match self.n {
            0 | 1 => DVec3::ZERO,
            n => (self.m2 / ((n - 1) * n) as f64).max(DVec3::ZERO).sqrt(),
        };
        Estimate { mean: self.mean, stderr }
    }
}
