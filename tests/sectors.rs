//! The multi-irradiance maps: GPU prefilter against the f64 reference, the
//! partition Σ_i E_i = E, and N = 1 against the classic map.

mod common;

use dirocc::env::{irradiance_reference, prefiltered_direction};
use dirocc::hemisphere::twin::{sector_irradiance, sector_irradiance_turned};
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::passes::env_irradiance::EnvIrradiancePass;
use dirocc::passes::env_sectors::{EnvSectorsPass, SECTOR_MAP_SIZE};
use dirocc::passes::env_tables::EnvTables;
use dirocc::passes::tables::ConeTable;
use dirocc::shaders::Shaders;
use glam::DVec3;

/// The sector prefilter against f64, relative to E (see the measurements at its uses).
const SECTOR_BOUND: f64 = 2e-6;
/// The same for a turned map. Measured (2026-12-24, lavapipe) 2.2e-6 for the
/// classic map and 8.4e-6 for E_i at N = 5 and 15, against 2e-7 unturned: the
/// frame turned in f32 moves a sector border by ~1e-7 rad, enough for a
/// texel centre that close to change sides (one dim texel is ~1e-5 of E).
/// About 4× that.
const TURNED_BOUND: f64 = 3e-5;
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

/// The two prefilters' probes and the 15-cone set, one sector per cone.
struct Probes {
    gpu: dirocc::gpu::Gpu,
    sectors: EnvSectorsPass,
    classic: EnvIrradiancePass,
    cones: ConeSet,
    by_cone: SectorLayout,
}

impl Probes {
    fn new() -> Probes {
        let gpu = common::gpu();
        let shaders = Shaders::embedded();
        let cones = ConeSet::new(15).unwrap();
        Probes {
            sectors: EnvSectorsPass::new(&gpu, &shaders).unwrap(),
            classic: EnvIrradiancePass::new(&gpu, &shaders).unwrap(),
            by_cone: SectorLayout::new(&cones, 15).unwrap(),
            cones,
            gpu,
        }
    }
}

#[test]
fn sector_prefilter_matches_f64_and_partitions_e() {
    let _l = common::lock();
    let Probes { gpu, sectors, classic, cones, by_cone } = Probes::new();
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
            // Measured (2026-12-24, lavapipe) at most 2.3e-7 of E for E_i
            // (sky, N = 1) and 2.25e-6 for Σ E_i against the classic map (city
            // N = 5: the classic map's own f32 error, 2e-6, included): bounds
            // about 8× those, for another driver's f32 order.
            assert!(worst <= SECTOR_BOUND, "{name} N={n_sectors}: {worst:e}");
            assert!(worst_sum <= 1.5e-5, "{name} N={n_sectors}: Σ E_i vs E {worst_sum:e}");
        }
    }
    common::assert_no_validation_messages(&gpu);
}

/// A map turned into the world (`EnvTables::world_from_map`, set by
/// `OcclusionCore::set_environment_rotation`): the GPU turns each world
/// frame into the map, the f64 twin turns every texel into the world
/// (`sector_irradiance_turned`); the classic prefilter against E at the
/// turned-back normal. A rotation about no axis of the map, on a map with
/// a sun (esplanade), at every probe normal.
#[test]
fn a_turned_map_prefilters_as_its_texels_turned_into_the_world() {
    let _l = common::lock();
    let Probes { gpu, sectors, classic, cones, by_cone } = Probes::new();
    let ns = normals();
    let env = common::env_asset("esplanade");
    let turn = glam::Mat3::from_axis_angle(glam::Vec3::new(0.3, 1.0, -0.4).normalize(), 1.1);
    let mut tables = EnvTables::upload(&gpu, &env).unwrap();
    tables.world_from_map = turn;
    let r = turn.as_dmat3();
    let reference: Vec<Vec<DVec3>> =
        ns.iter().map(|n| sector_irradiance_turned(&env, &cones, &by_cone, d(n), r)).collect();
    let e_gpu = classic.probe(&gpu, &tables, &ns).unwrap();
    let mut worst_classic = 0.0f64;
    for (i, n) in ns.iter().enumerate() {
        let want = irradiance_reference(&env, r.transpose() * d(n));
        for c in 0..3 {
            worst_classic = worst_classic.max((e_gpu[i][c] as f64 - want[c]).abs() / want.max_element().max(1e-30));
        }
    }
    println!("turned esplanade: classic worst |E − ref| / E = {worst_classic:.2e}");
    assert!(worst_classic <= TURNED_BOUND, "classic: {worst_classic:e}");
    for n_sectors in [5usize, 15] {
        let layout = SectorLayout::new(&cones, n_sectors).unwrap();
        let table = ConeTable::upload(&gpu, &cones, &layout).unwrap();
        let got = sectors.probe(&gpu, &tables, &table, &ns).unwrap();
        let mut worst = 0.0f64;
        for (i, n) in ns.iter().enumerate() {
            let want = group(&reference[i], &by_cone, &layout);
            let e = irradiance_reference(&env, r.transpose() * d(n)).max_element().max(1e-30);
            for (s, g) in got[i].iter().enumerate() {
                for c in 0..3 {
                    assert!(g[c].is_finite(), "N={n_sectors}: non-finite E_{s} at {n:?}");
                    worst = worst.max((g[c] as f64 - want[s][c]).abs() / e);
                }
            }
        }
        println!("turned esplanade N={n_sectors:<2}: worst |E_i − ref| / E = {worst:.2e}");
        assert!(worst <= TURNED_BOUND, "N={n_sectors}: {worst:e}");
    }
    common::assert_no_validation_messages(&gpu);
}

/// A map whose row prefix tables would not fit one storage binding is
/// refused by name before anything is allocated; one just inside fits.
/// Run on every device: the refusal at the device's own edge, and the
/// fitting side at the edge where its tables are at most `MAX_UPLOADED`
/// columns wide (on a device that binds more, at that width).
#[test]
fn an_environment_too_large_for_the_row_tables_is_refused_by_name() {
    let _l = common::lock();
    let gpu = common::gpu();
    let limit = gpu.info.max_storage_buffer_range as u64;
    // Each table holds 9 floats per texel boundary: (w + 1)·h·36 bytes.
    let fits = |w: u32| (w as u64 + 1) * (w as u64 / 2) * 36 <= limit;
    let mut w = 512u32;
    while fits(w + 2) {
        w += 2;
    }
    // The smallest refused map at this device's limit, checked everywhere:
    // at 4 GiB (a desktop GPU's binding range) its texels take 1.9 GB, but
    // they are zeros from a zeroed allocation that the check never reads,
    // so they cost address space, not memory (the refusal comes before
    // any table is built).
    let (bw, bh) = (w + 2, w / 2 + 1);
    let big = dirocc::env::EnvMap {
        name: "edge".into(),
        width: bw,
        height: bh,
        texels: vec![[0.0; 4]; bw as usize * bh as usize],
        clamp: Default::default(),
    };
    let err = EnvTables::upload(&gpu, &big).err().expect("refused").to_string();
    println!("{bw}x{bh}: {err}");
    assert!(err.contains(&format!("{bw}x{bh}")) && err.contains("row prefix sums"), "{err}");
    // The largest that fits, uploaded for real (its tables are allocated
    // and filled): at the edge up to 4096 columns, two 302 MB tables;
    // lavapipe's 128 MiB puts its edge at 2730.
    const MAX_UPLOADED: u32 = 4096;
    let tried = w.min(MAX_UPLOADED);
    if tried < w {
        println!(
            "{}: binds {limit} bytes, so the largest map that fits is {w} columns wide; uploading {tried} instead",
            gpu.info.name
        );
    }
    let inside = dirocc::env::EnvMap::constant(tried, tried / 2, [1.0; 3]);
    assert!(EnvTables::upload(&gpu, &inside).is_ok(), "{tried}x{} (edge {w})", tried / 2);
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
    for (i, t) in maps.texels.iter().enumerate() {
        assert!(t.iter().all(|v| v.is_finite()), "map texel {i} is {t:?}");
    }
    let mut rng = common::random_normals(64, 0x7e11); // reused as a source of texel picks
    let mut picks: Vec<(u32, u32)> = rng
        .drain(..)
        .map(|r| (((r.x + 1.0) * 0.5 * w as f64) as u32 % w, ((r.y + 1.0) * 0.5 * h as f64) as u32 % h))
        .collect();
    // Every texel of both pole rows: one workgroup computes each row.
    picks.extend((0..w).flat_map(|x| [(x, 0), (x, h - 1)]));
    let mut worst = 0.0f64;
    for (x, y) in picks {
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
    // As above (measured 2.6e-7).
    assert!(worst <= SECTOR_BOUND, "{worst:e}");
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
    let args = dirocc::commands::prefilter::PrefilterArgs {
        env: std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/env/city.exr"),
        sectors: 1,
        cones: 15,
        out: out.clone(),
        reference: false,
        at: Some(normals),
        lights: Some(lights.clone()),
        max_lights: dirocc::env::lights::MAX_LIGHTS,
        map_size: SECTOR_MAP_SIZE,
        gpu: dirocc::app::DeviceArgs { device: None, validate: true },
    };
    dirocc::commands::run(dirocc::commands::Cli { command: Some(dirocc::commands::Command::Prefilter(args)) }).unwrap();
    // The archive read as a zip (central directory, local headers, CRCs),
    // each entry as a .npy (dtype, shape, data size): searching the bytes
    // for the names would pass an archive numpy cannot open.
    let entries = read_npz(&std::fs::read(&out).unwrap());
    let names: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
    let (w, h) = (SECTOR_MAP_SIZE[0] as usize, SECTOR_MAP_SIZE[1] as usize);
    let expected: [(&str, &str, Vec<usize>); 7] = [
        ("maps.npy", "<f4", vec![1, h, w, 3]),
        ("cone_axes.npy", "<f4", vec![15, 3]),
        ("cone_half_angles.npy", "<f4", vec![15]),
        ("cone_weights.npy", "<f4", vec![15]),
        ("sector_of_cone.npy", "<u4", vec![15]),
        ("values.npy", "<f4", vec![3, 2, 3]), // M normals × (N + 1) × RGB
        ("light_irradiance.npy", "<f4", vec![3, 3]),
    ];
    assert_eq!(names, expected.iter().map(|e| e.0).collect::<Vec<_>>(), "entries, in order");
    for (entry, (name, descr, shape)) in entries.iter().zip(&expected) {
        assert_eq!((entry.descr.as_str(), &entry.shape), (*descr, shape), "{name}");
    }
    let weights: f32 = entries[3].data.chunks(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).sum();
    // 15 f32 weights summed: at most 15 roundings of ½ ulp(π) = 1.2e-7 each,
    // 1.8e-6, plus each weight's own (below π/15 in ulp); 1e-5 is 5.6×.
    assert!((weights - std::f32::consts::PI).abs() < 1e-5, "Σ cone_weights = {weights}, not π");
    let l: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(lights).unwrap()).unwrap();
    assert_eq!(l["lights"].as_array().unwrap().len(), 0, "city calls for no light");
    assert!(l["reason"].as_str().unwrap().contains("no concentrated source"));
}

/// One `.npy` entry of an `.npz`: its zip name, dtype, shape and data.
struct NpzEntry {
    name: String,
    descr: String,
    shape: Vec<usize>,
    data: Vec<u8>,
}

fn u16_at(b: &[u8], at: usize) -> usize {
    u16::from_le_bytes([b[at], b[at + 1]]) as usize
}

fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize
}

/// Reads a stored (uncompressed) zip the way an unzip tool does: the end
/// record, the central directory, each entry's local header and CRC-32;
/// then parses each entry as a .npy.
fn read_npz(zip: &[u8]) -> Vec<NpzEntry> {
    let end = (0..=zip.len() - 22).rev().find(|&i| u32_at(zip, i) == 0x0605_4b50).expect("an end of central directory");
    let (count, mut at) = (u16_at(zip, end + 10), u32_at(zip, end + 16));
    assert_eq!(at + u32_at(zip, end + 12), end, "the central directory ends where the end record starts");
    (0..count)
        .map(|_| {
            assert_eq!(u32_at(zip, at), 0x0201_4b50, "central directory entry at {at}");
            let (method, crc, size) = (u16_at(zip, at + 10), u32_at(zip, at + 16) as u32, u32_at(zip, at + 20));
            assert_eq!((method, size), (0, u32_at(zip, at + 24)), "stored, as numpy.savez writes");
            let name_len = u16_at(zip, at + 28);
            let name = String::from_utf8(zip[at + 46..at + 46 + name_len].to_vec()).unwrap();
            let local = u32_at(zip, at + 42);
            assert_eq!(u32_at(zip, local), 0x0403_4b50, "{name}: local header");
            assert_eq!(&zip[local + 30..local + 30 + u16_at(zip, local + 26)], name.as_bytes(), "{name}: local name");
            let start = local + 30 + u16_at(zip, local + 26) + u16_at(zip, local + 28);
            let data = &zip[start..start + size];
            assert_eq!(crc32fast::hash(data), crc, "{name}: CRC-32");
            at += 46 + name_len + u16_at(zip, at + 30) + u16_at(zip, at + 32);
            parse_npy(name, data)
        })
        .collect()
}

/// A .npy (format 1.0): dtype and shape from the header dictionary, and a
/// data size that matches them.
fn parse_npy(name: String, bytes: &[u8]) -> NpzEntry {
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "{name}: .npy 1.0 magic");
    let header_len = u16_at(bytes, 8);
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert_eq!((10 + header_len) % 64, 0, "{name}: header padded to 64 bytes");
    let field = |key: &str, open: char, close: char| {
        let rest = header.split(&format!("'{key}': ")).nth(1).unwrap_or_else(|| panic!("{name}: no {key}"));
        rest.strip_prefix(open).and_then(|r| r.split(close).next()).unwrap().to_string()
    };
    let descr = field("descr", '\'', '\'');
    let shape: Vec<usize> = field("shape", '(', ')')
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .map(|d| d.parse().unwrap())
        .collect();
    assert!(header.contains("'fortran_order': False"), "{name}: C order");
    let data = bytes[10 + header_len..].to_vec();
    assert_eq!(data.len(), shape.iter().product::<usize>() * 4, "{name}: data size for {shape:?} of 4-byte {descr}");
    NpzEntry { name, descr, shape, data }
}
