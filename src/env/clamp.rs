//! Sanitizing radiance on the way in. Real HDRIs carry negative lobes from
//! resampling and the odd NaN/Inf; everything downstream assumes finite,
//! non-negative radiance, so we clamp once and report what it cost.

use super::row_solid_angle;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ClampReport {
    /// Texels with at least one finite negative channel.
    pub negative: usize,
    /// Texels with at least one NaN or infinite channel.
    pub non_finite: usize,
    /// Σ dω · mean over RGB of |negative channel values|: the size of the
    /// negative lobes set to 0. Non-finite channels have no meaningful
    /// magnitude and contribute 0.
    pub negative_lobes: f64,
    /// Σ dω · mean over RGB of the finite positive channel values (all kept).
    pub positive_energy: f64,
}

impl ClampReport {
    /// The negative lobes' size relative to the positive radiance (both
    /// solid-angle weighted); `None` for a map with no positive radiance,
    /// which [`ClampReport::check_lit`] refuses.
    pub fn negative_share(&self) -> Option<f64> {
        (self.positive_energy > 0.0).then(|| self.negative_lobes / self.positive_energy)
    }

    pub fn is_clean(&self) -> bool {
        self.negative == 0 && self.non_finite == 0
    }

    /// A map with no positive radiance lights nothing: every pixel would be
    /// black (or NaN/negative before clamping), so it is refused.
    pub(crate) fn check_lit(&self, name: &str) -> Result<(), super::EnvError> {
        if self.positive_energy > 0.0 {
            return Ok(());
        }
        Err(super::EnvError::Unlit { name: name.to_string(), negative: self.negative, non_finite: self.non_finite })
    }

    /// What clamping changed, or `None` for a clean map.
    pub(crate) fn warning(&self, name: &str) -> Option<String> {
        let mut parts = Vec::new();
        if self.negative > 0 {
            let share = self.negative_share().map(percent).unwrap_or_else(|| "all".to_string());
            parts.push(format!(
                "set the negative channels of {} texel(s) to 0 (the negative lobes are {share} of the positive \
                 radiance, solid-angle weighted)",
                self.negative
            ));
        }
        if self.non_finite > 0 {
            parts.push(format!("set the NaN or infinite channels of {} texel(s) to 0", self.non_finite));
        }
        (!parts.is_empty()).then(|| format!("env {name}: {}", parts.join("; ")))
    }

    pub(crate) fn warn_if_dirty(&self, name: &str) {
        if let Some(w) = self.warning(name) {
            log::warn!("{w}");
        }
    }
}

/// A share as a percentage that does not round a small nonzero one to 0.
fn percent(share: f64) -> String {
    let p = 100.0 * share;
    if p == 0.0 || p >= 0.01 {
        format!("{p:.2} %")
    } else {
        format!("{p:.1e} %")
    }
}

/// Clamps every RGB channel to a finite value >= 0 (a bad channel becomes 0,
/// its siblings are kept) and sets A = 1. `rgb.len()` must be `width*height`.
pub(crate) fn clamp_texels(width: u32, height: u32, rgb: &[[f32; 3]]) -> (Vec<[f32; 4]>, ClampReport) {
    let mut report = ClampReport::default();
    let mut texels = Vec::with_capacity(rgb.len());
    let row_len = width.max(1) as usize;
    for (row_index, row) in rgb.chunks(row_len).enumerate() {
        let d_omega = row_solid_angle(width, height, row_index as u32);
        let (mut removed, mut positive) = (0.0f64, 0.0f64);
        for c in row {
            let mut out = [0.0, 0.0, 0.0, 1.0];
            let (mut any_negative, mut any_non_finite) = (false, false);
            for (o, &v) in out.iter_mut().zip(c) {
                if !v.is_finite() {
                    any_non_finite = true;
                } else if v < 0.0 {
                    any_negative = true;
                    removed -= v as f64;
                } else if v > 0.0 {
                    positive += v as f64;
                    *o = v;
                }
            }
            report.negative += any_negative as usize;
            report.non_finite += any_non_finite as usize;
            texels.push(out);
        }
        report.negative_lobes += d_omega * removed / 3.0;
        report.positive_energy += d_omega * positive / 3.0;
    }
    (texels, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn counts_and_energies_on_a_dirty_map() {
        // 4x2 map: both rows have the same solid angle per texel, π/2.
        let rgb = [
            [1.0, 2.0, 3.0],
            [-3.0, 3.0, 0.0],
            [f32::NAN, 6.0, 0.0],
            [f32::INFINITY, -1.5, 1.5],
            [0.0; 3],
            [-0.0, 0.0, 0.0],
            [f32::NEG_INFINITY, f32::NAN, f32::INFINITY],
            [3.0, 3.0, 3.0],
        ];
        let (texels, r) = clamp_texels(4, 2, &rgb);
        let d_omega = PI / 2.0;
        assert!((row_solid_angle(4, 2, 0) - d_omega).abs() < 1e-12);
        assert_eq!(r.negative, 2, "texels 1 and 3; -0.0 is not negative");
        assert_eq!(r.non_finite, 3, "texels 2, 3 and 6");
        let removed = d_omega * (3.0 + 1.5) / 3.0;
        let positive = d_omega * (6.0 + 3.0 + 6.0 + 1.5 + 9.0) / 3.0;
        assert!((r.negative_lobes - removed).abs() < 1e-12, "{r:?}");
        assert!((r.positive_energy - positive).abs() < 1e-12, "{r:?}");
        assert!((r.negative_share().unwrap() - 4.5 / 25.5).abs() < 1e-12);
        assert!(!r.is_clean());

        assert_eq!(texels[1], [0.0, 3.0, 0.0, 1.0]);
        assert_eq!(texels[2], [0.0, 6.0, 0.0, 1.0]);
        assert_eq!(texels[3], [0.0, 0.0, 1.5, 1.0]);
        assert_eq!(texels[6], [0.0, 0.0, 0.0, 1.0]);
        for t in &texels {
            assert!(t.iter().all(|v| v.is_finite() && *v >= 0.0 && v.is_sign_positive()));
            assert_eq!(t[3], 1.0);
        }
    }

    /// The warning used to say "removed inf%" for an all-negative map and
    /// "removed 0.0000 %" for NaN-only damage; a map with no positive
    /// radiance is now an error, and the warning says what it measures.
    #[test]
    fn unlit_maps_are_refused_and_the_warning_says_what_it_measures() {
        for rgb in [[-1.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 0.0, 0.0], [f32::INFINITY, -2.0, f32::NAN]] {
            let (_, r) = clamp_texels(1, 1, &[rgb]);
            assert_eq!(r.negative_share(), None, "{rgb:?}");
            let err = r.check_lit("dark.exr").unwrap_err().to_string();
            assert!(err.contains("dark.exr") && err.contains("no texel has positive radiance"), "{err}");
        }

        let (_, r) = clamp_texels(2, 1, &[[f32::NAN, 1.0, 1.0], [1.0; 3]]);
        r.check_lit("nan.exr").unwrap();
        let w = r.warning("nan.exr").unwrap();
        assert_eq!(w, "env nan.exr: set the NaN or infinite channels of 1 texel(s) to 0");

        let (_, r) = clamp_texels(2, 1, &[[-1e-6, 1.0, 1.0], [1.0; 3]]);
        let w = r.warning("lobe.exr").unwrap();
        assert!(w.contains("negative lobes are 2.0e-5 % of the positive radiance"), "{w}");
        assert!(!w.contains("removed") && !w.contains("inf") && !w.contains("0.0000"), "{w}");
        assert_eq!(clamp_texels(1, 1, &[[1.0; 3]]).1.warning("clean"), None);
    }

    #[test]
    fn energies_are_solid_angle_weighted() {
        // Equator rows of a 1x4 map have more solid angle than polar rows.
        let rgb = [[1.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]];
        let (_, polar) = clamp_texels(1, 4, &rgb);
        let rgb = [[0.0; 3], [1.0; 3], [0.0; 3], [0.0; 3]];
        let (_, equator) = clamp_texels(1, 4, &rgb);
        assert!((polar.positive_energy - row_solid_angle(1, 4, 0)).abs() < 1e-12);
        assert!(equator.positive_energy > 2.0 * polar.positive_energy);
    }
}
