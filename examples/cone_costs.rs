//! Where the cone tracer's samples go: renders one frame with the tracer's
//! inputs captured, re-traces every trace pixel with the CPU twin
//! (`occlusion::twin`, which takes the GPU tracer's steps) counting
//! each cone's samples, and prints, per cone ring and per light, the
//! samples per cone and the mip levels they read; the light cones with and
//! without the empty-space jump, with the largest change of their
//! visibility, and the twin against the GPU's light visibilities. "After
//! last hit" is the share of samples taken after a cone's last nonzero
//! sample: what an exact early stop could save at most.
//!
//!     cargo run --release --example cone_costs -- [--scene generated:267000] [--stride 2]
//!
//! Every `dirocc render` flag is accepted (`--frames` is ignored: one frame).

use clap::Parser;
use dirocc::app::{Loaded, RenderArgs};
use dirocc::hemisphere::{ConeSet, SectorLayout};
use dirocc::occlusion::twin::{trace_pixel_counted, ConeSamples, PixelSamples, TraceSetup, LEVEL_SLOTS};
use glam::DVec3;
use rayon::prelude::*;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    render: RenderArgs,
    /// Every stride-th trace pixel along x and y is re-traced.
    #[arg(long, default_value_t = 1)]
    stride: u32,
}

/// Samples of a group of cones: per-cone counts and the levels they read.
#[derive(Default)]
struct Tally {
    counts: Vec<u32>,
    by_level: [u64; LEVEL_SLOTS],
    jumps: u64,
    /// Cones ended on leaving the occupied box.
    stops: u64,
    /// Samples after a cone's last nonzero one.
    idle: u64,
}

impl Tally {
    fn add(&mut self, c: &ConeSamples) {
        self.counts.push(c.samples);
        for (a, b) in self.by_level.iter_mut().zip(&c.by_level) {
            *a += *b as u64;
        }
        self.jumps += c.jumps as u64;
        self.stops += c.stops as u64;
        self.idle += c.idle_tail as u64;
    }

    fn total(&self) -> u64 {
        self.counts.iter().map(|&c| c as u64).sum()
    }

    fn row(&mut self, label: &str, pixels: usize) {
        self.counts.sort_unstable();
        let n = self.counts.len().max(1);
        let q = |f: f64| self.counts.get(((n - 1) as f64 * f) as usize).copied().unwrap_or(0);
        let total = self.total().max(1) as f64;
        let levels: Vec<String> = self
            .by_level
            .iter()
            .enumerate()
            .filter(|(_, &s)| s > 0)
            .map(|(l, &s)| format!("L{l} {:.0}%", 100.0 * s as f64 / total))
            .collect();
        println!(
            "| {label} | {:.1} | {} | {} | {} | {:.1} | {:.1} | {:.0}% | {:.0}% | {} |",
            self.total() as f64 / n as f64,
            q(0.5),
            q(0.95),
            q(1.0),
            self.total() as f64 / pixels.max(1) as f64,
            self.jumps as f64 / n as f64,
            100.0 * self.stops as f64 / n as f64,
            100.0 * self.idle as f64 / total,
            levels.join(", ")
        );
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let args = Args::parse();
    let loaded = Loaded::new(&args.render)?;
    let mut r = loaded.renderer(&args.render)?;
    if !r.core_settings().method.traces() {
        return Err("--method must trace cones (ao, bent-normal or multi)".into());
    }
    r.settings.capture = true;
    r.render_frame(true)?;
    let c = r.read_capture()?;
    let lights: Vec<(DVec3, f64)> = r.lights().iter().map(|l| (DVec3::from(l.direction), l.half_angle())).collect();
    let cones = ConeSet::new(r.core_settings().cones)?;
    let layout = SectorLayout::new(&cones, r.core_settings().sectors)?;
    let trace = args.render.trace_params();
    let voxels = c.pyramid();
    let [w, h] = c.trace_size;
    let stride = args.stride.max(1);
    let pixels: Vec<[u32; 2]> =
        (0..h).step_by(stride as usize).flat_map(|y| (0..w).step_by(stride as usize).map(move |x| [x, y])).collect();
    // Per covered pixel: samples with and without the light jump, the
    // largest change of a light's visibility and the largest |GPU − twin|.
    let traced: Vec<(PixelSamples, PixelSamples, f64, f64)> = pixels
        .par_iter()
        .filter_map(|&[x, y]| {
            let i = (y * w + x) as usize;
            let [px, py, pz, pw] = c.trace_position[i];
            if pw < 0.5 {
                return None;
            }
            let nw = c.trace_normal[i];
            let n = DVec3::new(nw[0] as f64, nw[1] as f64, nw[2] as f64);
            let world = DVec3::new(px as f64, py as f64, pz as f64);
            let setup = TraceSetup { voxels: &voxels, grid: &c.grid, cones: &cones, layout: &layout, params: &trace };
            let (after, a) = trace_pixel_counted(&setup, world, n, &lights, true);
            let (before, b) = trace_pixel_counted(&setup, world, n, &lights, false);
            let mut change = 0.0f64;
            let mut gpu_diff = 0.0f64;
            for (l, (va, vb)) in after.lights.iter().zip(&before.lights).enumerate() {
                change = change.max((va - vb).abs());
                let g = c.trace_light(l as u32, [x, y]) as f64;
                assert!(g.is_finite(), "GPU light visibility at {x},{y} is {g}");
                gpu_diff = gpu_diff.max((g - va).abs());
            }
            Some((a, b, change, gpu_diff))
        })
        .collect();
    let covered = traced.len();
    // Rings: cones of one polar angle.
    let mut rings: Vec<(i64, Vec<usize>)> = Vec::new();
    for (j, axis) in cones.axes.iter().enumerate() {
        let theta = axis.z.clamp(-1.0, 1.0).acos().to_degrees().round() as i64;
        match rings.iter_mut().find(|(t, _)| *t == theta) {
            Some((_, js)) => js.push(j),
            None => rings.push((theta, vec![j])),
        }
    }
    println!(
        "{} covered trace pixels of {}×{} (stride {stride}), {} cones, {} lights",
        covered,
        w,
        h,
        cones.len(),
        lights.len()
    );
    println!(
        "| cones | mean samples/cone | median | p95 | max | samples/pixel | jumps/cone | stopped | after last hit | levels read |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut hemisphere = Tally::default();
    for (theta, js) in &rings {
        let mut ring = Tally::default();
        for (a, _, _, _) in &traced {
            for &j in js {
                ring.add(&a.cones[j]);
                hemisphere.add(&a.cones[j]);
            }
        }
        let half = cones.half_angles[js[0]].to_degrees();
        ring.row(&format!("ring θ {theta}° ({}× half-angle {half:.1}°)", js.len()), covered);
    }
    hemisphere.row("all hemisphere cones", covered);
    for (l, (d, alpha)) in lights.iter().enumerate() {
        for (jump, label) in [(false, "before"), (true, "jump + stop")] {
            let mut t = Tally::default();
            for (a, b, _, _) in &traced {
                let s = if jump { &a.lights[l] } else { &b.lights[l] };
                // Below the horizon a light traces nothing.
                if s.samples > 0 {
                    t.add(s);
                }
            }
            let name = format!(
                "light {l} ({label}; half-angle {:.2}°, dir {:.2},{:.2},{:.2})",
                alpha.to_degrees(),
                d.x,
                d.y,
                d.z
            );
            t.row(&name, covered);
        }
    }
    let change = traced.iter().map(|t| t.2).fold(0.0, f64::max);
    let gpu = traced.iter().map(|t| t.3).fold(0.0, f64::max);
    println!("light visibility, jump vs before (twin): max |ΔV| {change:.2e}; GPU vs twin (jump): max |ΔV| {gpu:.2e}");
    Ok(())
}
