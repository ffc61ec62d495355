//! What the anisotropic voxel pyramid costs beside the isotropic one, in
//! one run: `voxel_mips` (GPU median over repeated builds of the same
//! level 0) and `cone_trace` (median over steady frames of the same scene,
//! camera and method), with their ratios and each pyramid's memory.
//!
//!     cargo run --release --example pyramid_costs -- --scene generated:267000 --frames 6 \
//!         [--method ao] [--builds 5] [--width 1280 --height 720]
//!
//! Every `dirocc render` flag is accepted; `--voxel-mips` and
//! `--cone-density` are set per column (each pyramid at its default density).
//! Frame medians skip frame 0, which also voxelizes and prefilters.

use clap::Parser;
use dirocc::app::{Loaded, RenderArgs};
use dirocc::passes::voxel_mips::DIRECTIONAL_FORMAT;
use dirocc::passes::voxelize::COVERAGE_FORMAT;
use dirocc::profile::median;
use dirocc::renderer::voxelizer::{directional_on_gpu, voxelize_on_gpu};
use dirocc::voxel::{directional::voxel_depth, VoxelGrid, VoxelMips};

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    render: RenderArgs,
    /// Builds of each pyramid's levels above 0 to take the median of.
    #[arg(long, default_value_t = 5)]
    builds: usize,
}

/// Bytes of a pyramid's images at grid `g`, the voxelizer's face coverage
/// (which either pyramid's voxelizer writes) included.
fn memory(mips: VoxelMips, g: &VoxelGrid) -> f64 {
    let levels = |r0: u64, count: u32, texel: u64| (0..count).map(|k| (r0 >> k).max(1).pow(3) * texel).sum::<u64>();
    let r = g.resolution as u64;
    assert_eq!(COVERAGE_FORMAT, dirocc::gpu::vk::Format::R32_UINT);
    let coverage = r.pow(3) * 4;
    let bytes = match mips {
        VoxelMips::Isotropic => levels(r, g.mip_levels(), 1),
        VoxelMips::Anisotropic => {
            assert_eq!(DIRECTIONAL_FORMAT, dirocc::gpu::vk::Format::R16G16B16A16_SFLOAT);
            r.pow(3) + levels(r, g.mip_levels(), 8)
        }
    };
    (bytes + coverage) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = Args::parse();
    if args.render.frames < 2 {
        return Err("--frames must be at least 2 (frame 0 also voxelizes and prefilters)".into());
    }
    let loaded = Loaded::new(&args.render)?;
    let grid = VoxelGrid::enclosing(loaded.scene.bounds(), args.render.core.voxels)?;
    // voxel_mips alone, on one level 0, alternating the pyramids.
    let (mut iso, mut aniso) = (Vec::new(), Vec::new());
    let depth = voxel_depth(dirocc::occlusion::TraceParams::default_for(VoxelMips::Anisotropic).density);
    for _ in 0..args.builds {
        let v = voxelize_on_gpu(&loaded.gpu, &loaded.shaders, &loaded.scene, grid, args.render.core.voxelizer)?;
        iso.extend(v.timing.pass_ms("voxel_mips"));
        let (_, t) = directional_on_gpu(&loaded.gpu, &loaded.shaders, &v.occupancy(), grid.resolution, depth)?;
        aniso.extend(t.pass_ms("voxel_mips"));
    }
    // cone_trace over steady frames.
    let mut trace = Vec::new();
    for mips in [VoxelMips::Isotropic, VoxelMips::Anisotropic] {
        let mut a = args.render.clone();
        (a.core.voxel_mips, a.frame.cone_density) = (mips, None);
        let mut r = loaded.renderer(&a)?;
        for _ in 0..a.frames {
            r.render_frame(false)?;
        }
        r.wait_all()?;
        let steady: Vec<f64> = r.timings[1..].iter().filter_map(|t| t.pass_ms("cone_trace")).collect();
        trace.push(median(&steady));
    }
    let (mi, ma) = (median(&iso), median(&aniso));
    let (memi, mema) = (memory(VoxelMips::Isotropic, &grid), memory(VoxelMips::Anisotropic, &grid));
    println!("{} at {}³, {} (one run, GPU medians)", loaded.scene_name, grid.resolution, loaded.gpu.info.name);
    println!("| pyramid | memory MB | voxel_mips ms | cone_trace ms |\n|---|---|---|---|");
    println!("| isotropic | {:.1} | {mi:.2} | {:.1} |", memi / 1e6, trace[0]);
    println!("| anisotropic | {:.1} | {ma:.2} | {:.1} |", mema / 1e6, trace[1]);
    println!("| ratio | {:.2} | {:.2} | {:.2} |", mema / memi, ma / mi, trace[1] / trace[0]);
    Ok(())
}
