//! The environment behind the geometry as the resolve shows it (the
//! LatLong sampler's bilinear lookup along each background pixel's camera
//! ray), in f64 with a per-pixel bound: shared by the resolve's twin on
//! synthetic inputs and the rendered radiance frame.

use super::{bilinear, Bilinear};
use dirocc::camera::View;
use dirocc::env::direction_to_uv;
use glam::{DMat4, DVec3, DVec4};
use std::f64::consts::PI;

/// f32's unit roundoff.
pub const EPS: f64 = 1.0 / (1u64 << 24) as f64;
/// Where a LINEAR sampler may put a sample: the texture unit resolves the
/// texel coordinate to `subTexelPrecisionBits` (8 on lavapipe; Vulkan asks
/// for at least 4, common GPUs have 8) fractional bits, so each bilinear
/// weight may be off by up to 2^-8 (truncated) from the exact fraction.
pub const SUBTEXEL: f64 = 1.0 / 256.0;
/// Angle error of a direction the shader turns into (u, v): f32 normalize
/// and dot (a few units of 2^-24) and atan/acos, taken as at most 64 ulp of
/// π (Vulkan allows 4096; LLVM's are within a few): 2^-16 rad.
pub const ANGLE: f64 = 1.0 / 65536.0;

/// A lookup's bound (per channel) when its texel coordinate may be off by
/// `ex`, `ey` texels beyond the sub-texel rounding: each weight moves the
/// value by its error times the neighbours' difference along that axis,
/// and the f32 blend of four texels rounds by up to 2^-22 of their size.
pub fn lookup_bound(b: &Bilinear, ex: f64, ey: f64) -> [f64; 3] {
    std::array::from_fn(|c| (SUBTEXEL + ex) * b.range_x[c] + (SUBTEXEL + ey) * b.range_y[c] + 4.0 * EPS * b.max[c])
}

/// The camera ray of pixel `p` (far point − eye, f64, through the f32
/// inverse the resolve is handed).
pub fn camera_ray(view: &View, size: [u32; 2], p: [u32; 2]) -> DVec3 {
    let inv = DMat4::from_cols_array(&view.view_proj.inverse().to_cols_array().map(|v| v as f64));
    let w = inv * ndc(size, p);
    w.truncate() / w.w - view.eye.as_dvec3()
}

fn ndc(size: [u32; 2], p: [u32; 2]) -> DVec4 {
    DVec4::new(
        (p[0] as f64 + 0.5) / size[0] as f64 * 2.0 - 1.0,
        1.0 - (p[1] as f64 + 0.5) / size[1] as f64 * 2.0,
        1.0,
        1.0,
    )
}

/// The environment along the camera ray of a background pixel (A = 0),
/// bilinear as the LatLong sampler reads it, and its bound. The ray is the
/// f64 `camera_ray` (the far point unprojected from the f32 view-projection
/// and the eye subtracted: exact to ~1e-10 in f64). The shader puts the
/// pixel centre's (x, y, 1, 1) through `View::ray_direction_matrix` (M, the
/// inverse of view_proj · translate(eye), rounded to f32) and normalizes
/// xyz, which is (far − eye)·w in exact arithmetic. Its error: M's rounding
/// (2^-24 per element) and each row's four f32 products (2^-22 of the terms'
/// magnitudes |M|·|v|), and the NDC's 2 ulp of 1. No terms cancel in xyz
/// (w, which does, is never used), so the direction turns by at most
/// |δxyz| / |xyz| plus the normalize and (u, v)'s `ANGLE`: about 1e-6 rad,
/// where an eye left in M turns it by 1e-3.
pub fn background(
    env: &[[f32; 4]],
    env_size: [u32; 2],
    view: &View,
    size: [u32; 2],
    p: [u32; 2],
) -> ([f64; 4], [f64; 3]) {
    let d = camera_ray(view, size, p).normalize();
    // M's magnitudes, for the bound only (the direction is `camera_ray`'s).
    let m = view.ray_direction_matrix_f64();
    let ndc = ndc(size, p);
    let q = (m * ndc).truncate();
    let err = m.abs() * ndc.abs() * (5.0 * EPS) + m.abs() * DVec4::new(2.0 * EPS, 2.0 * EPS, 0.0, 0.0);
    let angle = err.truncate().length() / q.length() + ANGLE + 1e-9;
    let uv = direction_to_uv(d);
    let at = [uv.x * env_size[0] as f64 - 0.5, uv.y * env_size[1] as f64 - 0.5];
    let b = bilinear(env, env_size[0], env_size[1], at);
    let sin_t = (1.0 - d.y * d.y).max(0.0).sqrt();
    let ex = env_size[0] as f64 * angle / (2.0 * PI * sin_t.max(1e-9));
    let ey = env_size[1] as f64 * angle / PI;
    let bound = lookup_bound(&b, ex, ey);
    ([b.value[0], b.value[1], b.value[2], 0.0], bound)
}
