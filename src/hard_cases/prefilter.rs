//! The prefilters (`env_irradiance`, `env_sectors`, through their probes)
//! at HDR range, against the f64 sums (`env::irradiance_reference`,
//! `hemisphere::twin`) or the closed form of one texel: a 1e6 sun on
//! a 1e-3 sky (nine decades in one map, summed in f32), a single hot texel,
//! an all-black map.

use super::{Case, Check, Ctx};
use crate::env::lights::extract;
use crate::env::{irradiance_reference, row_solid_angle, texel_direction, EnvMap};
use crate::error::{Error, Result};
use crate::hemisphere::twin::sector_irradiance;
use crate::hemisphere::{nearest_cone, tangent_frame, ConeSet, SectorLayout};
use crate::passes::env_irradiance::EnvIrradiancePass;
use crate::passes::env_sectors::EnvSectorsPass;
use crate::passes::env_tables::EnvTables;
use crate::passes::tables::ConeTable;
use glam::DVec3;

const AREA: &str = "prefilter";
const SECTORS: usize = 5;

pub fn cases() -> Vec<Case> {
    vec![
        Case::new(AREA, "1e6 sun on a 1e-3 sky", sun_on_dim_sky),
        Case::new(AREA, "a single hot texel", hot_texel),
        Case::new(AREA, "an all-black map", all_black),
    ]
}

/// Normals the case does not choose, the axes, and some near −Y.
pub fn normals() -> Vec<DVec3> {
    let mut n = crate::hemisphere::spread_normals(48, 0x4d1_7e5);
    n.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    n.extend([DVec3::new(1e-3, -1.0, 0.0), DVec3::new(0.0, -1.0, 1e-5)].map(|v| v.normalize()));
    // The f32 normal the shaders see is the one the references take.
    n.iter().map(|v| v.as_vec3().as_dvec3()).collect()
}

/// The GPU classic and sector values at `normals` (Σ over N = 5 sectors).
struct Prefiltered {
    classic: Vec<DVec3>,
    sectors: Vec<Vec<DVec3>>,
    finite: Check,
}

fn prefilter(ctx: &Ctx, env: &EnvMap, normals: &[DVec3]) -> Result<Prefiltered> {
    let (gpu, shaders) = (&ctx.gpu, &ctx.shaders);
    let tables = EnvTables::upload(gpu, env)?;
    let cones = ConeSet::new(15).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, SECTORS).map_err(Error::Invalid)?;
    let ns: Vec<[f32; 3]> = normals.iter().map(|n| n.as_vec3().to_array()).collect();
    let classic = EnvIrradiancePass::new(gpu, shaders)?.probe(gpu, &tables, &ns)?;
    let table = ConeTable::upload(gpu, &cones, &layout)?;
    let sectors = EnvSectorsPass::new(gpu, shaders)?.probe(gpu, &tables, &table, &ns)?;
    let all = classic.iter().flatten().chain(sectors.iter().flatten().flatten());
    let v = |c: &[f32; 3]| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
    Ok(Prefiltered {
        finite: Check::finite("E, E_i values", all),
        classic: classic.iter().map(v).collect(),
        sectors: sectors.iter().map(|s| s.iter().map(v).collect()).collect(),
    })
}

fn sun_on_dim_sky(ctx: &Ctx) -> Result<Vec<Check>> {
    let (w, h) = (128u32, 64u32);
    let mut rgb = vec![[1e-3f32; 3]; (w * h) as usize];
    for (x, y) in [(77, 20), (78, 20), (77, 21), (78, 21)] {
        rgb[(y * w + x) as usize] = [1e6, 8e5, 6e5];
    }
    let env = EnvMap::from_rgb("1e6 sun on 1e-3 sky", w, h, &rgb)?;
    let cones = ConeSet::new(15).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, SECTORS).map_err(Error::Invalid)?;
    let ns = normals();
    let got = prefilter(ctx, &env, &ns)?;
    let (mut classic, mut sectors, mut dark, mut dark_normals) = (0.0f64, 0.0f64, 0.0f64, 0);
    for (i, n) in ns.iter().enumerate() {
        let want = irradiance_reference(&env, *n);
        // Relative to each normal's own E: normals facing away from the sun
        // see 1e-9 of what those facing it see, and must still be right.
        let e = want.max_element();
        let err = (got.classic[i] - want).abs().max_element() / e;
        classic = classic.max(err);
        if e < 1.0 {
            dark = dark.max(err);
            dark_normals += 1;
        }
        for (s, want_s) in sector_irradiance(&env, &cones, &layout, *n).iter().enumerate() {
            sectors = sectors.max((got.sectors[i][s] - *want_s).abs().max_element() / e);
        }
    }
    Ok(vec![
        got.finite,
        // Measured 1.1e-6 (f32 sums of nine decades): × 10.
        Check::at_most("worst |E − f64| / E(n)", classic, 1.1e-5),
        // Measured 7.3e-7: × 10.
        Check::at_most("worst |E_i − f64| / E(n), N = 5", sectors, 7.3e-6),
        // The normals the sun does not reach (E ~ 3e-3) against their own
        // E: the sun must not leak into them. Measured 3.8e-7: × 10.
        Check::at_least("normals facing away from the sun", dark_normals as f64, 10.0),
        Check::at_most("worst of those", dark, 3.8e-6),
    ])
}

/// One texel of radiance 1e4 on black: E(n) = L dω max(n·l, 0) exactly
/// (l its centre, dω its solid angle), all of it in the sector of the cone
/// nearest l in n's frame and none in the others.
fn hot_texel(ctx: &Ctx) -> Result<Vec<Check>> {
    let (w, h, x, y) = (64u32, 32u32, 41u32, 11u32);
    let mut rgb = vec![[0.0f32; 3]; (w * h) as usize];
    let radiance = 1e4;
    rgb[(y * w + x) as usize] = [radiance as f32; 3];
    let env = EnvMap::from_rgb("one hot texel", w, h, &rgb)?;
    let (l, d_omega) = (texel_direction(w, h, x, y), row_solid_angle(w, h, y));
    let peak = radiance * d_omega;
    let cones = ConeSet::new(15).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, SECTORS).map_err(Error::Invalid)?;
    let mut ns = normals();
    // Normals around the texel's horizon: n·l from −0.01 to 0.01.
    let side = l.any_orthonormal_vector();
    ns.extend((-4..=4).map(|k| (side + l * (k as f64 * 2.5e-3)).normalize().as_vec3().as_dvec3()));
    let got = prefilter(ctx, &env, &ns)?;
    let (mut classic, mut owner, mut others, mut lit) = (0.0f64, 0.0f64, 0.0f64, 0);
    for (i, n) in ns.iter().enumerate() {
        let want = peak * n.dot(l).max(0.0);
        lit += (want > 0.0) as usize;
        classic = classic.max((got.classic[i] - DVec3::splat(want)).abs().max_element() / peak);
        let s_own = layout.sector_of_cone[nearest_cone(&cones.axes, tangent_frame(*n).to_local(l))] as usize;
        for (s, e) in got.sectors[i].iter().enumerate() {
            let err = (*e - DVec3::splat(if s == s_own { want } else { 0.0 })).abs().max_element() / peak;
            if s == s_own {
                owner = owner.max(err);
            } else {
                others = others.max(err);
            }
        }
    }
    Ok(vec![
        got.finite,
        Check::at_least("normals the texel lights", lit as f64, 20.0),
        // Measured 7.9e-8 and 1.0e-7 (f32 of one product): × 10.
        Check::at_most("worst |E − L dω cos| / (L dω)", classic, 7.9e-7),
        Check::at_most("worst in the owning sector", owner, 1.0e-6),
        // Measured 0: nothing else sums into them.
        Check::at_most("worst in the other sectors (must be 0)", others, 0.0),
    ])
}

/// The loader refuses an all-black map (nothing would light the scene);
/// one built as a constant still prefilters to exactly 0, with no light
/// extracted and nothing non-finite.
fn all_black(ctx: &Ctx) -> Result<Vec<Check>> {
    let refused = EnvMap::from_rgb("black", 64, 32, &vec![[0.0; 3]; 64 * 32])
        .err()
        .is_some_and(|e| e.to_string().contains("black") && e.to_string().contains("nothing would light"));
    let env = EnvMap::constant(64, 32, [0.0; 3]);
    let x = extract(&env);
    let got = prefilter(ctx, &env, &normals())?;
    let largest =
        got.classic.iter().chain(got.sectors.iter().flatten()).map(|e| e.abs().max_element()).fold(0.0, f64::max);
    Ok(vec![
        got.finite,
        Check::at_least("from_rgb refuses it, naming it (1 = yes)", refused as u8 as f64, 1.0),
        Check::at_most("largest |E|, |E_i|", largest, 0.0),
        Check::at_most("lights extracted", x.lights.len() as f64, 0.0),
    ])
}
