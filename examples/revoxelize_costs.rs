//! What keeping the voxels up to date costs per frame under each
//! `--revoxelize` strategy, for a small object and a large one moving in
//! the same scene: the GPU time of the voxel passes (`instances_update`,
//! the clears, `voxelize`, `voxel_compose`, `voxel_mips`), median over
//! frames, and its ratio to `full`. The three renderers step round-robin,
//! one frame each in turn, so that load on the machine falls on all alike.
//!
//!     cargo run --release --example revoxelize_costs -- --scene generated:267000 \
//!         --method ao --width 320 --height 180 --frames 8 [--small "sphere 60"] [--large ground]
//!
//! Every `dirocc render` flag is accepted (`--animate` and `--revoxelize`
//! are set per row). Frames 0 and 1 are left out of the medians: frame 0
//! voxelizes everything, and in frame 1 the layered strategy rebuilds its
//! static voxels without the object that started to move.

use clap::Parser;
use dirocc::app::{Loaded, RenderArgs};
use dirocc::occlusion_core::Revoxelize;
use dirocc::profile::{median, FrameTiming};
use dirocc::scene::motion::{AnimateSpec, Motion};

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    render: RenderArgs,
    /// The small object: an instance or node name; it orbits the scene centre.
    #[arg(long, default_value = "sphere 60")]
    small: String,
    /// The large object; it spins about its own centre.
    #[arg(long, default_value = "ground")]
    large: String,
}

/// The passes that keep the voxels up to date.
const VOXEL_PASSES: [&str; 7] = [
    "instances_update",
    "voxel_clear",
    "voxelize",
    "voxel_clear_static",
    "voxelize_static",
    "voxel_compose",
    "voxel_mips",
];

fn voxel_ms(t: &FrameTiming) -> f64 {
    VOXEL_PASSES.iter().filter_map(|p| t.pass_ms(p)).sum()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = Args::parse();
    if args.render.frames < 3 {
        return Err("--frames must be at least 3 (frames 0 and 1 are left out of the medians)".into());
    }
    let loaded = Loaded::new(&args.render)?;
    let strategies = [Revoxelize::Full, Revoxelize::Layered, Revoxelize::Region];
    println!(
        "{} ({} triangles) at {}³ on {}; GPU medians over frames 2..{} (one run)",
        loaded.scene_name,
        loaded.scene.triangle_count(),
        args.render.core.voxels,
        loaded.gpu.info.name,
        args.render.frames
    );
    println!("| object | strategy | voxel passes ms | × full | voxelize ms | voxel_mips ms | frame ms |");
    println!("|---|---|---|---|---|---|---|");
    for (label, name, motion) in [("small", &args.small, "orbit"), ("large", &args.large, "spin")] {
        let spec: AnimateSpec = format!("{name}:{motion}").parse()?;
        let motion = Motion::new(&loaded.scene, std::slice::from_ref(&spec))?;
        let mut renderers = strategies
            .iter()
            .map(|&s| {
                let mut a = RenderArgs { animate: vec![spec.clone()], ..args.render.clone() };
                a.core.revoxelize = s;
                loaded.renderer(&a)
            })
            .collect::<Result<Vec<_>, _>>()?;
        for i in 0..args.render.frames {
            let pose = motion.transforms_at(&loaded.scene, args.render.time_of(i));
            for r in &mut renderers {
                r.set_instance_transforms(&pose)?;
                r.render_frame(false)?;
                // One frame in flight at a time: frames of different
                // renderers do not overlap on the device.
                r.wait_all()?;
            }
        }
        let mut full = None;
        for (s, r) in strategies.iter().zip(&renderers) {
            let steady = &r.timings[2..];
            let of = |f: &dyn Fn(&FrameTiming) -> Option<f64>| median(&steady.iter().filter_map(f).collect::<Vec<_>>());
            let voxels = of(&|t| Some(voxel_ms(t)));
            let full_ms = *full.get_or_insert(voxels);
            println!(
                "| {label} ({name}:{}) | {} | {voxels:.2} | {:.3} | {:.2} | {:.2} | {:.1} |",
                spec.motion.name(),
                s.name(),
                voxels / full_ms,
                of(&|t| t.pass_ms("voxelize")),
                of(&|t| t.pass_ms("voxel_mips")),
                of(&|t| Some(t.gpu_total_ms)),
            );
        }
    }
    Ok(())
}
