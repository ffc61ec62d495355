//! design.md §3 equirectangular mapping in f64. Shaders mirror these
//! formulas; tests compare against them, so they live in exactly one place.

use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};

/// `u = 0.5 + atan2(d.x, -d.z) / 2π`, `v = acos(d.y) / π`. `d` need not be
/// unit length; the zero vector maps to the image centre (−Z) so that a
/// degenerate direction still yields a finite lookup.
pub fn direction_to_uv(d: DVec3) -> DVec2 {
    let len = d.length();
    if len <= 0.0 || !len.is_finite() {
        return DVec2::new(0.5, 0.5);
    }
    let d = d / len;
    let u = 0.5 + d.x.atan2(-d.z) / TAU;
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    DVec2::new(u, v)
}

/// Inverse of [`direction_to_uv`]; returns a unit vector.
pub fn uv_to_direction(uv: DVec2) -> DVec3 {
    let theta = uv.y * PI;
    let phi = (uv.x - 0.5) * TAU;
    let (sin_t, cos_t) = theta.sin_cos();
    let (sin_p, cos_p) = phi.sin_cos();
    DVec3::new(sin_t * sin_p, cos_t, -sin_t * cos_p)
}

/// Direction through the centre of texel (x, y) of a `width` x `height` map.
pub fn texel_direction(width: u32, height: u32, x: u32, y: u32) -> DVec3 {
    let uv = DVec2::new((x as f64 + 0.5) / width as f64, (y as f64 + 0.5) / height as f64);
    uv_to_direction(uv)
}

/// Normal of texel (x, y) of a prefiltered lat-long map (the classic and
/// sector maps): rows sit on θ = y·π/(H−1), so the first and last rows are
/// the poles, taken exactly as ±Y. CPU twin of `prefiltered_dir` in
/// shaders/common.glsl.
pub fn prefiltered_direction(width: u32, height: u32, x: u32, y: u32) -> DVec3 {
    match y {
        0 => DVec3::Y,
        y if y + 1 == height => -DVec3::Y,
        _ => uv_to_direction(DVec2::new((x as f64 + 0.5) / width as f64, y as f64 / (height - 1) as f64)),
    }
}

/// Exact solid angle of one texel in row `row`: `(2π/W)(cos θ0 − cos θ1)`.
pub fn row_solid_angle(width: u32, height: u32, row: u32) -> f64 {
    let theta0 = row as f64 * PI / height as f64;
    let theta1 = (row as f64 + 1.0) * PI / height as f64;
    TAU / width as f64 * (theta0.cos() - theta1.cos())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn close(a: DVec2, b: DVec2) -> bool {
        (a - b).abs().max_element() < 1e-12
    }

    #[test]
    fn fixed_points() {
        assert!(close(direction_to_uv(DVec3::NEG_Z), DVec2::new(0.5, 0.5)));
        assert!(close(direction_to_uv(DVec3::X), DVec2::new(0.75, 0.5)));
        assert!(close(direction_to_uv(DVec3::NEG_X), DVec2::new(0.25, 0.5)));
        assert!(direction_to_uv(DVec3::Y).y.abs() < 1e-12);
        assert!((direction_to_uv(DVec3::NEG_Y).y - 1.0).abs() < 1e-12);
        assert!(close(direction_to_uv(DVec3::ZERO), DVec2::new(0.5, 0.5)));
        // +Z is the seam: either edge of the image is correct.
        let u = direction_to_uv(DVec3::Z).x;
        assert!(u.abs() < 1e-12 || (u - 1.0).abs() < 1e-12, "u = {u}");
    }

    #[test]
    fn round_trip_direction_uv_direction() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..10_000 {
            let d = random_unit(&mut state);
            let back = uv_to_direction(direction_to_uv(d));
            assert!((back - d).length() < 1e-12, "{d} -> {back}");
        }
    }

    #[test]
    fn round_trip_uv_direction_uv() {
        for y in 0..32 {
            for x in 0..64 {
                let uv = DVec2::new((x as f64 + 0.5) / 64.0, (y as f64 + 0.5) / 32.0);
                let back = direction_to_uv(uv_to_direction(uv));
                assert!(close(back, uv), "{uv} -> {back}");
            }
        }
    }

    #[test]
    fn texel_directions_are_unit_and_centred() {
        let d = texel_direction(4, 2, 2, 0);
        assert!((d.length() - 1.0).abs() < 1e-12);
        let uv = direction_to_uv(d);
        assert!(close(uv, DVec2::new(2.5 / 4.0, 0.25)));
    }

    #[test]
    fn row_solid_angles_sum_to_the_sphere() {
        for (w, h) in [(1, 1), (4, 2), (64, 32), (512, 256), (3, 7)] {
            let total: f64 = (0..h).map(|r| w as f64 * row_solid_angle(w, h, r)).sum();
            assert!((total - 4.0 * PI).abs() < 1e-12, "{w}x{h}: {total}");
        }
    }

    /// Deterministic uniform directions (splitmix64, rejection sampling of the
    /// unit ball), so the tests need no random-number crate.
    pub(crate) fn random_unit(state: &mut u64) -> DVec3 {
        loop {
            let v = DVec3::new(next(state), next(state), next(state)) * 2.0 - 1.0;
            let len2 = v.length_squared();
            if len2 > 1e-6 && len2 <= 1.0 {
                return v / len2.sqrt();
            }
        }
    }

    fn next(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
