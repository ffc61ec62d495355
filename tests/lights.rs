//! Area-light extraction on the committed HDRIs: which maps call for it,
//! and energy conservation E(residual) + E(lights) = E(original).

mod common;

use dirocc::env::irradiance_reference;
use dirocc::env::lights::extract;
use dirocc::env::EnvMap;
use glam::DVec3;

fn asset(name: &str) -> EnvMap {
    EnvMap::load_exr(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/env").join(format!("{name}.exr")))
        .unwrap()
}

/// Worst |E(residual) + E(lights) − E(original)| / E(original) over normals
/// the test does not choose (and the axes). Normals whose horizon passes
/// within a light's radius (+ one texel) are left out of the 1 % check:
/// there the cap the resolve uses and the reference's texel-centre points
/// legitimately differ (by up to ~0.4 α of the light's peak irradiance);
/// that band is checked against that bound instead.
fn conservation(env: &EnvMap) -> f64 {
    let x = extract(env);
    let texel = std::f64::consts::PI / env.height as f64;
    let mut normals = common::random_normals(120, 0x11_9e7);
    normals.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    let (mut worst, mut checked) = (0.0f64, 0);
    for n in normals {
        let original = irradiance_reference(env, n);
        let rebuilt = irradiance_reference(&x.residual, n) + x.lights.iter().map(|l| l.irradiance(n)).sum::<DVec3>();
        let err = (rebuilt - original).abs().max_element();
        let near = x.lights.iter().find(|l| n.dot(DVec3::from(l.direction)).abs() < (l.half_angle() + texel).sin());
        match near {
            Some(l) => {
                let peak = l.irradiance(DVec3::from(l.direction)).max_element();
                assert!(
                    err <= 0.5 * (l.half_angle() + texel) * peak + 1e-2 * original.max_element(),
                    "horizon band: {err} vs peak {peak}"
                );
            }
            None => {
                checked += 1;
                worst = worst.max(err / original.max_element().max(1e-30));
            }
        }
    }
    assert!(checked >= 50, "only {checked} normals away from the lights' horizons");
    worst
}

#[test]
fn sun_maps_yield_lights_and_diffuse_maps_none() {
    for name in ["sky", "esplanade", "studio"] {
        let x = extract(&asset(name));
        let held: f64 = x.lights.iter().map(|l| l.energy_share).sum();
        println!("{name}: {} light(s), {:.1}% of the energy; {}", x.lights.len(), 100.0 * held, x.reason);
        for l in &x.lights {
            println!(
                "    dir {:?} Ω {:.2e} sr share {:.1}%",
                l.direction.map(|c| (c * 1e3).round() / 1e3),
                l.solid_angle,
                100.0 * l.energy_share
            );
        }
        assert!(!x.lights.is_empty() && held >= 0.5, "{name}: {held}");
        let worst = conservation(&asset(name));
        println!("    energy: worst |E_res + E_lights − E| / E = {worst:.2e}");
        assert!(worst <= 1e-2, "{name}: {worst}");
    }
    for name in ["city", "venice", "apartment"] {
        let x = extract(&asset(name));
        println!("{name}: {}", x.reason);
        assert!(x.lights.is_empty(), "{name}");
        assert!(x.reason.contains("no concentrated source"));
        assert_eq!(x.residual.texels, asset(name).texels, "{name}: untouched");
    }
}

#[test]
fn hard_cases() {
    let black = EnvMap::constant(64, 32, [0.0; 3]);
    let x = extract(&black);
    assert!(x.lights.is_empty() && x.reason.contains("no energy"));
    // One 1e6 texel on a dim sky: one light carrying nearly everything.
    let (w, h) = (128u32, 64u32);
    let mut rgb = vec![[0.01f32; 3]; (w * h) as usize];
    rgb[(20 * w + 77) as usize] = [1e6, 5e5, 2e5];
    let sun = EnvMap::from_rgb("sun", w, h, &rgb).unwrap();
    let x = extract(&sun);
    assert_eq!(x.lights.len(), 1);
    assert!(x.lights[0].energy_share > 0.99);
    assert!(x.lights[0].radiance.iter().all(|c| c.is_finite() && *c > 0.0));
    let c = conservation(&sun);
    println!("1e6 texel: conservation {c:.2e}");
    assert!(c <= 1e-2, "{c}");
}
