//! f64 CPU reference for the `env_irradiance` pass.

use super::{row_solid_angle, texel_direction, EnvMap};
use glam::DVec3;

/// `E(n) = Σ_texels L · max(n·l, 0) · dω`, per RGB channel, with l through
/// each texel centre and dω the texel's exact solid angle. This is a
/// midpoint quadrature, not the exact integral. For a constant sky and
/// n = ±Y the sum is πL(1 + Δθ²/8) to leading order, Δθ = π/H: a relative
/// error of 1.2e-3 at 64x32, 3.0e-4 at 128x64 and 1.9e-5 at 512x256
/// (other normals do no worse; see the tests). Use H >= 64 where 1e-3
/// matters. `n` is normalized here; a zero or non-finite normal yields zero.
pub fn irradiance_reference(env: &EnvMap, n: DVec3) -> DVec3 {
    irradiance_reference_many(env, &[n])[0]
}

/// [`irradiance_reference`] for many normals in one pass over the map:
/// each texel's direction and radiance are computed once, so checking a
/// GPU irradiance map costs O(W·H·normals) multiply-adds, not trig calls.
pub fn irradiance_reference_many(env: &EnvMap, normals: &[DVec3]) -> Vec<DVec3> {
    let normals: Vec<DVec3> = normals.iter().map(|n| n.normalize_or_zero()).collect();
    let mut totals = vec![DVec3::ZERO; normals.len()];
    let (w, h) = (env.width, env.height);
    let mut rows = vec![DVec3::ZERO; normals.len()];
    for y in 0..h {
        rows.fill(DVec3::ZERO);
        for x in 0..w {
            let t = env.texel(x, y);
            let radiance = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            if radiance == DVec3::ZERO {
                continue;
            }
            let l = texel_direction(w, h, x, y);
            for (row, n) in rows.iter_mut().zip(&normals) {
                let cos = n.dot(l);
                if cos > 0.0 {
                    *row += radiance * cos;
                }
            }
        }
        // Summing per row first keeps the dω multiply out of the inner loop.
        let d_omega = row_solid_angle(w, h, y);
        for (total, row) in totals.iter_mut().zip(&rows) {
            *total += *row * d_omega;
        }
    }
    totals
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::mapping::tests::random_unit;
    use std::f64::consts::PI;

    fn normals() -> Vec<DVec3> {
        let mut ns = vec![DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
        let mut state = 42;
        ns.extend((0..64).map(|_| random_unit(&mut state)));
        ns
    }

    fn worst_furnace_error(w: u32, h: u32) -> f64 {
        let l = [0.25f32, 1.0, 3.5];
        let env = EnvMap::constant(w, h, l);
        let exact = DVec3::new(l[0] as f64, l[1] as f64, l[2] as f64) * PI;
        normals()
            .into_iter()
            .map(|n| {
                let e = irradiance_reference(&env, n);
                ((e - exact) / exact).abs().max_element()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn white_furnace_quadrature_error() {
        let measured: Vec<(u32, f64)> =
            [32, 64, 128, 256, 512].into_iter().map(|h| (h, worst_furnace_error(2 * h, h))).collect();
        for (h, err) in &measured {
            let predicted = (PI / *h as f64).powi(2) / 8.0;
            println!("furnace {}x{h}: worst relative error {err:.3e} (Δθ²/8 = {predicted:.3e})", 2 * h);
            assert!(*err <= predicted * 1.01, "{}x{h}: {err:e} above the ±Y bound {predicted:e}", 2 * h);
            if *h >= 64 {
                assert!(*err < 1e-3, "{}x{h}: {err:e}", 2 * h);
            }
        }
        let at = |h| measured.iter().find(|m| m.0 == h).map_or(f64::NAN, |m| m.1);
        assert!(at(32) < 1.3e-3, "64x32: {:e}", at(32));
        assert!(at(256) < 2e-5, "512x256: {:e}", at(256));
    }

    #[test]
    fn batched_matches_single() {
        let (w, h) = (24, 12);
        let rgb: Vec<[f32; 3]> = (0..w * h).map(|i| [(i % 5) as f32, (i % 3) as f32 * 10.0, (i / w) as f32]).collect();
        let env = EnvMap::from_rgb("pattern", w, h, &rgb).unwrap();
        let normals = normals();
        let batch = irradiance_reference_many(&env, &normals);
        for (n, e) in normals.iter().zip(&batch) {
            let single = irradiance_reference(&env, *n);
            assert!((single - *e).length() <= 1e-12 * e.length().max(1.0), "{n}");
        }
    }

    #[test]
    fn single_bright_texel_lights_only_its_hemisphere() {
        let (w, h) = (16, 8);
        let mut rgb = vec![[0.0f32; 3]; (w * h) as usize];
        rgb[(3 * w + 5) as usize] = [1e6, 2e6, 0.0];
        let env = EnvMap::from_rgb("sun", w, h, &rgb).unwrap();
        let l = texel_direction(w, h, 5, 3);
        let e = irradiance_reference(&env, l);
        let d_omega = row_solid_angle(w, h, 3);
        assert!((e - DVec3::new(1e6, 2e6, 0.0) * d_omega).length() < 1e-3);
        assert_eq!(irradiance_reference(&env, -l), DVec3::ZERO);
        assert_eq!(irradiance_reference(&env, DVec3::ZERO), DVec3::ZERO);
    }
}
