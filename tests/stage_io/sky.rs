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
/// bilinear as the LatLong sampler reads it, and its bound. The shader
/// unprojects (x, y, 1, 1) in f32 through the inverse the pass hands it
/// (the twin uses that same f32 matrix): each of the four products of a row
/// rounds by 2^-22 of the terms' magnitudes |M|·|v| (δxyz, δw). The ray
/// direction is that of q = xyz − w·eye, so it turns by at most
/// (|δxyz| + |δw|·|eye|) / |q|; w's large relative error (its terms cancel
/// at depth 1) only slides the far point along the ray from the origin,
/// which moves the direction by |eye|/|far − eye| of it. Dividing by w and
/// subtracting the eye round by 2 ulp of |far|. At depth 1 the terms of w
/// and of xyz cancel by ~far/near = 1e6, so this comes to ~1e-3 rad for the
/// default camera: as much as leaving the eye out of the ray (a mutation
/// this bound cannot see; the GPU's actual error is far smaller).
pub fn background(
    env: &[[f32; 4]],
    env_size: [u32; 2],
    view: &View,
    size: [u32; 2],
    p: [u32; 2],
) -> ([f64; 4], [f64; 3]) {
    let inv = DMat4::from_cols_array(&view.view_proj.inverse().to_cols_array().map(|v| v as f64));
    let ndc = ndc(size, p);
    let w = inv * ndc;
    // |M|·|v| per row, plus the NDC's own rounding (2 ulp of 1) through |M|.
    let err = inv.abs() * ndc.abs() * (4.0 * EPS) + inv.abs() * DVec4::new(2.0 * EPS, 2.0 * EPS, 0.0, 0.0);
    let far = w.truncate() / w.w;
    let eye = view.eye.as_dvec3();
    let q = (far - eye) * w.w.abs();
    let d = (far - eye).normalize();
    let angle = (err.truncate().length() + err.w * eye.length()) / q.length()
        + 4.0 * EPS * far.length() / (far - eye).length()
        + ANGLE;
    let uv = direction_to_uv(d);
    let at = [uv.x * env_size[0] as f64 - 0.5, uv.y * env_size[1] as f64 - 0.5];
    let b = bilinear(env, env_size[0], env_size[1], at);
    let sin_t = (1.0 - d.y * d.y).max(0.0).sqrt();
    let ex = env_size[0] as f64 * angle / (2.0 * PI * sin_t.max(1e-9));
    let ey = env_size[1] as f64 * angle / PI;
    let bound = lookup_bound(&b, ex, ey);
    ([b.value[0], b.value[1], b.value[2], 0.0], bound)
}
