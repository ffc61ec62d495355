//! `dirocc decompose`: the error of a multi frame split by stage, written
//! as a markdown table on stdout, a JSON file and one EXR per stage.

use crate::accuracy::decompose::{decompose, DecomposeOptions, SPECULAR_ROUGHNESS, STAGES};
use crate::app::output::{check_outputs, Staged};
use crate::app::{Loaded, RenderArgs};
use crate::error::{Error, Result};
use crate::occlusion::Method;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct DecomposeArgs {
    /// Samples per pixel of the truth (one environment and one cosine ray each).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: u32,
    /// Rays per cone and per light for the cone and voxel oracles.
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub cone_rays: u32,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave out the ao and bent-normal frames that are otherwise rendered
    /// at the same settings and scored against the same truth.
    #[arg(long)]
    pub no_baselines: bool,
    /// GGX roughnesses at which specular occlusion is scored: the sector
    /// estimator and the bent-cone baseline against the traced lobe
    /// visibility (comma-separated, each in 0..=1).
    #[arg(long, value_delimiter = ',', default_values_t = SPECULAR_ROUGHNESS, value_parser = roughness)]
    pub specular_roughness: Vec<f64>,
    /// Lobe directions per pixel and roughness of the specular truth.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub specular_spp: u32,
    /// Leave out specular occlusion.
    #[arg(long)]
    pub no_specular: bool,
    /// Directory for decomposition.json, truth.exr, truth.stderr.exr and STAGE.exr (E/π).
    #[arg(long, value_name = "DIR", default_value = "out/decompose")]
    pub report: PathBuf,
    /// Scene, environment, camera, size and method settings as for `render`
    /// (the method must be multi; `--out` is not used).
    #[command(flatten)]
    pub render: RenderArgs,
}

pub fn run(args: &DecomposeArgs) -> Result<()> {
    check_report(&args.report)?;
    let loaded = Loaded::new(&args.render)?;
    let baselines = if args.no_baselines { vec![] } else { vec![Method::Ao, Method::BentNormal] };
    let specular_roughness = if args.no_specular { vec![] } else { args.specular_roughness.clone() };
    let opts = DecomposeOptions {
        spp: args.spp,
        seed: args.seed,
        cone_rays: args.cone_rays,
        baselines,
        specular_roughness,
        specular_spp: args.specular_spp,
    };
    let d = decompose(&loaded, &args.render, &opts)?;
    let (w, h) = (d.truth.width, d.truth.height);
    let mut staged = Staged::new();
    staged.exr_rgba(&args.report.join("truth.exr"), w, h, &d.truth.mean)?;
    staged.exr_rgba(&args.report.join("truth.stderr.exr"), w, h, &d.truth.stderr)?;
    for s in &d.stages {
        staged.exr_rgba(&args.report.join(format!("{}.exr", s.name)), w, h, &s.image)?;
    }
    let mut json = d.json();
    json["scene"] = loaded.scene_name.clone().into();
    json["env"] = loaded.env.name.clone().into();
    json["width"] = w.into();
    json["height"] = h.into();
    json["spp"] = args.spp.into();
    json["cone_rays"] = args.cone_rays.into();
    json["sectors"] = args.render.core.sectors.into();
    json["cones"] = args.render.core.cones.into();
    json["trace_scale"] = args.render.frame.trace_scale.into();
    staged.json(&args.report.join("decomposition.json"), &json)?;
    staged.commit()?;
    println!(
        "{} under {} at {w}x{h}, multi N = {}, {} light(s):\n",
        loaded.scene_name, loaded.env.name, args.render.core.sectors, d.lights
    );
    println!("{}", d.table());
    if !d.specular.is_empty() {
        println!("specular occlusion (rRMSE, bias) against the traced lobe visibility:\n");
        println!("{}", d.specular_table());
    }
    println!(
        "{:.1} s in all; {} rays in {:.1} s ({:.2} Mrays/s); wrote {}",
        d.seconds,
        d.truth.rays,
        d.truth.seconds,
        d.truth.rays_per_second() / 1e6,
        args.report.display()
    );
    Ok(())
}

fn roughness(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(r) if (0.0..=1.0).contains(&r) => Ok(r),
        _ => Err(format!("{s:?}: a roughness is a number in 0..=1")),
    }
}

/// `--report` is a folder this run can write its files into, checked before
/// the truth is traced (a file or a read-only place used to fail only after
/// it). The folder is made here if it is missing.
fn check_report(dir: &std::path::Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::file(dir, "--report names a file; give a folder for the decomposition's files"));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("--report: cannot make the folder: {e}")))?;
    let probe = dir.join(format!(".dirocc-write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| Error::file(dir, format!("--report: cannot write in the folder: {e}")))?;
    std::fs::remove_file(&probe).ok();
    let names: Vec<PathBuf> = ["truth", "truth.stderr"]
        .into_iter()
        .chain(STAGES.iter().map(|(name, _)| *name))
        .map(|n| dir.join(format!("{n}.exr")))
        .chain([dir.join("decomposition.json")])
        .collect();
    let outputs: Vec<(&str, &std::path::Path)> = names.iter().map(|p| ("--report", p.as_path())).collect();
    check_outputs(&outputs)
}

#[cfg(test)]
mod tests {
    /// A file as `--report`, or a folder it cannot write, is refused up front.
    #[test]
    fn the_report_folder_is_checked_first() {
        let base = std::env::temp_dir().join(format!("dirocc-report-{}", std::process::id()));
        std::fs::create_dir_all(&base).unwrap();
        let file = base.join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let err = super::check_report(&file).unwrap_err().to_string();
        assert!(err.contains("names a file"), "{err}");
        let under_file = file.join("sub");
        assert!(super::check_report(&under_file).unwrap_err().to_string().contains("--report"));
        super::check_report(&base.join("fine")).unwrap();
        std::fs::remove_dir_all(&base).ok();
    }
}
