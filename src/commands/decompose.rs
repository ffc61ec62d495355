//! `dirocc decompose`: the error of a multi frame split by stage, written
//! as a markdown table on stdout, a JSON file and one EXR per stage.

use crate::accuracy::decompose::{decompose, DecomposeOptions};
use crate::app::output::Staged;
use crate::app::{Loaded, RenderArgs};
use crate::error::Result;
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
    /// Directory for decomposition.json, truth.exr, truth.stderr.exr and STAGE.exr (E/π).
    #[arg(long, value_name = "DIR", default_value = "out/decompose")]
    pub report: PathBuf,
    /// Scene, environment, camera, size and method settings as for `render`
    /// (the method must be multi; `--out` is not used).
    #[command(flatten)]
    pub render: RenderArgs,
}

pub fn run(args: &DecomposeArgs) -> Result<()> {
    let loaded = Loaded::new(&args.render)?;
    let opts = DecomposeOptions { spp: args.spp, seed: args.seed, cone_rays: args.cone_rays };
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
