//! The reference over a whole G-buffer: rows in parallel on every core,
//! a progress bar on stderr, one random stream per pixel.

use super::sampling::Pcg32;
use super::{Estimate, Reference, Surface};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

pub struct ImageEstimate {
    pub width: u32,
    pub height: u32,
    /// E/π per pixel, RGBA with A = 1 on geometry and 0 on background.
    pub mean: Vec<[f32; 4]>,
    /// Standard error of each channel of `mean` (A as in `mean`).
    pub stderr: Vec<[f32; 4]>,
    pub rays: u64,
    pub seconds: f64,
}

impl ImageEstimate {
    /// Image MC error: RMS standard error of the luminance over geometry
    /// pixels, relative to the mean luminance there.
    pub fn relative_error(&self) -> f64 {
        let lum = |p: &[f32; 4]| super::luminance(glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        let (mut sum, mut sq, mut n) = (0.0, 0.0, 0usize);
        for (m, e) in self.mean.iter().zip(&self.stderr).filter(|(m, _)| m[3] > 0.0) {
            sum += lum(m);
            sq += lum(e).powi(2);
            n += 1;
        }
        if n == 0 || sum <= 0.0 {
            return 0.0;
        }
        (sq / n as f64).sqrt() / (sum / n as f64)
    }

    pub fn rays_per_second(&self) -> f64 {
        self.rays as f64 / self.seconds.max(1e-9)
    }
}

/// A progress bar on stderr in the crate's style (hidden when stderr is not a terminal).
pub fn progress_bar(len: u64, template: &str) -> ProgressBar {
    let style = ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(len).with_style(style.progress_chars("=> "))
}

/// Runs `f` at every covered pixel of `surfaces` (row-major, `width` per
/// row; None = background) on all cores, with one random stream per pixel
/// from `seed` and a progress bar labelled `label`. `f` returns its value
/// and the rays it traced. Returns the values, the ray count and the seconds.
pub fn par_pixels<T: Send>(
    surfaces: &[Option<Surface>],
    width: u32,
    seed: u64,
    label: &str,
    f: impl Fn(&Surface, &mut Pcg32) -> (T, u64) + Sync,
) -> (Vec<Option<T>>, u64, f64) {
    let height = surfaces.len() / width.max(1) as usize;
    let bar = progress_bar(height as u64, "{msg} [{bar:30}] {pos}/{len} rows, {elapsed} (eta {eta})")
        .with_message(label.to_string());
    let rays = AtomicU64::new(0);
    let start = Instant::now();
    let rows: Vec<Vec<Option<T>>> = surfaces
        .par_chunks(width as usize)
        .enumerate()
        .map(|(y, row)| {
            let mut traced = 0;
            let out = row
                .iter()
                .enumerate()
                .map(|(x, s)| {
                    s.as_ref().map(|s| {
                        let mut rng = Pcg32::new(seed, y as u64 * width as u64 + x as u64);
                        let (value, n) = f(s, &mut rng);
                        traced += n;
                        value
                    })
                })
                .collect();
            rays.fetch_add(traced, Ordering::Relaxed);
            bar.inc(1);
            out
        })
        .collect();
    bar.finish_and_clear();
    (rows.into_iter().flatten().collect(), rays.into_inner(), start.elapsed().as_secs_f64())
}

/// The reference at every covered pixel of `surfaces`.
pub fn trace_image(
    reference: &Reference,
    surfaces: &[Option<Surface>],
    width: u32,
    spp: u32,
    seed: u64,
    label: &str,
) -> ImageEstimate {
    let (values, rays, seconds) = par_pixels(surfaces, width, seed, label, |s, rng| reference.irradiance(s, spp, rng));
    ImageEstimate::from_estimates(width, &values, rays, seconds)
}

impl ImageEstimate {
    pub fn from_estimates(width: u32, values: &[Option<Estimate>], rays: u64, seconds: f64) -> ImageEstimate {
        let px = |v: glam::DVec3, a: f32| [v.x as f32, v.y as f32, v.z as f32, a];
        let pick = |f: fn(&Estimate) -> glam::DVec3| {
            values.iter().map(|e| e.as_ref().map_or([0.0; 4], |e| px(f(e), 1.0))).collect()
        };
        ImageEstimate {
            width,
            height: (values.len() / width.max(1) as usize) as u32,
            mean: pick(|e| e.mean),
            stderr: pick(|e| e.stderr),
            rays,
            seconds,
        }
    }
}
