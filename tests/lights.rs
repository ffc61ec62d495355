//! Area-light extraction on the committed HDRIs: which maps call for it,
//! and energy conservation E(residual) + E(lights) = E(original).

mod common;

use dirocc::env::irradiance_reference;
use dirocc::env::lights::{extract, extract_up_to};
use dirocc::env::EnvMap;
use dirocc::hemisphere::twin::sector_irradiance;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::passes::env_irradiance::EnvIrradiancePass;
use dirocc::passes::env_sectors::EnvSectorsPass;
use dirocc::passes::env_tables::{EnvTables, TableData};
use dirocc::passes::light_extract::{LightExtractPass, Residual};
use dirocc::passes::tables::ConeTable;
use dirocc::shaders::Shaders;
use glam::DVec3;

/// Worst |E(residual) + E(lights) − E(original)| / E(original) over normals
/// the test does not choose (and the axes). Normals whose horizon passes
/// within a light's radius (+ one texel) are left out of that check:
/// there the cap the resolve uses and the reference's texel-centre points
/// legitimately differ (by up to 0.071 (α + texel) of the light's peak
/// irradiance, measured); that band is checked against that bound instead.
fn conservation(env: &EnvMap) -> f64 {
    conservation_of(env, &extract(env))
}

/// What `conservation` may return outside the horizon bands: measured
/// 4.7e-4 (sky), 3.2e-4 (esplanade), 1.25e-3 (studio), 1.6e-4 (one 1e6
/// texel) and 3.2e-4 (two of esplanade's lights); CPU f64 against f64, so 2×
/// the largest.
const CONSERVATION: f64 = 2.0 * 1.25e-3;

fn conservation_of(env: &EnvMap, x: &dirocc::env::lights::Extraction) -> f64 {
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
                // Measured (the five maps and the synthetic ones): at most
                // 0.071 (α + texel) of the peak beyond what the rest of the
                // sphere is held to (CONSERVATION · E); CPU f64, so 1.4×.
                assert!(
                    err <= 0.1 * (l.half_angle() + texel) * peak + CONSERVATION * original.max_element(),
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
        let x = extract(&common::env_asset(name));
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
        // Measured 53.8 % (sky), 50.4 % (esplanade), 64.7 % (studio): the
        // bound, a half, is 0.99× the lowest.
        assert!(!x.lights.is_empty() && held >= 0.5, "{name}: {held}");
        let worst = conservation(&common::env_asset(name));
        println!("    energy: worst |E_res + E_lights − E| / E = {worst:.2e}");
        assert!(worst <= CONSERVATION, "{name}: {worst}");
    }
    for name in ["city", "venice", "apartment"] {
        let x = extract(&common::env_asset(name));
        println!("{name}: {}", x.reason);
        assert!(x.lights.is_empty(), "{name}");
        assert!(x.reason.contains("no concentrated source"));
        assert_eq!(x.residual.texels, common::env_asset(name).texels, "{name}: untouched");
    }
}

/// The labels and fills the GPU cut reads say what the CPU residual holds:
/// unlabelled texels are the original's, labelled ones their light's fill.
fn assert_labels_match_residual(env: &EnvMap, x: &dirocc::env::lights::Extraction) {
    assert_eq!(x.fills.len(), x.lights.len());
    for (i, &label) in x.labels.iter().enumerate() {
        let want = match label {
            0 => env.texels[i],
            k => {
                let f = x.fills[k as usize - 1];
                [f[0], f[1], f[2], 1.0]
            }
        };
        assert_eq!(x.residual.texels[i], want, "{}: texel {i} (label {label})", env.name);
    }
}

/// `--max-lights`: the brightest lights are kept, the rest stay in the
/// residual (still conserving energy); 0 turns extraction off.
#[test]
fn max_lights_keeps_the_brightest() {
    let env = common::env_asset("esplanade");
    let all = extract(&env);
    let two = extract_up_to(&env, 2);
    assert_eq!(two.lights, all.lights[..2].to_vec());
    assert!(two.labels.iter().all(|&l| l <= 2) && two.fills.len() == 2);
    assert_labels_match_residual(&env, &all);
    assert_labels_match_residual(&env, &two);
    let worst = conservation_of(&env, &two);
    assert!(worst <= CONSERVATION, "two lights: E_res + E_lights vs E {worst:e}");
    let off = extract_up_to(&env, 0);
    assert!(off.lights.is_empty() && off.reason.contains("off"), "{}", off.reason);
    assert_eq!(off.residual.texels, env.texels);
    let held = |x: &dirocc::env::lights::Extraction| x.lights.iter().map(|l| l.energy_share).sum::<f64>();
    println!("esplanade: all {:.1}%, two {:.1}%", 100.0 * held(&all), 100.0 * held(&two));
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
    // The texel's ~1e6 over its 2.04e-3 sr against the sky's 0.01 over 4π:
    // a share of 0.9999 if the light takes the texel; 0.99 allows its fill.
    assert!(x.lights[0].energy_share > 0.99);
    assert!(x.lights[0].radiance.iter().all(|c| c.is_finite() && *c > 0.0));
    let c = conservation(&sun);
    println!("1e6 texel: conservation {c:.2e}");
    assert!(c <= CONSERVATION, "{c}");
}

/// The GPU cut (`light_extract`) against the CPU's: the residual tables it
/// writes, read by both prefilters' probes, give the f64 irradiance and
/// sector irradiance of the CPU-filled residual, and with the lights added
/// back the original's irradiance. Sun maps, plus a lone 1e6 texel.
#[test]
fn gpu_cut_matches_the_cpu_residual() {
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let cut = LightExtractPass::new(&gpu, &shaders).unwrap();
    let classic = EnvIrradiancePass::new(&gpu, &shaders).unwrap();
    let sectors = EnvSectorsPass::new(&gpu, &shaders).unwrap();
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, 5).unwrap();
    let table = ConeTable::upload(&gpu, &cones, &layout).unwrap();
    let mut normals = common::random_normals(60, 0xc07_11e);
    normals.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    normals.extend([DVec3::new(1e-3, -1.0, 0.0), DVec3::new(0.0, -1.0, 1e-5)].map(|v| v.normalize()));
    let ns: Vec<[f32; 3]> = normals.iter().map(|n| n.as_vec3().to_array()).collect();
    let f64n = |n: &[f32; 3]| DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
    let (w, h) = (128u32, 64u32);
    let mut rgb = vec![[0.01f32; 3]; (w * h) as usize];
    rgb[(20 * w + 77) as usize] = [1e6, 5e5, 2e5];
    let lone = EnvMap::from_rgb("lone 1e6 texel", w, h, &rgb).unwrap();
    // 100×50: neither side a multiple of the 16- and 4-texel blocks, so the
    // edge blocks are partial; two suns on a sky gradient.
    let (w, h) = (100u32, 50u32);
    let mut rgb: Vec<[f32; 3]> = (0..w * h).map(|i| [0.2 + 0.01 * (i / w) as f32, 0.3, 0.5]).collect();
    for (x, y, l) in [(97u32, 9u32, 4e4f32), (13, 30, 2e4)] {
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            rgb[((y + dy) * w + (x + dx) % w) as usize] = [l, 0.9 * l, 0.7 * l];
        }
    }
    let odd = EnvMap::from_rgb("100x50 two suns", w, h, &rgb).unwrap();
    for env in [common::env_asset("sky"), common::env_asset("esplanade"), common::env_asset("studio"), lone, odd] {
        let x = extract(&env);
        let original = EnvTables::upload(&gpu, &env).unwrap();
        let mut residual = Residual::new(&gpu, &env, &x).unwrap().expect("a sun map yields lights");
        let timing = cut.run_once(&gpu, &original, &mut residual).unwrap();
        assert!(timing.passes.iter().any(|p| p.name == "light_extract"), "{:?}", timing.passes);
        let tables = residual.tables.read_back(&gpu).unwrap();
        let table_error = compare_tables(&tables, &TableData::of(&x.residual), env.width as usize);
        let e_res = classic.probe(&gpu, &residual.tables, &ns).unwrap();
        let e_sec = sectors.probe(&gpu, &residual.tables, &table, &ns).unwrap();
        let (mut worst_e, mut worst_sectors, mut worst_sum) = (0.0f64, 0.0f64, 0.0f64);
        for (i, n) in ns.iter().enumerate() {
            let d = f64n(n);
            let want = irradiance_reference(&x.residual, d);
            let scale = want.max_element().max(1e-30);
            let want_sectors = sector_irradiance(&x.residual, &cones, &layout, d);
            for c in 0..3 {
                assert!(e_res[i][c].is_finite(), "{}: non-finite E at {n:?}", env.name);
                worst_e = worst_e.max((e_res[i][c] as f64 - want[c]).abs() / scale);
                for s in 0..5 {
                    assert!(e_sec[i][s][c].is_finite(), "{}: non-finite E_{s} at {n:?}", env.name);
                    worst_sectors = worst_sectors.max((e_sec[i][s][c] as f64 - want_sectors[s][c]).abs() / scale);
                }
            }
            // Away from the lights' horizons, residual + lights = original.
            // 0.05 rad: four texels of these 512×256 maps (π/256 each), where the
            // GPU cut's and the CPU cap's horizon edges part.
            if x.lights.iter().all(|l| d.dot(DVec3::from(l.direction)).abs() >= (l.half_angle() + 0.05).sin()) {
                let lights: DVec3 = x.lights.iter().map(|l| l.irradiance(d)).sum();
                let rebuilt = DVec3::new(e_res[i][0] as f64, e_res[i][1] as f64, e_res[i][2] as f64) + lights;
                let original = irradiance_reference(&env, d);
                worst_sum = worst_sum.max((rebuilt - original).abs().max_element() / original.max_element());
            }
        }
        let ms = timing.pass_ms("light_extract").unwrap_or(f64::NAN);
        println!(
            "{}: {} light(s) cut in {ms:.2} ms; tables vs CPU {table_error:.2e}; residual E vs f64 {worst_e:.2e}, \
             E_i (N=5) {worst_sectors:.2e}; E_res + E_lights vs E {worst_sum:.2e}",
            env.name,
            x.lights.len()
        );
        // Measured (2026-12-24, lavapipe) over these five maps: tables 1.33e-6,
        // residual E 1.42e-6 and E_i 1.53e-7 (relative to E's largest
        // channel), f32 against f64: bounds ≈ 7× those, for another driver's
        // f32 order. Conservation is the method's (the caps' closed form
        // against the texels they replace), not f32's: 7.06e-4 (studio), ×2.
        assert!(table_error <= 1e-5, "{}: tables {table_error:e}", env.name);
        assert!(worst_e <= 1e-5, "{}: residual E {worst_e:e}", env.name);
        assert!(worst_sectors <= 1e-6, "{}: residual E_i {worst_sectors:e}", env.name);
        assert!(worst_sum <= 1.5e-3, "{}: conservation {worst_sum:e}", env.name);
    }
    common::assert_no_validation_messages(&gpu);
}

/// Worst difference of the GPU-written tables from the CPU's, relative to
/// the size of each entry: a block's Σ L dω l per channel against its
/// length (the GPU sums in f32, the CPU in f64), its cone exactly (copied
/// geometry), each texel's L·dω per channel, and the row prefix sums.
fn compare_tables(gpu: &TableData, cpu: &TableData, w: usize) -> f64 {
    assert_eq!(gpu.blocks.len(), cpu.blocks.len());
    assert_eq!(gpu.weighted.len(), cpu.weighted.len());
    let mut worst = 0.0f64;
    for (i, (g, c)) in gpu.blocks.iter().zip(&cpu.blocks).enumerate() {
        assert_eq!(g[3], c[3], "block {i}: cone");
        for ch in 0..3 {
            let len = c[ch][..3].iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
            let diff = (0..3).map(|k| (g[ch][k] as f64 - c[ch][k] as f64).powi(2)).sum::<f64>().sqrt();
            worst = worst.max(diff / len.max(1e-30));
        }
    }
    for (g, c) in gpu.weighted.iter().zip(&cpu.weighted) {
        for ch in 0..3 {
            worst = worst.max((g[ch] as f64 - c[ch] as f64).abs() / (c[ch] as f64).abs().max(1e-30));
        }
    }
    worst.max(compare_rows(gpu, cpu, w))
}

/// The row prefix sums (env_tables.glsl), high + low, against the size of
/// each row's largest sum of the same kind; each row's flag exactly.
fn compare_rows(gpu: &TableData, cpu: &TableData, w: usize) -> f64 {
    const ENTRY: usize = dirocc::passes::env_tables::ROW_ENTRY;
    assert_eq!(gpu.rows_high.len(), cpu.rows_high.len());
    assert_eq!(gpu.rows_low.len(), cpu.rows_low.len());
    let row_len = (w + 1) * ENTRY;
    let mut worst = 0.0f64;
    for y in 0..cpu.rows_high.len() / row_len {
        let at = |x: usize, i: usize| y * row_len + x * ENTRY + i;
        assert_eq!(gpu.rows_low[at(0, 0)], cpu.rows_low[at(0, 0)], "row {y}: low-parts flag");
        let value = |t: &TableData, x: usize, i: usize| t.rows_high[at(x, i)] as f64 + t.rows_low[at(x, i)] as f64;
        for i in 0..ENTRY {
            let scale = (1..=w).map(|x| value(cpu, x, i).abs()).fold(1e-30, f64::max);
            for x in 1..=w {
                worst = worst.max((value(gpu, x, i) - value(cpu, x, i)).abs() / scale);
            }
        }
    }
    worst
}

/// One renderer under multi (N = 1) taken through sun and diffuse maps with
/// `set_env`: each frame 0 cuts the new map's lights on the GPU, and the
/// sector map the resolve reads plus the lights' irradiance gives the
/// original map's E (away from the lights' horizons); a diffuse map needs
/// neither pass.
#[test]
fn set_env_recuts_each_map() {
    use dirocc::camera::Camera;
    use dirocc::occlusion_core::CoreSettings;
    use dirocc::passes::resolve::OutputQuantity;
    use dirocc::renderer::{RenderSettings, Renderer};
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let scene = dirocc::scene::Scene::default_scene();
    let camera = Camera::framing(glam::Vec3::splat(-1.0), glam::Vec3::splat(1.0));
    let settings = RenderSettings::new([16, 16], camera, OutputQuantity::Irradiance);
    let core =
        CoreSettings { method: dirocc::occlusion::Method::Multi, sectors: 1, voxels: 32, ..CoreSettings::default() };
    let normals = common::random_normals(80, 0x5e7_e4f);
    let input: Vec<[f32; 3]> = normals.iter().map(|n| n.as_vec3().to_array()).collect();
    let mut r = Renderer::new(&gpu, &shaders, &scene, &common::env_asset("city"), core, settings).unwrap();
    for name in ["sky", "esplanade", "city", "studio", "sky"] {
        let env = common::env_asset(name);
        r.set_env(&env).unwrap();
        r.render_frame(false).unwrap();
        r.wait_all().unwrap();
        let ran: Vec<String> = r.timings.last().unwrap().passes.iter().map(|p| p.name.clone()).collect();
        let lights = r.lights().to_vec();
        assert_eq!(ran.contains(&"light_extract".to_string()), !lights.is_empty(), "{name}: {ran:?}");
        let Some(maps) = r.sample_sector_maps(&shaders, &input).unwrap() else {
            assert!(lights.is_empty(), "{name}: lights but no sector map");
            println!("{name}: no light, the classic map serves");
            continue;
        };
        let (mut worst, mut checked) = (0.0f64, 0);
        for (i, n) in normals.iter().enumerate() {
            // 0.1 rad: one texel of the 64×32 sector map (π/32), over which its
            // bilinear lookup blurs the cap's horizon edge.
            if lights.iter().any(|l| n.dot(DVec3::from(l.direction)).abs() < (l.half_angle() + 0.1).sin()) {
                continue;
            }
            let e1 = maps[i][0];
            let rebuilt = DVec3::new(e1[0] as f64, e1[1] as f64, e1[2] as f64)
                + lights.iter().map(|l| l.irradiance(*n)).sum::<DVec3>();
            let want = irradiance_reference(&env, *n);
            worst = worst.max((rebuilt - want).abs().max_element() / want.max_element());
            checked += 1;
        }
        println!("{name}: {} light(s), map + lights vs E at {checked} normals: {worst:.2e}", lights.len());
        // What is left is the 64×32 map's bilinear lookup error, measured
        // per map (2026-12-16, lavapipe): 1.36e-3 (sky), 4.88e-3
        // (esplanade), 1.93e-2 (studio, whose residual keeps the softboxes'
        // sharp-edged 8° glow). Each map is held to 1.5 × its own value: one
        // shared bound of 5e-2 let the sky's error grow 35-fold unnoticed.
        let bound = match name {
            "sky" => 1.36e-3,
            "esplanade" => 4.88e-3,
            "studio" => 1.93e-2,
            other => panic!("{other}: no measured bound"),
        } * 1.5;
        assert!(checked >= 30 && worst <= bound, "{name}: {worst:e} > {bound:e} at {checked} normals");
    }
    common::assert_no_validation_messages(&gpu);
}
