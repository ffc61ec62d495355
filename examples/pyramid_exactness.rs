//! How much of the cone tracer's error against exact rays through the same
//! voxels comes from how the anisotropic pyramid composes a cell (issue
//! 27): the f64 tracer twin through (a) the pyramid as built (each level
//! from 2×2×2 children, their mean transmittances multiplied along a
//! column) and (b) the exact pyramid (each cell's mean transmittance over
//! every level-0 column through it), against the voxel oracle (rays inside
//! each cone against level 0, from the tracer's lifted start), per cone, at
//! the G-buffer's surface points. CPU only apart from the G-buffer.
//!
//!     cargo run --release --example pyramid_exactness
//!     cargo run --release --example pyramid_exactness -- --scenes assets/scenes/pillars.glb --points 800

use clap::Parser;
use dirocc::app::reference_io::{gbuffer, surfaces_of};
use dirocc::app::{Loaded, RenderArgs};
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::{trace_pixel, VoxelPyramid};
use dirocc::occlusion::{TraceParams, VoxelFilter};
use dirocc::reference::oracle::Oracles;
use dirocc::reference::sampling::Pcg32;
use dirocc::reference::voxel_rays::VoxelRays;
use dirocc::reference::{EnvSampler, Reference, SceneRays};
use dirocc::voxel::directional::directional_f64;
use dirocc::voxel::VoxelGrid;

#[derive(Parser)]
struct Args {
    /// Scenes (`default` or glTF paths); default: the tuning scenes.
    #[arg(long, value_delimiter = ',', default_value = "default,assets/scenes/pillars.glb,assets/scenes/crevice.glb")]
    scenes: Vec<String>,
    /// Surface points per scene (spread over the G-buffer's pixels).
    #[arg(long, default_value_t = 400)]
    points: usize,
    /// Rays per cone of the voxel oracle.
    #[arg(long, default_value_t = 64)]
    cone_rays: u32,
    #[arg(long, default_value_t = 256)]
    voxels: u32,
    /// The tracer's step (× footprint); default: the renderer's.
    #[arg(long)]
    step: Option<f32>,
    /// The guard step; default: the renderer's.
    #[arg(long)]
    guard_step: Option<f32>,
    /// σ; default: the renderer's.
    #[arg(long)]
    density: Option<f32>,
}

/// The exact anisotropic levels 1..: per cell and axis, −ln of the mean
/// over the cell's level-0 columns of e^−(σ · occupied voxels in the
/// column), per voxel of length (the stored extinction).
fn exact_levels(occupied: &[u8], r: usize, depth: f64) -> Vec<Vec<[f32; 3]>> {
    // σ = 0 means opaque voxels: the cap on optical depth.
    let cap = dirocc::voxel::directional::voxel_depth(0.0) as f64;
    let at = |x: usize, y: usize, z: usize| occupied[(z * r + y) * r + x] as f64;
    let mut levels = Vec::new();
    let mut side = 2;
    while side <= r {
        let h = r / side;
        let mut sums = [vec![0.0f64; h * h * h], vec![0.0f64; h * h * h], vec![0.0f64; h * h * h]];
        for (axis, sums) in sums.iter_mut().enumerate() {
            // Every level-0 column along `axis`, split into runs of `side`.
            for u in 0..r {
                for v in 0..r {
                    for run in 0..h {
                        let mut count = 0.0;
                        for a in run * side..(run + 1) * side {
                            count += match axis {
                                0 => at(a, u, v),
                                1 => at(u, a, v),
                                _ => at(u, v, a),
                            };
                        }
                        let (cu, cv) = (u / side, v / side);
                        let cell = match axis {
                            0 => (cv * h + cu) * h + run,
                            1 => (cv * h + run) * h + cu,
                            _ => (run * h + cv) * h + cu,
                        };
                        sums[cell] += (-depth * count).exp();
                    }
                }
            }
        }
        let columns = (side * side) as f64;
        let depth_of = |t: f64| ((-(t / columns).max((-cap).exp()).ln()).min(cap) / side as f64) as f32;
        levels.push((0..h * h * h).map(|i| [0, 1, 2].map(|a| depth_of(sums[a][i]))).collect());
        side *= 2;
    }
    levels
}

fn main() -> dirocc::error::Result<()> {
    let args = Args::parse();
    let cones = ConeSet::new(15).unwrap();
    let layout = SectorLayout::new(&cones, 5).unwrap();
    let mut params = TraceParams::default();
    params.filter = VoxelFilter::Exact;
    params.step = args.step.unwrap_or(params.step);
    params.guard_step = args.guard_step.unwrap_or(params.guard_step);
    params.density = args.density.unwrap_or(params.density);
    let depth = dirocc::voxel::directional::voxel_depth(params.density) as f64;
    println!(
        "| scene | points | built: mean v − oracle | built: mean abs | exact: mean v − oracle | exact: mean abs |"
    );
    println!("|---|---|---|---|---|---|");
    for spec in &args.scenes {
        let mut ra = RenderArgs::default();
        (ra.width, ra.height) = (64, 36);
        if spec != "default" {
            ra.scene = Some(spec.clone());
        }
        let loaded = Loaded::new(&ra)?;
        let surfaces: Vec<_> = surfaces_of(&gbuffer(&loaded, &ra)?).into_iter().flatten().collect();
        let stride = (surfaces.len() / args.points.max(1)).max(1);
        let grid = VoxelGrid::enclosing(loaded.scene.bounds(), args.voxels).unwrap();
        let occupied = dirocc::voxel::twin::voxelize(&loaded.scene, &grid).occupied;
        let r = args.voxels as usize;
        let level0: Vec<[f64; 3]> = occupied.iter().map(|&o| [o as f64 * depth; 3]).collect();
        let built: Vec<Vec<[f32; 3]>> = directional_f64(&level0, args.voxels)
            .iter()
            .enumerate()
            .map(|(k, l)| l.iter().map(|p| [p[0], p[2], p[4]].map(|d| (d / (2u64 << k) as f64) as f32)).collect())
            .collect();
        let exact = exact_levels(&occupied, r, depth);
        // Level 0: the occupancy, `depth` per occupied voxel on every axis.
        let level0: Vec<[f32; 3]> = occupied.iter().map(|&o| [(o as f64 * depth) as f32; 3]).collect();
        let [built, exact] =
            [built, exact].map(|upper| std::iter::once(level0.clone()).chain(upper).collect::<Vec<_>>());
        let pyramids = [VoxelPyramid::anisotropic(args.voxels, &built), VoxelPyramid::anisotropic(args.voxels, &exact)];
        let rays = SceneRays::new(&loaded.scene);
        let sky = EnvSampler::new(&loaded.env);
        let voxel_rays = VoxelRays::new(grid, occupied.clone());
        let oracles = Oracles {
            reference: Reference { rays: &rays, env: &sky },
            residual: &sky,
            cones: &cones,
            layout: &layout,
            lights: &[],
            voxels: Some((&voxel_rays, params)),
            cone_rays: args.cone_rays,
            cells: false,
        };
        let mut stats = [[0.0f64; 2]; 2];
        let mut per_cone = vec![[0.0f64; 3]; cones.len()];
        let mut n = 0usize;
        for (i, s) in surfaces.iter().step_by(stride).enumerate() {
            let (o, _) = oracles.pixel(s, 1, &mut Pcg32::new(7, i as u64));
            for (p, pyramid) in pyramids.iter().enumerate() {
                let v = trace_pixel(pyramid, &grid, &cones, &layout, &params, s.position, s.normal, &[]);
                for (j, (a, b)) in v.cones.iter().zip(&o.cones_vox).enumerate() {
                    stats[p][0] += a - b;
                    stats[p][1] += (a - b).abs();
                    per_cone[j][p] += a - b;
                    per_cone[j][2] += if p == 0 { *b } else { 0.0 };
                }
            }
            n += cones.len();
        }
        let m = |x: f64| x / n as f64;
        println!(
            "| {spec} | {} | {:+.4} | {:.4} | {:+.4} | {:.4} |",
            n / cones.len(),
            m(stats[0][0]),
            m(stats[0][1]),
            m(stats[1][0]),
            m(stats[1][1])
        );
        if std::env::var_os("PER_CONE").is_some() {
            print_per_cone(&cones, &per_cone, n / cones.len());
        }
    }
    Ok(())
}

fn print_per_cone(cones: &ConeSet, per_cone: &[[f64; 3]], points: usize) {
    for (j, c) in per_cone.iter().enumerate() {
        let m = |x: f64| x / points as f64;
        eprintln!(
            "  cone {j:2} elevation {:5.1}° half-angle {:4.1}°: oracle {:.3}, built {:+.4}, exact {:+.4}",
            90.0 - cones.axes[j].z.acos().to_degrees(),
            cones.half_angles[j].to_degrees(),
            m(c[2]),
            m(c[0]),
            m(c[1])
        );
    }
}
