//! Extracted lights where the lat-long map is hardest: a sun on the pole
//! (one row around +Y, the texels that wrap in longitude) and a sun on the
//! horizon (split by the equator, so a floor's hemisphere cuts it in two).
//! The cut runs on the GPU (`light_extract`); the residual read by the
//! classic probe plus the lights' closed form must rebuild the original
//! map's f64 irradiance.

use super::{Case, Check, Ctx};
use crate::env::lights::extract;
use crate::env::{irradiance_reference, row_solid_angle, texel_direction, EnvMap};
use crate::error::{Error, Result};
use crate::passes::env_irradiance::EnvIrradiancePass;
use crate::passes::env_tables::EnvTables;
use crate::passes::light_extract::{LightExtractPass, Residual};
use glam::DVec3;

const AREA: &str = "lights";
const W: u32 = 256;
const H: u32 = 128;

pub fn cases() -> Vec<Case> {
    vec![
        // Measured 7.5e-5 off the band and 0.0525 in it (less the off-band
        // bound × E, `sun`): bounds × 10 and × 2.9.
        Case::new(AREA, "a sun at the pole", |c| sun(c, "pole sun", &pole(), [7.5e-4, 0.15])),
        // Measured 4.1e-5 off the band and 0.0213 in it: bounds × 10 and × 2.3.
        Case::new(AREA, "a sun on the horizon", |c| sun(c, "horizon sun", HORIZON, [4.1e-4, 0.05])),
        // Measured 1.2e-4 off the band and 0.13 in it: bounds × 10 and × 3.
        Case::new(AREA, "a sun at the pole, rendered on a sphere", |c| {
            rendered(c, "pole sun", &pole(), [1.2e-3, 0.39])
        }),
        // Measured 1.5e-4 off the band and 5.9e-3 in it: bounds × 10 and × 3.
        Case::new(AREA, "a sun on the horizon, rendered on a sphere", |c| {
            rendered(c, "horizon sun", HORIZON, [1.5e-3, 0.018])
        }),
    ]
}

/// The whole first row: a cap of 1.4° around +Y.
fn pole() -> Vec<(u32, u32)> {
    (0..W).map(|x| (x, 0)).collect()
}

/// 2×2 texels straddling the equator (rows H/2 − 1 and H/2).
const HORIZON: &[(u32, u32)] = &[(100, 63), (101, 63), (100, 64), (101, 64)];

/// A sky brightening towards the zenith, with `texels` at 5e4.
fn map(name: &str, texels: &[(u32, u32)]) -> Result<EnvMap> {
    let mut rgb: Vec<[f32; 3]> = (0..W * H).map(|i| [0.3 - 0.2 * (i / W) as f32 / H as f32, 0.25, 0.4]).collect();
    for &(x, y) in texels {
        rgb[(y * W + x) as usize] = [5e4, 4.5e4, 4e4];
    }
    Ok(EnvMap::from_rgb(name, W, H, &rgb)?)
}

/// `bounds`: off the band (relative to E), in the band (in units of the band's own bound).
fn sun(ctx: &Ctx, name: &str, texels: &[(u32, u32)], bounds: [f64; 2]) -> Result<Vec<Check>> {
    let env = map(name, texels)?;
    let x = extract(&env);
    // The analytic centre: the solid-angle-weighted mean of the texel
    // centres (uniform radiance, a uniform fill removed).
    let centre =
        texels.iter().map(|&(tx, ty)| texel_direction(W, H, tx, ty) * row_solid_angle(W, H, ty)).sum::<DVec3>();
    let centre = centre.normalize();
    let angle = x.lights.first().map_or(f64::NAN, |l| DVec3::from(l.direction).angle_between(centre));
    let light = x.lights.first().ok_or_else(|| Error::Invalid(format!("{name}: no light extracted ({})", x.reason)))?;
    let (gpu, shaders) = (&ctx.gpu, &ctx.shaders);
    let original = EnvTables::upload(gpu, &env)?;
    let mut residual = Residual::new(gpu, &env, &x)?.ok_or_else(|| Error::Invalid("no residual".into()))?;
    LightExtractPass::new(gpu, shaders)?.run_once(gpu, &original, &mut residual)?;
    // Normals the case does not choose, the axes, and a ring through the
    // light's horizon (n ⟂ its direction; +Y among them for the horizon sun).
    let mut normals = crate::hemisphere::spread_normals(80, 0x119_7e5);
    normals.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    let d = DVec3::from(light.direction);
    let (u, v) = d.any_orthonormal_pair();
    normals.extend((0..12).map(|k| {
        let a = std::f64::consts::TAU * k as f64 / 12.0;
        u * a.cos() + v * a.sin()
    }));
    let ns: Vec<[f32; 3]> = normals.iter().map(|n| n.as_vec3().to_array()).collect();
    let e_res = EnvIrradiancePass::new(gpu, shaders)?.probe(gpu, &residual.tables, &ns)?;
    let texel = std::f64::consts::PI / H as f64;
    let band = (light.half_angle() + texel).sin();
    let peak = light.irradiance(d).max_element();
    let (mut away, mut in_band, mut band_normals) = (0.0f64, 0.0f64, 0);
    for (i, n32) in ns.iter().enumerate() {
        let n = DVec3::new(n32[0] as f64, n32[1] as f64, n32[2] as f64);
        let original = irradiance_reference(&env, n);
        let r = e_res[i];
        let rebuilt = DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64) + light.irradiance(n);
        let err = (rebuilt - original).abs().max_element();
        if n.dot(d).abs() < band {
            // Where the horizon cuts the cap, the cap the resolve uses and
            // the texel-centre points of the f64 sum differ legitimately:
            // by up to about ½(α + one texel) of the light's peak E (the
            // bound tests/lights.rs states), in units of which this is.
            // Less the error the probe and the f64 sum have anywhere, the
            // off-band bound × E (it replaces the 1e-2 × E tests/lights.rs
            // allows, which nothing measured here needs: err/E off the band
            // is ≤ 7.5e-5, and dropping the term entirely moves this from
            // 0.047 to 0.053 (pole) and from 0.016 to 0.022 (horizon)).
            in_band = in_band
                .max((err - bounds[0] * original.max_element()).max(0.0) / (0.5 * (light.half_angle() + texel) * peak));
            band_normals += 1;
        } else {
            away = away.max(err / original.max_element());
        }
    }
    Ok(vec![
        Check::finite("residual E values", e_res.iter().flatten()),
        Check::at_most("|lights extracted − 1|", (x.lights.len() as f64 - 1.0).abs(), 0.0),
        // Measured 0 (f64 sums of the same texels); 1e-9 rad allows their order.
        Check::at_most("angle to the texels' centre (rad)", angle, 1e-9),
        Check::at_most("worst |E_res + E_l − E| / E off the band", away, bounds[0]),
        Check::at_least("normals whose horizon cuts the light", band_normals as f64, 12.0),
        Check::at_most("worst in the band, over ½(α + texel)·peak", in_band, bounds[1]),
    ])
}

/// The whole frame under the same map, on a lone sphere seen across the
/// light's horizon (trace scale 1, multi, N = 3): convex, so V = 1 and
/// E/π at each pixel is the f64 irradiance of the original map at its
/// normal. Off the band this holds the sector maps' lookup and the
/// tracer's self-occlusion on a curved surface; in it also the light's
/// shadow cone, which the tracer skips (V_l = 0) once the light's centre
/// is below the horizon while part of its cap is still above. `bounds`:
/// off the band (relative to E) and in it (as in `sun`).
fn rendered(ctx: &Ctx, name: &str, texels: &[(u32, u32)], bounds: [f64; 2]) -> Result<Vec<Check>> {
    use super::traced::{render, settings};
    use crate::scene::procedural::{scene_of, uv_sphere};
    let env = map(name, texels)?;
    let lights = extract(&env).lights;
    let light = lights.first().ok_or_else(|| Error::Invalid(format!("{name}: no light")))?;
    let d = DVec3::from(light.direction);
    // Seen from the side, so the light's horizon crosses the visible disc.
    let side = if d.y.abs() > 0.9 { DVec3::X } else { d.cross(DVec3::Y).normalize() };
    let eye = (side * 3.2 + DVec3::Y * 0.6).as_vec3();
    let scene = scene_of("sphere", vec![(uv_sphere("sphere", 1.0, 64, 32), glam::Mat4::IDENTITY)]);
    let mut s = settings([64, 48], eye, glam::Vec3::ZERO, 64);
    s.render.frame.trace_scale = 1.0;
    let t = render(ctx, &scene, &env, s)?;
    let texel = std::f64::consts::PI / H as f64;
    let band = (light.half_angle() + texel).sin();
    let peak = light.irradiance(d).max_element();
    let c = &t.capture;
    let w = c.trace_size[0];
    let points: Vec<(usize, DVec3)> =
        (0..w * c.trace_size[1]).filter_map(|i| c.trace_point([i % w, i / w]).map(|(_, n)| (i as usize, n))).collect();
    let truth = crate::env::irradiance_reference_many(&env, &points.iter().map(|p| p.1).collect::<Vec<_>>());
    let (mut away, mut in_band, mut band_pixels) = (0.0f64, 0.0f64, 0);
    for ((i, n), e) in points.iter().zip(&truth) {
        let p = t.images.hdr[*i];
        let got = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * std::f64::consts::PI;
        let err = (got - *e).abs().max_element();
        if n.dot(d).abs() < band {
            // In the units of the band's bound, as in `sun`.
            in_band = in_band.max(err / (0.5 * (light.half_angle() + texel) * peak));
            band_pixels += 1;
        } else {
            away = away.max(err / e.max_element());
        }
    }
    Ok(vec![
        t.finite,
        Check::at_least("sphere pixels", points.len() as f64, 800.0),
        Check::at_most("worst |E − f64| / E off the band", away, bounds[0]),
        Check::at_least("pixels whose horizon cuts the light", band_pixels as f64, 5.0),
        Check::at_most("worst in the band, over ½(α + texel)·peak", in_band, bounds[1]),
    ])
}
