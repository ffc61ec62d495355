//! Image error against the reference, on luminance, over the pixels both
//! images cover (alpha > 0). Relative measures divide by the reference's
//! mean luminance there, so dark pixels do not blow them up.

use crate::reference::luminance;
use glam::DVec3;

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ErrorStats {
    /// √mean((a − t)²) / mean(t).
    pub rrmse: f64,
    /// mean|a − t| / mean(t).
    pub rel_mean_abs: f64,
    /// max|a − t| / mean(t).
    pub rel_max_abs: f64,
    /// (mean(a) − mean(t)) / mean(t): overall darkening (< 0) or leaking (> 0).
    pub bias: f64,
    pub pixels: usize,
}

fn lum(p: &[f32; 4]) -> f64 {
    luminance(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
}

pub fn compare(test: &[[f32; 4]], truth: &[[f32; 4]]) -> ErrorStats {
    let (mut sq, mut abs, mut max, mut sum_a, mut sum_t, mut n) = (0.0, 0.0, 0.0f64, 0.0, 0.0, 0usize);
    for (a, t) in test.iter().zip(truth).filter(|(a, t)| a[3] > 0.0 && t[3] > 0.0) {
        let (a, t) = (lum(a), lum(t));
        let d = a - t;
        sq += d * d;
        abs += d.abs();
        max = max.max(d.abs());
        sum_a += a;
        sum_t += t;
        n += 1;
    }
    if n == 0 || sum_t <= 0.0 {
        return ErrorStats { pixels: n, ..Default::default() };
    }
    let mean_t = sum_t / n as f64;
    ErrorStats {
        rrmse: (sq / n as f64).sqrt() / mean_t,
        rel_mean_abs: abs / n as f64 / mean_t,
        rel_max_abs: max / mean_t,
        bias: (sum_a - sum_t) / sum_t,
        pixels: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_no_error_and_a_scaled_one_its_scale() {
        let t: Vec<[f32; 4]> = (0..50).map(|i| [i as f32, i as f32, i as f32, 1.0]).collect();
        let e = compare(&t, &t);
        assert_eq!((e.rrmse, e.bias, e.pixels), (0.0, 0.0, 50));
        let a: Vec<[f32; 4]> = t.iter().map(|p| [p[0] * 1.1, p[1] * 1.1, p[2] * 1.1, 1.0]).collect();
        let e = compare(&a, &t);
        assert!((e.bias - 0.1).abs() < 1e-6 && (e.rel_mean_abs - 0.1).abs() < 1e-6, "{e:?}");
        // Background in either image is left out.
        let mut b = t.clone();
        b[3][3] = 0.0;
        assert_eq!(compare(&b, &t).pixels, 49);
    }
}
