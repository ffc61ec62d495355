//! Voxelization cost against G-buffer cost for the same mesh, by triangle
//! count and grid resolution (GPU timestamps, medians).
//!
//!     cargo run --release --example voxelize_vs_gbuffer [-- --voxelizer emulated|hardware]
//!
//! Times hold only on the device that produced them; compare the ratios.

use dirocc::camera::Camera;
use dirocc::gpu::{Context, GpuOptions};
use dirocc::passes::resolve::OutputQuantity;
use dirocc::passes::voxelize::VoxelizerChoice;
use dirocc::profile::median;
use dirocc::renderer::voxelizer::voxelize_on_gpu;
use dirocc::renderer::{RenderSettings, Renderer};
use dirocc::scene::Scene;
use dirocc::shaders::Shaders;
use dirocc::voxel::VoxelGrid;

fn pass_ms(timings: &[dirocc::profile::FrameTiming], name: &str) -> f64 {
    median(&timings.iter().flat_map(|f| &f.passes).filter(|p| p.name == name).map(|p| p.gpu_ms).collect::<Vec<_>>())
}

fn main() -> dirocc::Result<()> {
    let choice = match std::env::args().skip_while(|a| a != "--voxelizer").nth(1).as_deref() {
        Some("hardware") => VoxelizerChoice::Hardware,
        Some("emulated") => VoxelizerChoice::Emulated,
        _ => VoxelizerChoice::Auto,
    };
    let gpu = Context::new(&GpuOptions::default())?;
    let shaders = Shaders::embedded();
    println!("device: {} ({})", gpu.info.name, gpu.info.driver_info);
    println!(
        "{:>9} {:>10} {:>5} {:>12} {:>12} {:>8} {:>10}",
        "triangles", "gbuffer", "R", "voxelize", "voxel_mips", "vox/gb", "voxelizer"
    );
    for n in [10_000usize, 100_000, 267_000, 1_000_000] {
        let scene = Scene::from_spec(&format!("generated:{n}"))?;
        let b = scene.bounds();
        let settings = RenderSettings::new([1280, 720], Camera::framing(b.min, b.max), OutputQuantity::Radiance);
        let mut r = Renderer::new(
            &gpu,
            &shaders,
            &scene,
            &dirocc::env::EnvMap::constant(64, 32, [1.0; 3]),
            Default::default(),
            settings,
        )?;
        for _ in 0..7 {
            r.render_frame(false)?;
        }
        r.wait_all()?;
        let gbuffer = pass_ms(&r.timings[2..], "gbuffer");
        for res in [128u32, 256] {
            let grid = VoxelGrid::enclosing(scene.bounds(), res).map_err(dirocc::Error::Invalid)?;
            let runs: Vec<_> =
                (0..3).map(|_| voxelize_on_gpu(&gpu, &shaders, &scene, grid, choice)).collect::<dirocc::Result<_>>()?;
            let timings: Vec<_> = runs.iter().map(|v| v.timing.clone()).collect();
            let (vox, mips) = (pass_ms(&timings, "voxelize"), pass_ms(&timings, "voxel_mips"));
            println!(
                "{:>9} {:>8.2}ms {:>5} {:>10.2}ms {:>10.2}ms {:>8.2} {:>10}",
                r.triangles(),
                gbuffer,
                res,
                vox,
                mips,
                vox / gbuffer,
                format!("{:?}", runs[0].voxelizer).to_lowercase()
            );
        }
    }
    Ok(())
}
