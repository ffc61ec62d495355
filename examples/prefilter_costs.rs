//! The sector prefilter's cost and error: `env_sectors` GPU time for each
//! N and map size, and the per-texel error of the GPU maps against the f64
//! reference at random texels (relative to the texel's total irradiance E).
//!
//!     cargo run --release --example prefilter_costs [-- ENV...] [--sizes 64x32,128x64] [--sectors 1,5,15] [--shader-dir DIR]
//!
//! The first dispatch of a shader on llvmpipe also compiles it (seconds,
//! then cached by Mesa on disk): list a size twice to see the difference.

use dirocc::env::lights::extract;
use dirocc::env::{irradiance_reference, prefiltered_direction, EnvMap};
use dirocc::gpu::{Context, GpuOptions};
use dirocc::hemisphere::twin::sector_irradiance;
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::passes::env_sectors::EnvSectorsPass;
use dirocc::passes::env_tables::EnvTables;
use dirocc::passes::light_extract::{LightExtractPass, Residual};
use dirocc::passes::tables::ConeTable;
use dirocc::shaders::Shaders;

const PICKS: usize = 96;

fn list<T>(args: &[String], flag: &str, default: &str, parse: fn(&str) -> Option<T>) -> Vec<T> {
    let text = args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).map(String::as_str).unwrap_or(default);
    text.split(',').map(|s| parse(s).unwrap_or_else(|| panic!("{flag}: cannot read {s:?}"))).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes = list(&args, "--sizes", "64x32,128x64", |s| {
        let (w, h) = s.split_once('x')?;
        Some([w.parse().ok()?, h.parse().ok()?])
    });
    let sectors = list(&args, "--sectors", "1,5,15", |s| s.parse::<usize>().ok());
    let mut envs: Vec<String> = Vec::new();
    let mut skip = false;
    for a in &args {
        if skip {
            skip = false;
        } else if a.starts_with("--") {
            skip = true;
        } else {
            envs.push(a.clone());
        }
    }
    if envs.is_empty() {
        envs = vec!["sky".into(), "city".into()];
    }
    let gpu = Context::new(&GpuOptions { device: None, validate: false })?;
    // `--shader-dir DIR` times edited shaders without a rebuild (as `render --shader-dir`).
    let shaders = match args.iter().position(|a| a == "--shader-dir").and_then(|i| args.get(i + 1)) {
        Some(dir) => Shaders::from_dir(dir.into())?,
        None => Shaders::embedded(),
    };
    let pass = EnvSectorsPass::new(&gpu, &shaders)?;
    let cutter = LightExtractPass::new(&gpu, &shaders)?;
    let cones = ConeSet::new(15)?;
    println!("device {} · 15 cones · {PICKS} random texels per map", gpu.info.name);
    println!("{:<10} {:>4} {:>9} {:>12} {:>12} {:>12}", "env", "N", "map", "GPU ms", "max rel", "mean rel");
    for name in &envs {
        let path = format!("{}/assets/env/{name}.exr", env!("CARGO_MANIFEST_DIR"));
        let env = EnvMap::load_exr(std::path::Path::new(&path))?;
        // The maps the renderer's multi uses: the environment with its lights
        // cut out on the GPU (the f64 reference integrates the CPU's cut).
        let extraction = extract(&env);
        let original = EnvTables::upload(&gpu, &env)?;
        let mut cut = Residual::new(&gpu, &env, &extraction)?;
        if let Some(r) = &mut cut {
            let timing = cutter.run_once(&gpu, &original, r)?;
            let ms = timing.pass_ms("light_extract").unwrap_or(f64::NAN);
            println!("{name:<10} light_extract: {} light(s) in {ms:.1} ms", extraction.lights.len());
        }
        let env_gpu = cut.as_ref().map(|r| &r.tables).unwrap_or(&original);
        let residual = extraction.residual;
        for &n in &sectors {
            let layout = SectorLayout::new(&cones, n)?;
            let table = ConeTable::upload(&gpu, &cones, &layout)?;
            for &size in &sizes {
                let maps = pass.render_maps(&gpu, env_gpu, &table, size)?;
                let ms = maps.timing.pass_ms("env_sectors").unwrap_or(f64::NAN);
                let [w, h] = size;
                let (mut max, mut sum, mut count) = (0.0f64, 0.0, 0);
                let mut seed = 0x2545f4914f6cdd1du64;
                for _ in 0..PICKS {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    let (x, y) = ((seed % w as u64) as u32, ((seed >> 32) % h as u64) as u32);
                    let d = prefiltered_direction(w, h, x, y).as_vec3().as_dvec3();
                    let want = sector_irradiance(&residual, &cones, &layout, d);
                    let e = irradiance_reference(&residual, d).max_element().max(1e-30);
                    for s in 0..n as u32 {
                        let g = maps.texel(s, x, y);
                        for c in 0..3 {
                            let rel = (g[c] as f64 - want[s as usize][c]).abs() / e;
                            max = max.max(rel);
                            sum += rel;
                            count += 1;
                        }
                    }
                }
                println!(
                    "{name:<10} {n:>4} {:>9} {ms:>12.1} {max:>12.2e} {:>12.2e}",
                    format!("{w}x{h}"),
                    sum / count as f64
                );
            }
        }
    }
    Ok(())
}
