//! `dirocc prefilter`: the multi-irradiance maps and their tables as a
//! NumPy .npz, so anyone can check them against their own integration.

use crate::app::output::Staged;
use crate::app::{parse_max_lights, parse_size, DeviceArgs};
use crate::env::lights::{extract_up_to, Extraction};
use crate::env::{prefiltered_direction, EnvMap};
use crate::error::{Error, Result};
use crate::gpu::{Context, Gpu, GpuOptions};
use crate::hemisphere::twin::sector_irradiance;
use crate::hemisphere::{ConeSet, SectorLayout};
use crate::npy::{npy_bytes, read_f32_rows3, write_npz};
use crate::passes::env_irradiance::EnvIrradiancePass;
use crate::passes::env_sectors::{check_map_size, EnvSectorsPass, SectorMaps};
use crate::passes::env_tables::EnvTables;
use crate::passes::light_extract::{LightExtractPass, Residual};
use crate::passes::probe::{PrefilteredLookup, TilesLookup};
use crate::passes::tables::ConeTable;
use crate::shaders::Shaders;
use clap::Args;
use glam::DVec3;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct PrefilterArgs {
    /// Lat-long OpenEXR environment.
    #[arg(long, value_name = "PATH")]
    pub env: PathBuf,
    #[arg(long, default_value_t = 5)]
    pub sectors: usize,
    #[arg(long, default_value_t = 15)]
    pub cones: usize,
    /// Output .npz: `maps` (N×H×W×3), `cone_axes` (K×3, local frame z = n),
    /// `cone_half_angles`, `cone_weights`, `sector_of_cone` (K).
    #[arg(long, value_name = "FILE.npz")]
    pub out: PathBuf,
    /// Write the f64 CPU maps instead of the GPU ones.
    #[arg(long)]
    pub reference: bool,
    /// M×3 float32 world normals: also write `values` (M×(N+1)×3: E of the
    /// original map, then E_1..E_N) and `light_irradiance` (M×3), sampled
    /// from the GPU maps the way the resolve samples them.
    #[arg(long, value_name = "NORMALS.npy")]
    pub at: Option<PathBuf>,
    /// Write the extracted lights as JSON (an empty list, with the reason, if none).
    #[arg(long, value_name = "FILE.json")]
    pub lights: Option<PathBuf>,
    /// Most lights extracted from a map that calls for it (0..=8, 0 = off);
    /// each adds one cone per trace pixel.
    #[arg(long = "max-lights", value_name = "L", default_value_t = crate::env::lights::MAX_LIGHTS, value_parser = parse_max_lights)]
    pub max_lights: usize,
    /// Size of each sector map (lat-long, pole-aligned rows).
    #[arg(long = "sector-map", value_name = "WxH", default_value = "64x32", value_parser = parse_size)]
    pub map_size: [u32; 2],
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

fn f32_bytes(v: impl IntoIterator<Item = f64>) -> Vec<u8> {
    v.into_iter().flat_map(|x| (x as f32).to_le_bytes()).collect()
}

/// The `--at` normals, each finite and long enough to normalize: a NaN or
/// zero normal used to be sampled as if it were a direction.
fn read_normals(path: &std::path::Path) -> Result<Vec<[f32; 3]>> {
    let normals = read_f32_rows3(path).map_err(|e| Error::file(path, e))?;
    if let Some((i, n)) = normals.iter().enumerate().find(|(_, n)| glam::Vec3::from(**n).try_normalize().is_none()) {
        let what =
            if n.iter().all(|c| c.is_finite()) { "is zero (or too short to normalize)" } else { "is not finite" };
        return Err(Error::file(path, format!("--at row {i}: the normal {n:?} {what}")));
    }
    Ok(normals)
}

pub fn run(args: &PrefilterArgs) -> Result<()> {
    check_paths(args)?;
    let env = EnvMap::load_exr(&args.env)?;
    let cones = ConeSet::new(args.cones).map_err(Error::Invalid)?;
    let layout = SectorLayout::new(&cones, args.sectors).map_err(Error::Invalid)?;
    let at = match &args.at {
        Some(p) => Some(read_normals(p)?),
        None => None,
    };
    let extraction = extract_up_to(&env, args.max_lights);
    println!("lights: {}", extraction.reason);
    let (n, k) = (layout.sectors, cones.len());
    check_map_size(args.map_size)?;
    let [w, h] = args.map_size;

    let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
    let shaders = Shaders::embedded();
    let sectors = EnvSectorsPass::new(&gpu, &shaders)?;
    let table = ConeTable::upload(&gpu, &cones, &layout)?;
    let original = EnvTables::upload(&gpu, &env)?;
    // The maps integrate the residual, cut on the GPU as the renderer does.
    let mut residual = Residual::new(&gpu, &env, &extraction)?;
    if let Some(r) = &mut residual {
        let timing = LightExtractPass::new(&gpu, &shaders)?.run_once(&gpu, &original, r)?;
        let ms = timing.pass_ms("light_extract").unwrap_or(0.0);
        println!("light_extract: {} light(s) cut in {ms:.1} ms (GPU)", extraction.lights.len());
    }
    let integrated = residual.as_ref().map(|r| &r.tables).unwrap_or(&original);
    let maps = sectors.render_maps(&gpu, integrated, &table, args.map_size)?;
    let ms = maps.timing.pass_ms("env_sectors").unwrap_or(0.0);
    println!("env_sectors: {n} maps of {w}x{h} in {ms:.1} ms (GPU)");

    let map_values = if args.reference {
        cpu_map_values(&extraction, &cones, &layout, args.map_size)
    } else {
        maps.texels.iter().flat_map(|t| [t[0] as f64, t[1] as f64, t[2] as f64]).collect()
    };
    let mut entries = table_entries(&cones, &layout, args.map_size, map_values);
    if let Some(normals) = &at {
        entries.extend(sampled_entries(&gpu, &shaders, &original, &maps, &extraction, normals)?);
    }
    if gpu.validation_enabled && gpu.validation_messages() > 0 {
        return Err(Error::Invalid(format!("validation reported {} message(s)", gpu.validation_messages())));
    }
    let mut staged = Staged::new();
    staged.write(&args.out, |tmp| write_npz(tmp, &entries).map_err(|e| e.to_string()))?;
    if let Some(p) = &args.lights {
        staged.json(p, &serde_json::json!({ "lights": extraction.lights, "reason": extraction.reason }))?;
    }
    staged.commit()?;
    println!(
        "wrote {} ({} maps, {} cones{})",
        args.out.display(),
        n,
        k,
        if args.reference { ", f64 reference" } else { "" }
    );
    Ok(())
}

/// Refuses an output that is not .npz, or outputs that clash, before any work.
fn check_paths(args: &PrefilterArgs) -> Result<()> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("npz") {
        return Err(Error::file(&args.out, "prefilter output must end in .npz"));
    }
    let mut outputs = vec![("--out", args.out.as_path())];
    outputs.extend(args.lights.as_deref().map(|p| ("--lights", p)));
    crate::app::output::check_outputs(&outputs)
}

/// The f64 CPU sector maps of the residual (`--reference`), as
/// maps[s][y][x][c].
fn cpu_map_values(extraction: &Extraction, cones: &ConeSet, layout: &SectorLayout, [w, h]: [u32; 2]) -> Vec<f64> {
    let n = layout.sectors;
    let mut cpu = vec![DVec3::ZERO; n * (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let e = sector_irradiance(&extraction.residual, cones, layout, prefiltered_direction(w, h, x, y));
            for (s, v) in e.iter().enumerate() {
                cpu[(s * h as usize + y as usize) * w as usize + x as usize] = *v;
            }
        }
    }
    cpu.iter().flat_map(|v| [v.x, v.y, v.z]).collect()
}

/// The .npz entries every run writes: the maps and the cone tables.
fn table_entries(
    cones: &ConeSet,
    layout: &SectorLayout,
    [w, h]: [u32; 2],
    map_values: Vec<f64>,
) -> Vec<(&'static str, Vec<u8>)> {
    let (n, k) = (layout.sectors, cones.len());
    vec![
        ("maps", npy_bytes("<f4", &[n, h as usize, w as usize, 3], &f32_bytes(map_values))),
        ("cone_axes", npy_bytes("<f4", &[k, 3], &f32_bytes(cones.axes.iter().flat_map(|a| [a.x, a.y, a.z])))),
        ("cone_half_angles", npy_bytes("<f4", &[k], &f32_bytes(cones.half_angles.iter().copied()))),
        ("cone_weights", npy_bytes("<f4", &[k], &f32_bytes(cones.weights.iter().copied()))),
        (
            "sector_of_cone",
            npy_bytes("<u4", &[k], &layout.sector_of_cone.iter().flat_map(|s| s.to_le_bytes()).collect::<Vec<u8>>()),
        ),
    ]
}

/// `--at`'s entries: per normal, E of the original map then E_1..E_N sampled
/// from the GPU maps as the resolve samples them (`values`), and the
/// lights' unoccluded irradiance (`light_irradiance`).
fn sampled_entries(
    gpu: &Gpu,
    shaders: &Shaders,
    original: &EnvTables,
    maps: &SectorMaps,
    extraction: &Extraction,
    normals: &[[f32; 3]],
) -> Result<[(&'static str, Vec<u8>); 2]> {
    let n = maps.sectors as usize;
    let classic = EnvIrradiancePass::new(gpu, shaders)?;
    let classic_map = classic.render_map(gpu, original)?;
    let e = PrefilteredLookup::new(gpu, shaders)?.sample(gpu, &classic_map, normals)?;
    let parts = TilesLookup::new(gpu, shaders)?.sample(gpu, &maps.image, n as u32, normals)?;
    let mut values = Vec::new();
    let mut lights = Vec::new();
    for (i, nrm) in normals.iter().enumerate() {
        values.extend(e[i].iter().map(|c| *c as f64));
        values.extend(parts[i].iter().flatten().map(|c| *c as f64));
        let d = DVec3::new(nrm[0] as f64, nrm[1] as f64, nrm[2] as f64);
        let l: DVec3 = extraction.lights.iter().map(|l| l.irradiance(d)).sum();
        lights.extend([l.x, l.y, l.z]);
    }
    Ok([
        ("values", npy_bytes("<f4", &[normals.len(), n + 1, 3], &f32_bytes(values))),
        ("light_irradiance", npy_bytes("<f4", &[normals.len(), 3], &f32_bytes(lights))),
    ])
}
