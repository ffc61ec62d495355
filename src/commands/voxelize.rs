//! `dirocc voxelize`: voxel level 0 as a NumPy array with a JSON sidecar,
//! from the GPU voxelizer or the exact CPU reference.

use crate::app::output::{check_outputs, Staged};
use crate::app::{parse_resolution, DeviceArgs};
use crate::error::{Error, Result};
use crate::gpu::{Context, GpuOptions};
use crate::passes::voxelize::VoxelizerChoice;
use crate::profile::table;
use crate::scene::Scene;
use crate::shaders::Shaders;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct VoxelizeArgs {
    /// glTF scene or `generated:N`; default: the embedded procedural scene.
    #[arg(long, value_name = "PATH|generated:N")]
    pub scene: Option<String>,
    /// Grid resolution per axis.
    #[arg(long, default_value_t = 256, value_parser = parse_resolution)]
    pub voxels: u32,
    #[arg(long, value_enum, default_value_t = VoxelizerChoice::Auto)]
    pub voxelizer: VoxelizerChoice,
    /// Output .npy; the sidecar is the same path with .json.
    #[arg(long, value_name = "FILE.npy")]
    pub out: PathBuf,
    /// Write the exact CPU reference (f64 triangle/box overlap) instead.
    #[arg(long)]
    pub reference: bool,
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

pub fn run(args: &VoxelizeArgs) -> Result<()> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("npy") {
        return Err(Error::file(&args.out, "voxel output must end in .npy"));
    }
    let sidecar_path = args.out.with_extension("json");
    check_outputs(&[("--out", &args.out), ("the --out sidecar", &sidecar_path)])?;
    let scene = match &args.scene {
        Some(p) => Scene::from_spec(p)?,
        None => Scene::default_scene(),
    };
    let grid = crate::voxel::VoxelGrid::enclosing(scene.bounds(), args.voxels).map_err(Error::Invalid)?;
    let t0 = std::time::Instant::now();
    let (occupancy, source) = if args.reference {
        let v = crate::voxel::twin::voxelize(&scene, &grid);
        println!("reference: {} triangles, {} zero-area skipped", v.triangles, v.skipped_degenerate);
        (v.occupied, "reference".to_string())
    } else {
        let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
        let v = crate::renderer::voxelizer::voxelize_on_gpu(&gpu, &Shaders::embedded(), &scene, grid, args.voxelizer)?;
        println!("{}", table(std::slice::from_ref(&v.timing)));
        if gpu.validation_enabled && gpu.validation_messages() > 0 {
            return Err(Error::Invalid(format!("validation reported {} message(s)", gpu.validation_messages())));
        }
        (v.occupancy(), format!("{:?}", v.voxelizer).to_lowercase())
    };
    let occupied = occupancy.iter().filter(|v| **v != 0).count();
    let r = grid.resolution as usize;
    let mut staged = Staged::new();
    staged.write(&args.out, |tmp| crate::npy::write_u8(tmp, [r, r, r], &occupancy).map_err(|e| e.to_string()))?;
    let sidecar = serde_json::json!({
        "origin": grid.origin, "voxel_size": grid.voxel_size, "resolution": grid.resolution,
        "voxelizer": source, "occupied": occupied, "index_order": "[z][y][x]",
    });
    staged.json(&sidecar_path, &sidecar)?;
    staged.commit()?;
    println!(
        "wrote {} ({occupied} of {} voxels occupied, {source}, {:.2} s)",
        args.out.display(),
        grid.voxel_count(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
