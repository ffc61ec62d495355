//! The multi-irradiance maps: GPU prefilter against the f64 reference, the
//! partition Σ_i E_i = E, and N = 1 against the classic map.

mod common;

use dirocc::env::{irradiance_reference, prefiltered_direction};
use dirocc::hemisphere::reference::sector_irradiance;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::passes::env_irradiance::EnvIrradiancePass;
use dirocc::passes::env_sectors::{EnvSectorsPass, SECTOR_MAP_SIZE};
use dirocc::passes::env_tables::EnvTables;
use dirocc::passes::tables::ConeTable;
use dirocc::shaders::Shaders;
use glam::DVec3;

fn normals() -> Vec<[f32; 3]> {
    let mut n: Vec<DVec3> = common::random_normals(40, 0x5ec7_0125);
    n.extend([DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Y, DVec3::Z, -DVec3::Z]);
    n.extend(
        [DVec3::new(1e-3, -1.0, 0.0), DVec3::new(0.0, -1.0, 1e-5), DVec3::new(-0.02, -1.0, 0.01)]
            .map(|v| v.normalize()),
    );
    n.iter().map(|v| v.as_vec3().to_array()).collect()
}

fn d(n: &[f32; 3]) -> DVec3 {
    DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64)
}

/// Per cone (the N = K layout), then grouped for any layout.
fn group(per_cone: &[DVec3], by_cone: &SectorLayout, layout: &SectorLayout) -> Vec<DVec3> {
    let mut out = vec![DVec3::ZERO; layout.sectors];
    for (j, s) in layout.sector_of_cone.iter().enumerate() {
        out[*s as usize] += per_cone[by_cone.sector_of_cone[j] as usize];
    }
    out
}

#[test]
fn sector_prefilter_matches_f64_and_partitions_e() {
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let sectors = EnvSectorsPass::new(&gpu, &shaders).unwrap();
    let classic = EnvIrradiancePass::new(&gpu, &shaders).unwrap();
    let cones = ConeSet::new(15).unwrap();
    let by_cone = SectorLayout::new(&cones, 15).unwrap();
    let ns = normals();
    for name in ["sky", "city"] {
        let env = common::env_asset(name);
        let env_gpu = EnvTables::upload(&gpu, &env).unwrap();
        let reference: Vec<Vec<DVec3>> = ns.iter().map(|n| sector_irradiance(&env, &cones, &by_cone, d(n))).collect();
        let e_gpu = classic.probe(&gpu, &env_gpu, &ns).unwrap();
        for n_sectors in [1usize, 3, 5, 15] {
            let layout = SectorLayout::new(&cones, n_sectors).unwrap();
            let table = ConeTable::upload(&gpu, &cones, &layout).unwrap();
            let got = sectors.probe(&gpu, &env_gpu, &table, &ns).unwrap();
            let (mut worst, mut worst_sum) = (0.0f64, 0.0f64);
            for (i, n) in ns.iter().enumerate() {
                let want = group(&reference[i], &by_cone, &layout);
                let e = irradiance_reference(&env, d(n)).max_element().max(1e-30);
                let mut sum = [0.0f64; 3];
                for (s, g) in got[i].iter().enumerate() {
                    for c in 0..3 {
                        assert!(g[c].is_finite(), "{name} N={n_sectors}: non-finite E_{s} at {n:?}");
                        // Relative to E(n): a sector may be nearly dark.
                        worst = worst.max((g[c] as f64 - want[s][c]).abs() / e);
                        sum[c] += g[c] as f64;
                    }
                }
                for c in 0..3 {
                    let classic = e_gpu[i][c] as f64;
                    worst_sum = worst_sum.max((sum[c] - classic).abs() / classic.max(1e-30));
                }
            }
            println!(
                "{name} N={n_sectors:<2}: worst |E_i − ref| / E = {worst:.2e}, worst |Σ E_i − E| / E = {worst_sum:.2e}"
            );
            assert!(worst <= 1e-3, "{name} N={n_sectors}: {worst:e}");
            assert!(worst_sum <= 1e-4, "{name} N={n_sectors}: Σ E_i vs E {worst_sum:e}");
        }
    }
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn sector_maps_per_texel_match_f64() {
    let _l = common::lock();
    let gpu = common::gpu();
    let shaders = Shaders::embedded();
    let pass = EnvSectorsPass::new(&gpu, &shaders).unwrap();
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, 5).unwrap();
    let table = ConeTable::upload(&gpu, &cones, &layout).unwrap();
    let env = common::env_asset("esplanade");
    let maps = pass.render_maps(&gpu, &EnvTables::upload(&gpu, &env).unwrap(), &table, SECTOR_MAP_SIZE).unwrap();
    let [w, h] = maps.size;
    let mut rng = common::random_normals(64, 0x7e11); // reused as a source of texel picks
    let mut worst = 0.0f64;
    for r in rng.drain(..) {
        let (x, y) = (((r.x + 1.0) * 0.5 * w as f64) as u32 % w, ((r.y + 1.0) * 0.5 * h as f64) as u32 % h);
        let n = prefiltered_direction(w, h, x, y);
        let n32 = n.as_vec3().as_dvec3();
        let want = sector_irradiance(&env, &cones, &layout, n32);
        let e = irradiance_reference(&env, n32).max_element().max(1e-30);
        for s in 0..5u32 {
            let g = maps.texel(s, x, y);
            for c in 0..3 {
                worst = worst.max((g[c] as f64 - want[s as usize][c]).abs() / e);
            }
        }
    }
    let ms = maps.timing.pass_ms("env_sectors").unwrap_or(f64::NAN);
    println!("esplanade N=5 maps {w}x{h}: worst per-texel |E_i − ref| / E = {worst:.2e} (env_sectors {ms:.0} ms)");
    assert!(worst <= 1e-3, "{worst:e}");
    common::assert_no_validation_messages(&gpu);
}

#[test]
fn prefilter_command_writes_npz_tables_values_and_lights() {
    let _l = common::lock();
    let out = common::temp_path("prefilter.npz");
    let normals = common::temp_path("normals.npy");
    let rows: Vec<u8> = [[0.0f32, 1.0, 0.0], [0.6, -0.8, 0.0], [0.0, 0.0, -1.0]]
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(&normals, dirocc::npy::npy_bytes("<f4", &[3, 3], &rows)).unwrap();
    let lights = common::temp_path("lights.json");
    let args = dirocc::cli::PrefilterArgs {
        env: std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/env/city.exr"),
        sectors: 1,
        cones: 15,
        out: out.clone(),
        reference: false,
        at: Some(normals),
        lights: Some(lights.clone()),
        max_lights: dirocc::env::lights::MAX_LIGHTS,
        map_size: SECTOR_MAP_SIZE,
        gpu: dirocc::cli::DeviceArgs { device: None, validate: true },
    };
    dirocc::cli::run(dirocc::cli::Cli { command: Some(dirocc::cli::Command::Prefilter(args)) }).unwrap();
    let zip = std::fs::read(&out).unwrap();
    for name in [
        "maps.npy",
        "cone_axes.npy",
        "cone_half_angles.npy",
        "cone_weights.npy",
        "sector_of_cone.npy",
        "values.npy",
        "light_irradiance.npy",
    ] {
        assert!(zip.windows(name.len()).any(|w| w == name.as_bytes()), "{name} missing");
    }
    assert!(zip.windows(17).any(|w| w == b"'shape': (3, 2, 3".as_slice()), "values are M×(N+1)×3");
    let l: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(lights).unwrap()).unwrap();
    assert_eq!(l["lights"].as_array().unwrap().len(), 0, "city calls for no light");
    assert!(l["reason"].as_str().unwrap().contains("no concentrated source"));
}
